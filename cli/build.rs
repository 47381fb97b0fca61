//! Compiles the plain grid A* in C++ that `dragonpath bench` measures the plugin's A* against.
//! Without a C++ compiler the tool builds all the same (the README's first command must not
//! need one); the bench then reports the reference as missing.

fn main() {
    println!("cargo::rerun-if-changed=src/grid_astar.cpp");
    println!("cargo::rustc-check-cfg=cfg(cpp_grid_astar)");
    let built = cc::Build::new()
        .cpp(true)
        .file("src/grid_astar.cpp")
        .std("c++17")
        // The reference is optimised in every profile (as a C++ engine ships it), not tuned.
        .opt_level(2)
        .try_compile("grid_astar");
    match built {
        Ok(()) => println!("cargo::rustc-cfg=cpp_grid_astar"),
        Err(e) => println!("cargo::warning=no C++ reference A* for `dragonpath bench`: {e}"),
    }
}
