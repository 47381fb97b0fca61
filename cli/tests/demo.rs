//! The demo's acceptance (issue 6), checked on its JSON: run `dragonpath demo --json`.

use serde_json::Value;

fn run_demo() -> (Value, std::path::PathBuf) {
    let dir = std::env::temp_dir().join(format!("dp-demo-test-{}", std::process::id()));
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_dragonpath"))
        .args(["demo", "--json", "--out"])
        .arg(&dir)
        .output()
        .expect("the demo runs");
    assert!(
        out.status.success(),
        "demo failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    (
        serde_json::from_slice(&out.stdout).expect("JSON on stdout"),
        dir,
    )
}

fn f(v: &Value, k: &str) -> f64 {
    v[k].as_f64()
        .unwrap_or_else(|| panic!("{k} missing in {v}"))
}

/// A curve metric of a plan (the `plan --json` schema: `metrics.*`).
fn m(v: &Value, k: &str) -> f64 {
    f(&v["metrics"], k)
}

fn mean_compat(v: &Value) -> f64 {
    let w = v["waypoints"].as_array().unwrap();
    w.iter().map(|x| f(x, "compatibility")).sum::<f64>() / w.len() as f64
}

#[test]
fn demo_scenarios_ablation_and_figures_meet_the_acceptance() {
    let (s, dir) = run_demo();
    let on_disk: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(on_disk["scenarios"], s["scenarios"]);

    let scenarios = s["scenarios"].as_array().unwrap();
    assert_eq!(scenarios.len(), 4);
    for sc in scenarios {
        for w in sc["waypoints"].as_array().unwrap() {
            assert!(w["in_top_decile"].as_bool().unwrap(), "{}: {w}", sc["name"]);
        }
        assert!(
            m(sc, "visible_fraction") >= 0.9,
            "{}: {}",
            sc["name"],
            sc["metrics"]["visible_fraction"]
        );
        let name = sc["name"].as_str().unwrap();
        let png = std::fs::read(dir.join(format!("fig9-{name}.png"))).unwrap();
        assert!(png.starts_with(b"\x89PNG") && png.len() > 10_000);
        assert!(dir.join(format!("fig9-{name}.svg")).exists());
    }
    // Location 3 has water only thanks to the virtual pond, and swims in it.
    let swim3 = scenarios[2]["waypoints"]
        .as_array()
        .unwrap()
        .iter()
        .find(|w| w["action"] == "swim")
        .unwrap();
    assert!(f(swim3, "compatibility") > 0.9);

    let ab = s["ablation"].as_array().unwrap();
    let by = |n: &str| {
        ab.iter()
            .find(|v| v["name"] == n)
            .unwrap_or_else(|| panic!("{n}"))
    };
    let full = by("all costs");
    assert!(m(by("without visibility"), "visible_fraction") < m(full, "visible_fraction") - 0.1);
    assert!(m(by("without distance"), "mean_distance") > m(full, "mean_distance"));
    assert!(m(by("without smoothness"), "max_turn_deg") > m(full, "max_turn_deg"));
    let trad = by("traditional A*");
    assert!(m(trad, "length") < m(full, "length"));
    assert!(
        m(trad, "mean_distance") > m(full, "mean_distance")
            || m(trad, "visible_fraction") < m(full, "visible_fraction")
    );
    assert!(mean_compat(by("without compatibility")) < mean_compat(full) - 0.2);
    assert!(
        dir.join("fig8-ablation.png").exists() && dir.join("fig10-changing-viewpoint.png").exists()
    );

    let study = s["user_study_conditions"].as_array().unwrap();
    assert_eq!(study.len(), 4);
    // Ours sees more of its path than the random baseline.
    assert!(m(&study[3], "visible_fraction") > m(&study[0], "visible_fraction"));
    assert_eq!(
        s["changing_viewpoint"]["replan_ms"]
            .as_array()
            .unwrap()
            .len(),
        10
    );
    let _ = std::fs::remove_dir_all(&dir);
}
