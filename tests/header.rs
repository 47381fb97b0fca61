//! The committed C header must be what cbindgen generates from the sources.
//! Regenerate with `DRAGONPATH_BLESS=1 cargo test --test header`.
//!
//! cbindgen reads `src/ffi` alone (from its `mod.rs`, following its `mod` lines and their
//! `#[cfg(feature)]`), not the whole crate: the C ABI is that module. Reading the crate let
//! other modules' public items leak in: the associated constant `Face::ALL: [Face; 6]` of
//! `scene::octree` (named `ALLFace` by cbindgen, so the `[export] exclude` entry `ALL` missed
//! it) pulled in `typedef struct Face Face;` as a dependency.

fn generate() -> Vec<u8> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(root.join("cbindgen.toml")).unwrap();
    let mut generated = Vec::new();
    cbindgen::Builder::new()
        .with_src(root.join("src/ffi/mod.rs"))
        .with_config(config)
        .generate()
        .expect("cbindgen parses src/ffi")
        .write(&mut generated);
    generated
}

#[test]
fn committed_header_matches_cbindgen_output() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let generated = generate();
    let path = root.join("include/dragonpath.h");
    if std::env::var_os("DRAGONPATH_BLESS").is_some() {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, &generated).unwrap();
    }
    let committed = std::fs::read(&path).unwrap_or_default();
    assert!(
        committed == generated,
        "include/dragonpath.h is stale: run `DRAGONPATH_BLESS=1 cargo test --test header` and commit it"
    );
}

/// Every name the header declares is the library's: `Dp*` types, `dp_*` functions, `DP_*`
/// constants (no internal type such as `Face`, a common engine name, may leak).
#[test]
fn header_declares_only_dp_names() {
    let h = String::from_utf8(generate()).unwrap();
    let mut names = Vec::new();
    for line in h.lines().map(str::trim) {
        if line.starts_with("*") || line.starts_with("/*") || line.starts_with("//") {
            continue;
        }
        let words: Vec<&str> = line
            .split(|c: char| !(c.is_alphanumeric() || c == '_'))
            .filter(|w| !w.is_empty())
            .collect();
        if line.starts_with("typedef") && line.contains("(*") {
            // A function pointer type: `typedef R (*Name)(...)`.
            let after = &line[line.find("(*").unwrap() + 2..];
            names.push(after.split(')').next().unwrap_or(""));
            continue;
        }
        match words.as_slice() {
            ["typedef", "struct", a, b, ..] => names.extend([*a, *b]),
            ["typedef", "enum", a, ..] | ["struct", a, ..] | ["enum", a, ..] => names.push(*a),
            ["typedef", .., last] => names.push(*last),
            ["define", n, ..] => names.push(*n),
            _ => {}
        }
        if let Some(i) = line.find("dp_")
            && line.contains('(')
        {
            let f = line[i..]
                .split(|c: char| !(c.is_alphanumeric() || c == '_'))
                .next()
                .unwrap_or("");
            names.push(f);
        }
    }
    assert!(names.contains(&"DpScene"), "the parse found the handles");
    let foreign: Vec<&&str> = names
        .iter()
        .filter(|n| {
            !(n.starts_with("Dp")
                || n.starts_with("dp_")
                || n.starts_with("DP_")
                || n.starts_with("DRAGONPATH_"))
        })
        .collect();
    assert!(
        foreign.is_empty(),
        "the header declares non-library names: {foreign:?}"
    );
}
