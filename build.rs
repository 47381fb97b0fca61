//! Gives the Linux shared library the SONAME `libdragonpath.so`, so binaries linked against it
//! record that bare name (DT_NEEDED) instead of the path they were linked with, and find the
//! library through the loader's search path (RPATH, LD_LIBRARY_PATH, system dirs) once shipped.

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    if std::env::var("CARGO_CFG_TARGET_OS").as_deref() == Ok("linux") {
        println!("cargo:rustc-cdylib-link-arg=-Wl,-soname,libdragonpath.so");
    }
}
