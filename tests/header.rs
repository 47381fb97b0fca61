//! The committed C header must be what cbindgen generates from the sources.
//! Regenerate with `DRAGONPATH_BLESS=1 cargo test --test header`.

#[test]
fn committed_header_matches_cbindgen_output() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(root.join("cbindgen.toml")).unwrap();
    let mut generated = Vec::new();
    cbindgen::Builder::new()
        .with_crate(root)
        .with_config(config)
        .generate()
        .expect("cbindgen parses the crate")
        .write(&mut generated);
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
