//! `dragonpath info` on the committed fuzz seeds: a version 1 scene without a geo frame and a
//! version 2 scene with one (Helsinki; `src/scene/format.rs` writes that seed).

use serde_json::Value;
use std::path::PathBuf;
use std::process::Command;

fn seed(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../fuzz/corpus/dpscene")
        .join(name)
}

fn info(name: &str, json: bool) -> String {
    let p = seed(name);
    let mut args = vec!["info", p.to_str().unwrap()];
    if json {
        args.push("--json");
    }
    let out = Command::new(env!("CARGO_BIN_EXE_dragonpath"))
        .args(&args)
        .output()
        .expect("dragonpath runs");
    assert!(
        out.status.success(),
        "dragonpath {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

#[test]
fn info_prints_the_geo_frame_or_none() {
    let text = info("seed-geo-tiny.dpscene", false);
    let line = text
        .lines()
        .find(|l| l.starts_with("geo frame"))
        .unwrap_or_else(|| panic!("no geo frame line in\n{text}"));
    assert!(
        line.contains("lat 60.1716123°")
            && line.contains("lon 24.9441235°")
            && line.contains("17.250 m"),
        "{line}"
    );
    assert!(info("seed-tiny.dpscene", false).contains("geo frame     none"));
}

#[test]
fn info_json_has_the_geo_frame_as_an_object_or_null() {
    let v: Value = serde_json::from_str(&info("seed-geo-tiny.dpscene", true)).unwrap();
    let g = &v["geo"];
    assert_eq!(g["lat_deg"].as_f64(), Some(60.171_612_345_678_9), "{g}");
    assert_eq!(g["lon_deg"].as_f64(), Some(24.944_123_456_789), "{g}");
    assert_eq!(g["height_m"].as_f64(), Some(17.25), "{g}");
    assert_eq!(g.as_object().unwrap().len(), 3, "{g}");
    let v: Value = serde_json::from_str(&info("seed-tiny.dpscene", true)).unwrap();
    assert!(v["geo"].is_null() && v.get("geo").is_some(), "{}", v["geo"]);
}

#[test]
#[cfg(target_os = "linux")]
fn a_full_stdout_is_an_error_with_a_message_not_a_panic() {
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .expect("/dev/full");
    for json in [false, true] {
        let p = seed("seed-tiny.dpscene");
        let mut c = Command::new(env!("CARGO_BIN_EXE_dragonpath"));
        c.args(["info", p.to_str().unwrap()]);
        if json {
            c.arg("--json");
        }
        let out = c
            .stdout(full.try_clone().unwrap())
            .output()
            .expect("dragonpath runs");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "json {json}: {err}");
        assert!(
            err.contains("cannot write the output"),
            "json {json}: {err}"
        );
        assert!(!err.contains("panicked"), "json {json}: {err}");
    }
}

#[test]
fn errors_about_a_file_name_the_file() {
    let dir = std::env::temp_dir().join(format!("dp-named-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cut = dir.join("cut.dpscene");
    let whole = std::fs::read(seed("seed-tiny.dpscene")).unwrap();
    std::fs::write(&cut, &whole[..whole.len() / 2]).unwrap();
    let empty = dir.join("empty.obj");
    std::fs::write(&empty, "# no faces\n").unwrap();
    let out_scene = dir.join("out.dpscene");
    let cases: [(Vec<&str>, &std::path::Path, &str); 2] = [
        (
            vec![
                "plan",
                cut.to_str().unwrap(),
                "--user",
                "0,2,0",
                "--story",
                "sit",
            ],
            &cut,
            "truncated",
        ),
        (
            vec![
                "bake",
                "--mesh",
                empty.to_str().unwrap(),
                "--out",
                out_scene.to_str().unwrap(),
            ],
            &empty,
            "no triangles",
        ),
    ];
    for (args, file, what) in cases {
        let out = Command::new(env!("CARGO_BIN_EXE_dragonpath"))
            .args(&args)
            .output()
            .expect("dragonpath runs");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
        assert!(
            err.contains(file.to_str().unwrap()) && err.contains(what),
            "{args:?}: {err}"
        );
    }
    assert!(!out_scene.exists(), "no output left behind");
    // eval checks its files before baking anything or making its output folder.
    let missing = dir.join("missing.dpscene");
    let report = dir.join("eval-out");
    for (flag, file) in [
        ("--scene", &missing),
        ("--osm", &missing),
        ("--scene", &dir),
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_dragonpath"))
            .args([
                "eval",
                "--preset",
                "small",
                "--scene-seeds",
                "1",
                "--cases",
                "1",
            ])
            .args([
                flag,
                file.to_str().unwrap(),
                "--out",
                report.to_str().unwrap(),
            ])
            .output()
            .expect("dragonpath runs");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "eval {flag}: {err}");
        assert!(
            err.contains(file.to_str().unwrap()) && !err.contains("baking"),
            "eval {flag}: {err}"
        );
        assert!(!report.exists(), "eval {flag}: no empty report folder");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
