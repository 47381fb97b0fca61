//! The predictor's command line (issue 5) on the committed fixture models and real ONNX Runtime
//! (`./test.sh` installs onnxruntime 1.31.1 and sets ORT_DYLIB_PATH): `train-head` on labelled
//! image folders, `predict` on image files, `bake --model` for both contracts.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The fixtures are shared with the plugin's own tests, in the root crate.
fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../tests/fixtures")
        .join(name)
}

fn dragonpath(args: &[&str]) -> Value {
    let out = Command::new(env!("CARGO_BIN_EXE_dragonpath"))
        .args(args)
        .output()
        .expect("dragonpath runs");
    assert!(
        out.status.success(),
        "dragonpath {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("JSON on stdout")
}

/// `n` noisy 12×10 PNGs of one colour in `dir`.
fn write_images(dir: &Path, rgb: [u8; 3], n: u32, seed: u32) {
    std::fs::create_dir_all(dir).unwrap();
    for k in 0..n {
        let img = image::RgbImage::from_fn(12, 10, |x, y| {
            let h = (x * 7 + y * 13 + k * 31 + seed * 101) % 61;
            image::Rgb(rgb.map(|c| (c as i32 + h as i32 - 30).clamp(0, 255) as u8))
        });
        img.save(dir.join(format!("{k}.png"))).unwrap();
    }
}

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dp-predict-cli-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn train_head_then_predict_tells_water_from_grass_and_bakes_with_the_head() {
    let dir = temp("head");
    let water = [40, 90, 170];
    let grass = [80, 150, 60];
    write_images(&dir.join("train/swim"), water, 20, 1);
    write_images(&dir.join("train/eat+sit"), grass, 20, 2);
    let head = dir.join("head.json");
    let r = dragonpath(&[
        "train-head",
        "--backbone",
        fixture("backbone.onnx").to_str().unwrap(),
        "--images",
        dir.join("train").to_str().unwrap(),
        "--out",
        head.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(r["images"], 40);
    assert_eq!(r["actions"], serde_json::json!(["eat", "sit", "swim"]));
    assert!(r["bce_final"].as_f64().unwrap() < r["bce_initial"].as_f64().unwrap());

    write_images(&dir.join("test/w"), water, 3, 7);
    write_images(&dir.join("test/g"), grass, 3, 8);
    let mut args = vec![
        "predict".to_string(),
        "--model".into(),
        fixture("backbone.onnx").display().to_string(),
        "--head".into(),
        head.display().to_string(),
        "--json".into(),
    ];
    for sub in ["w", "g"] {
        for k in 0..3 {
            args.push(
                dir.join(format!("test/{sub}/{k}.png"))
                    .display()
                    .to_string(),
            );
        }
    }
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let p = dragonpath(&args);
    let images = p["images"].as_array().unwrap();
    assert_eq!(images.len(), 6);
    for (k, im) in images.iter().enumerate() {
        let c = &im["compatibility"];
        let (swim, eat) = (c["swim"].as_f64().unwrap(), c["eat"].as_f64().unwrap());
        if k < 3 {
            assert!(swim > 0.5 && eat < 0.5, "water image {k}: {c}");
        } else {
            assert!(swim < 0.5 && eat > 0.5, "grass image {k}: {c}");
        }
    }

    // Bake with the backbone + head: the scene records both, and only their actions.
    let scene = dir.join("s.dpscene");
    let b = dragonpath(&[
        "bake",
        "--preset",
        "small",
        "--model",
        fixture("backbone.onnx").to_str().unwrap(),
        "--head",
        head.to_str().unwrap(),
        "--out",
        scene.to_str().unwrap(),
        "--json",
    ]);
    let src = b["compat_source"].as_str().unwrap();
    assert!(
        src.starts_with("model:backbone.onnx#") && src.contains("+head:head.json#"),
        "{src}"
    );
    assert_eq!(b["actions"], serde_json::json!(["eat", "sit", "swim"]));
    assert!(b["predicted"]["images"].as_u64().unwrap() > 0);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bake_with_the_full_predictor_records_the_model_and_survives_a_reload() {
    let dir = temp("full");
    let scene = dir.join("s.dpscene");
    let b = dragonpath(&[
        "bake",
        "--preset",
        "small",
        "--model",
        fixture("predictor.onnx").to_str().unwrap(),
        "--images-per-voxel",
        "1",
        "--out",
        scene.to_str().unwrap(),
        "--json",
    ]);
    assert!(
        b["compat_source"]
            .as_str()
            .unwrap()
            .starts_with("model:predictor.onnx#")
    );
    let info = dragonpath(&["info", scene.to_str().unwrap(), "--json"]);
    assert_eq!(info["compat_source"], b["compat_source"]);
    assert_eq!(info["leaves"], b["leaves"]);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_missing_or_wrong_runtime_library_is_a_clear_error_not_a_crash() {
    let libm = [
        "/lib/x86_64-linux-gnu/libm.so.6",
        "/usr/lib/x86_64-linux-gnu/libm.so.6",
    ]
    .into_iter()
    .find(|p| Path::new(p).exists());
    for (lib, says) in [
        (
            Some("/nonexistent/libonnxruntime.so.1.31.1"),
            "does not exist",
        ),
        (libm, "OrtGetApiBase"),
    ] {
        let Some(lib) = lib else { continue };
        let out = Command::new(env!("CARGO_BIN_EXE_dragonpath"))
            .args(["predict", "--model"])
            .arg(fixture("predictor.onnx"))
            .args(["--ort-lib", lib, "x.png"])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(1));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(lib) && err.contains(says), "{err}");
    }
}
