//! The demo's acceptance, checked on its JSON. One full run (seed 1, with figures) checks the
//! files; `demo --seeds 1-20 --no-figures --json` checks the properties over 20 campuses, user
//! poses and annealer seeds as pass rates (recomputed here from the raw summaries, not taken
//! from the tool's own table).
//!
//! The thresholds are what the planner achieves now (the per-seed table in the README:
//! `dragonpath demo --seeds 1-20 --no-figures`), a little below it; raise them as the search
//! improves.

mod common;

use serde_json::Value;
use std::path::PathBuf;

fn run_demo(args: &[&str], tag: &str) -> (Value, PathBuf) {
    let dir = std::env::temp_dir().join(format!("dp-demo-test-{tag}-{}", std::process::id()));
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_dragonpath"))
        .arg("demo")
        .args(args)
        .args(["--json", "--out"])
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

fn by<'a>(list: &'a Value, n: &str) -> &'a Value {
    list.as_array()
        .unwrap()
        .iter()
        .find(|v| v["name"] == n)
        .unwrap_or_else(|| panic!("{n}"))
}

#[test]
fn demo_writes_every_figure_and_the_summary_it_prints() {
    let (s, dir) = run_demo(&[], "full");
    let on_disk: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(on_disk["scenarios"], s["scenarios"]);
    let scenarios = s["scenarios"].as_array().unwrap();
    assert_eq!(scenarios.len(), 4);
    for sc in scenarios {
        let name = sc["name"].as_str().unwrap();
        let png = std::fs::read(dir.join(format!("fig9-{name}.png"))).unwrap();
        assert!(png.starts_with(b"\x89PNG") && png.len() > 10_000, "{name}");
        assert!(dir.join(format!("fig9-{name}.svg")).exists());
    }
    assert!(
        dir.join("fig8-ablation.png").exists() && dir.join("fig10-changing-viewpoint.png").exists()
    );
    assert_eq!(s["ablation"].as_array().unwrap().len(), 6);
    let study = s["user_study_conditions"].as_array().unwrap();
    assert_eq!(study.len(), 4);
    assert!(study[0]["draws"].as_u64().unwrap() >= 20, "{}", study[0]);
    assert_eq!(
        s["changing_viewpoint"]["replan_ms"]
            .as_array()
            .unwrap()
            .len(),
        10
    );
    // The report page beside the figures, opened in headless Chromium: every image decoded,
    // every figure drawn, no errors; and the check fails on a broken copy.
    let page = dir.join("index.html");
    let html = std::fs::read_to_string(&page).unwrap();
    for sc in scenarios {
        assert!(html.contains(sc["name"].as_str().unwrap()));
    }
    assert!(
        !html.contains("src=\"http") && !html.contains("href=\"http"),
        "no network"
    );
    let shot = common::target_dir().join("report.png");
    if let Some(c) = common::assert_page_loads(&page, Some(&shot)) {
        // 4 scenarios (top view, 3 insets, side view), figure 8 (one shared view), figure 10.
        assert_eq!(c.images[1], 4 * 5 + 1 + 1, "{c:?}");
        assert_eq!(c.figures[1], 4 + 2, "{c:?}");
        common::assert_check_catches_broken_pages(&page);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A property's passes and trials over all seeds, printed beside its threshold.
struct Rate {
    name: &'static str,
    passed: usize,
    of: usize,
    at_least: f64,
}

impl Rate {
    fn new(name: &'static str, at_least: f64) -> Rate {
        Rate {
            name,
            passed: 0,
            of: 0,
            at_least,
        }
    }
    fn add(&mut self, ok: bool) {
        self.passed += usize::from(ok);
        self.of += 1;
    }
    fn rate(&self) -> f64 {
        self.passed as f64 / self.of.max(1) as f64
    }
}

fn mean(v: impl Iterator<Item = f64>) -> f64 {
    let v: Vec<f64> = v.collect();
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

#[test]
fn demo_properties_hold_at_their_pass_rates_over_seeds_1_to_20() {
    let (r, dir) = run_demo(&["--seeds", "1-20", "--no-figures"], "seeds");
    let runs = r["summaries"].as_array().unwrap();
    assert_eq!(runs.len(), 20);
    // Measured when written: 0.89, 0.83, 1.00, 1.00, 0.40, 0.65, 0.80, 0.65, 1.00, 0.75, 0.85.
    // With the multi-chain search (issue 14, item 4): 0.86, 0.84, 1.00, 0.95, 0.25, 0.35, 0.80,
    // 0.75, 1.00, 0.75, 0.80. A search that finds the cost's optimum more often leaves the
    // distance and smoothness terms less to show at these scenarios' weights: the paper's
    // claims for them hold on its own wall scene (`src/plan/tests.rs`, figure_8_*), here only
    // as a tendency. With the descent after the chains and consecutive steps kept 2 m apart:
    // 0.86, 0.84, 1.00, 0.90, 0.40, 0.60, 0.75, 0.60, 1.00, 0.75, 0.85. "Without visibility"
    // fell from 19/20 to 18/20: seed 12's most compatible places are all in view, so the
    // ablation sees everything too (1.00 vs 1.00, as before), and seed 7's ablation, polished
    // to a lower cost of its own, is 0.67 visible against 0.71 (0.55 vs 0.67 before); over the
    // 20 seeds it is less visible by far more than 0.3 (asserted below). With the searches'
    // cost limit: the same but "without distance: farther" 0.35 (seed 9 no longer).
    let mut visible = Rate::new("scenario visible ≥ 0.9", 0.85);
    let mut percentile = Rate::new("waypoint strict percentile ≥ 0.9", 0.78);
    let mut pond = Rate::new("location 3 swims in the pond", 0.95);
    let mut no_vis = Rate::new("fig. 8 without visibility: 0.1 less visible", 0.90);
    let mut no_dist = Rate::new("fig. 8 without distance: farther", 0.20);
    let mut no_smooth = Rate::new("fig. 8 without smoothness: sharper turns", 0.30);
    let mut trad_short = Rate::new("fig. 8 traditional A*: shorter", 0.70);
    let mut trad_blind = Rate::new("fig. 8 traditional A*: farther or less visible", 0.55);
    let mut no_compat = Rate::new("fig. 8 without compatibility: 0.2 less compatible", 0.95);
    let mut over_random = Rate::new("ours ≥ random-in-view mean, visible", 0.65);
    let mut over_designer = Rate::new("ours ≥ designer-in-view, visible", 0.75);
    for s in runs {
        let scenarios = s["scenarios"].as_array().unwrap();
        assert_eq!(scenarios.len(), 4);
        for sc in scenarios {
            visible.add(m(sc, "visible_fraction") >= 0.9);
            for w in sc["waypoints"].as_array().unwrap() {
                let p = f(w, "percentile");
                assert!((0.0..=f(w, "best_percentile")).contains(&p), "{w}");
                percentile.add(p >= 0.9);
            }
        }
        // Location 3 has water only thanks to the virtual pond.
        let swim3 = scenarios[2]["waypoints"]
            .as_array()
            .unwrap()
            .iter()
            .find(|w| w["action"] == "swim")
            .unwrap();
        pond.add(f(swim3, "compatibility") > 0.9);

        let ab = &s["ablation"];
        let full = by(ab, "all costs");
        no_vis.add(
            m(by(ab, "without visibility"), "visible_fraction") < m(full, "visible_fraction") - 0.1,
        );
        no_dist.add(m(by(ab, "without distance"), "mean_distance") > m(full, "mean_distance"));
        no_smooth.add(m(by(ab, "without smoothness"), "max_turn_deg") > m(full, "max_turn_deg"));
        let trad = by(ab, "traditional A*");
        trad_short.add(m(trad, "length") < m(full, "length"));
        trad_blind.add(
            m(trad, "mean_distance") > m(full, "mean_distance")
                || m(trad, "visible_fraction") < m(full, "visible_fraction"),
        );
        no_compat.add(mean_compat(by(ab, "without compatibility")) < mean_compat(full) - 0.2);

        let study = s["user_study_conditions"].as_array().unwrap();
        assert!(study[0]["draws"].as_u64().unwrap() >= 20, "{}", study[0]);
        let ours = m(&study[3], "visible_fraction");
        over_random.add(ours >= m(&study[0], "visible_fraction"));
        over_designer.add(ours >= m(&study[1], "visible_fraction"));
    }
    let rates = [
        visible,
        percentile,
        pond,
        no_vis,
        no_dist,
        no_smooth,
        trad_short,
        trad_blind,
        no_compat,
        over_random,
        over_designer,
    ];
    for r in &rates {
        println!(
            "{:<50} {:>3}/{:<3} = {:.2} (≥ {:.2})",
            r.name,
            r.passed,
            r.of,
            r.rate(),
            r.at_least
        );
    }
    // Averaged over the seeds, the paper's figure-8 and user-study claims hold by a margin.
    let across = |variant: &str, k: &str| {
        mean(runs.iter().map(|s| {
            let v = by(&s["ablation"], variant);
            if k == "compatibility" {
                mean_compat(v)
            } else {
                m(v, k)
            }
        }))
    };
    let full_vis = across("all costs", "visible_fraction");
    println!("mean visible: all costs {full_vis:.2}");
    assert!(across("without visibility", "visible_fraction") < full_vis - 0.3);
    assert!(across("traditional A*", "visible_fraction") < full_vis - 0.05);
    assert!(across("traditional A*", "length") < across("all costs", "length"));
    assert!(
        across("without compatibility", "compatibility")
            < across("all costs", "compatibility") - 0.3
    );
    // The fair random baseline (waypoints the user sees) is about as visible as ours on
    // average (measured: 0.92 vs 0.91): ours wins on compatibility at no loss of visibility.
    let study_mean = |k: usize, key: &str| {
        mean(runs.iter().map(|s| {
            let c = &s["user_study_conditions"][k];
            if key == "compatibility" {
                f(c, "mean_compatibility")
            } else {
                m(c, key)
            }
        }))
    };
    let (ours, random) = (
        study_mean(3, "visible_fraction"),
        study_mean(0, "visible_fraction"),
    );
    println!("mean visible: ours {ours:.2}, random in view {random:.2}");
    assert!(ours > random - 0.05, "ours {ours} vs random {random}");
    let (ours, random) = (
        study_mean(3, "compatibility"),
        study_mean(0, "compatibility"),
    );
    println!("mean compatibility: ours {ours:.2}, random in view {random:.2}");
    assert!(ours > random + 0.3, "ours {ours} vs random {random}");
    let failing: Vec<String> = rates
        .iter()
        .filter(|r| r.rate() < r.at_least)
        .map(|r| format!("{}: {:.2} < {:.2}", r.name, r.rate(), r.at_least))
        .collect();
    assert!(failing.is_empty(), "below their pass rates: {failing:#?}");
    let _ = std::fs::remove_dir_all(&dir);
}
