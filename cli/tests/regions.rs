//! A bake split by region (`bake --region I/N`) and merged (`merge`) is the single bake's file,
//! bit for bit: over seeds, region sizes and part counts, with the prior and with the learned
//! predictor on real ONNX Runtime (only the share's locations are predicted in each part).
//! `info` describes parts and lists regions.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

fn run(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_dragonpath"))
        .args(args)
        .output()
        .expect("dragonpath runs")
}

fn ok(args: &[&str]) -> Value {
    let out = run(args);
    assert!(
        out.status.success(),
        "dragonpath {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("JSON on stdout")
}

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dp-regions-cli-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn model() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../tests/fixtures/predictor.onnx")
        .display()
        .to_string()
}

/// Bakes `args` whole and in `parts` parts, merges the parts in reverse order, and checks
/// the bytes; returns the predicted image counts of the parts (empty without a model).
fn split_and_merge(dir: &Path, args: &[&str], parts: u32) -> Vec<u64> {
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let whole = dir.join("whole.dpscene");
    let mut a: Vec<String> = ["bake"].iter().chain(args).map(|x| x.to_string()).collect();
    a.extend(["--out".into(), s(&whole), "--json".into()]);
    let w = ok(&a.iter().map(String::as_str).collect::<Vec<_>>());
    let mut files = Vec::new();
    let mut images = Vec::new();
    for i in 1..=parts {
        let f = dir.join(format!("part{i}.dpscene"));
        let mut a: Vec<String> = ["bake"].iter().chain(args).map(|x| x.to_string()).collect();
        a.extend([
            "--region".into(),
            format!("{i}/{parts}"),
            "--out".into(),
            s(&f),
            "--json".into(),
        ]);
        let r = ok(&a.iter().map(String::as_str).collect::<Vec<_>>());
        if let Some(n) = r["predicted"]["images"].as_u64() {
            images.push(n);
        }
        files.push(s(&f));
    }
    let merged = dir.join("merged.dpscene");
    let mut m = vec!["merge".to_string()];
    m.extend(files.iter().rev().cloned());
    m.extend(["--out".into(), s(&merged), "--json".into()]);
    ok(&m.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(
        std::fs::read(&whole).unwrap() == std::fs::read(&merged).unwrap(),
        "{args:?} in {parts} parts: the merge differs from the single bake"
    );
    if let Some(total) = w["predicted"]["images"].as_u64() {
        // Each location was predicted by exactly one part.
        assert_eq!(images.iter().sum::<u64>(), total);
        assert!(images.iter().all(|&n| n < total));
    }
    images
}

#[test]
fn a_bake_split_by_region_merges_into_the_single_bake_bit_for_bit_with_the_prior() {
    let mut cases = 0;
    for seed in ["1", "2", "3"] {
        for (size, parts) in [("16", 3u32), ("64", 2), ("32", 5)] {
            let dir = temp(&format!("prior-{seed}-{size}-{parts}"));
            let args = ["--preset", "small", "--seed", seed, "--region-size", size];
            split_and_merge(&dir, &args, parts);
            std::fs::remove_dir_all(&dir).ok();
            cases += 1;
        }
    }
    assert_eq!(cases, 9);
}

#[test]
fn a_bake_split_by_region_merges_bit_for_bit_with_the_learned_predictor() {
    let m = model();
    for (seed, parts) in [("1", 4u32), ("4", 3)] {
        let dir = temp(&format!("model-{seed}-{parts}"));
        let args = [
            "--preset",
            "small",
            "--seed",
            seed,
            "--model",
            &m,
            "--images-per-voxel",
            "1",
            "--region-size",
            "32",
        ];
        let images = split_and_merge(&dir, &args, parts);
        assert_eq!(images.len(), parts as usize);
        std::fs::remove_dir_all(&dir).ok();
    }
}

#[test]
fn info_describes_a_part_and_lists_regions_and_merge_names_what_is_missing() {
    let dir = temp("info");
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let (p1, p2) = (dir.join("p1.dpscene"), dir.join("p2.dpscene"));
    for (i, p) in [(1, &p1), (2, &p2)] {
        ok(&[
            "bake",
            "--preset",
            "small",
            "--region",
            &format!("{i}/2"),
            "--out",
            &s(p),
            "--json",
        ]);
    }
    let part = ok(&["info", &s(&p2), "--json", "--regions"]);
    assert_eq!(part["regions"]["part"], 2);
    assert_eq!(part["regions"]["parts"], 2);
    let n = part["regions"]["count"].as_u64().unwrap();
    assert_eq!(
        part["regions"]["entries"].as_array().unwrap().len() as u64,
        n
    );
    // A part alone: merge says which is missing, and the error reaches the user.
    let out = run(&["merge", &s(&p1), "--out", &s(&dir.join("m.dpscene"))]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("part 2 of 2 is missing"), "{err}");
    // The whole file: regions tile the scene's leaves.
    let m = dir.join("m.dpscene");
    ok(&["merge", &s(&p2), &s(&p1), "--out", &s(&m), "--json"]);
    let whole = ok(&["info", &s(&m), "--json", "--regions"]);
    assert_eq!(whole["regions"]["leaves"], whole["leaves"]);
    let text = String::from_utf8(run(&["info", &s(&m), "--regions"]).stdout).unwrap();
    assert!(
        text.contains("regions       ") && text.contains("crc"),
        "{text}"
    );
    // Bad shares are refused by the argument parser with the rule.
    for bad in ["0/2", "3/2", "x/2", "2"] {
        let out = run(&[
            "bake",
            "--preset",
            "small",
            "--region",
            bad,
            "--out",
            &s(&m),
        ]);
        assert_eq!(out.status.code(), Some(2), "{bad}");
        assert!(String::from_utf8_lossy(&out.stderr).contains(bad));
    }
    std::fs::remove_dir_all(&dir).ok();
}
