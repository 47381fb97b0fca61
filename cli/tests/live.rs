//! `dragonpath demo --live`: the simulated spatial-mapping session, checked on its JSON over
//! three seeds (the full 60 s walk; a run takes a couple of seconds). What is asserted held on
//! every seed tried (1–10): the world after all its updates equals a full bake of its final
//! chunks, and no sample of the flown curves lies in a solid leaf or inside a pedestrian.
//! Points where the creature holds still (resting at a story's end) are counted apart
//! (`still_obstacle_hits`): pedestrians sometimes walk into a resting creature, so they are
//! reported, not asserted.

mod common;

use serde_json::Value;

fn run_live(seed: u64, figures: bool) -> (Value, std::path::PathBuf) {
    let dir = std::env::temp_dir().join(format!("dp-live-test-{seed}-{}", std::process::id()));
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_dragonpath"));
    cmd.args([
        "demo",
        "--live",
        "--json",
        "--seed",
        &seed.to_string(),
        "--out",
    ])
    .arg(&dir);
    if !figures {
        cmd.arg("--no-figures");
    }
    let out = cmd.output().expect("the live demo runs");
    assert!(
        out.status.success(),
        "demo --live failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    (
        serde_json::from_slice(&out.stdout).expect("JSON on stdout"),
        dir,
    )
}

fn n(v: &Value, k: &str) -> u64 {
    v[k].as_u64()
        .unwrap_or_else(|| panic!("{k} missing in {v}"))
}

#[test]
fn live_sessions_end_equal_to_a_full_bake_and_never_fly_into_anything() {
    for seed in [1u64, 2, 3] {
        let (s, dir) = run_live(seed, seed == 1);
        let ctx = format!("seed {seed}: {s}");
        assert_eq!(s["final_matches_full_bake"], true, "{ctx}");
        assert_eq!(
            s["bytes_in_memory"]["world"], s["bytes_in_memory"]["full_bake"],
            "{ctx}"
        );
        // Issue 16's memory goal: the world, its chunks' cells included, within 10 % of a bake.
        assert!(
            s["bytes_in_memory"]["world_total_over_full_bake"]
                .as_f64()
                .unwrap()
                <= 1.10,
            "{ctx}"
        );
        assert!(n(&s, "updates") > 0, "{ctx}");
        assert!(n(&s, "chunks_revealed") > 0, "{ctx}");
        assert!(n(&s, "replans") > 0, "{ctx}");
        assert!(n(&s, "creature_samples") > 100, "{ctx}");
        assert_eq!(n(&s, "creature_in_solid_samples"), 0, "{ctx}");
        assert_eq!(n(&s, "creature_obstacle_hits"), 0, "{ctx}");
        assert_eq!(n(&s, "still_in_solid_samples"), 0, "{ctx}");
        // The handover joins the flown curve: no jump where a replan takes over.
        assert!(s["handover_max_jump_m"].as_f64().unwrap() < 1e-3, "{ctx}");
        let ms = &s["update_ms"];
        assert!(ms["p50"].as_f64().unwrap() > 0.0, "{ctx}");
        assert!(dir.join("live.json").is_file());
        if seed == 1 {
            assert!(dir.join("live-session.png").is_file());
            common::assert_page_loads(&dir.join("live.html"), None);
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
