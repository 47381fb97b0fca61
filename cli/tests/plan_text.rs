//! `dragonpath plan` without `--json` says what its JSON says: each waypoint's line carries the
//! cue to look where the user cannot see ("out of view: look yaw …", the JSON's look angles)
//! exactly when no viewer sees the place, and the below-floor flag exactly when it is set; each
//! dropped step has a line. Checked over a grid of poses on a baked small scene, with the
//! default floor and with a high floor whose actions are dropped.

use serde_json::Value;
use std::path::Path;
use std::process::{Command, Output};

fn dragonpath(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_dragonpath"))
        .args(args)
        .output()
        .expect("dragonpath runs")
}

fn bake_small(dir: &Path) -> String {
    std::fs::create_dir_all(dir).unwrap();
    let scene = dir.join("small.dpscene");
    let s = scene.to_str().unwrap().to_string();
    let out = dragonpath(&["bake", "--preset", "small", "--seed", "1", "--out", &s]);
    assert!(
        out.status.success(),
        "bake: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    s
}

#[test]
fn plan_text_notes_out_of_view_below_floor_and_dropped_steps_as_the_json_flags_them() {
    let dir = std::env::temp_dir().join(format!("dp-plan-text-{}", std::process::id()));
    let scene = bake_small(&dir);
    let (mut plans, mut out_of_view, mut in_view, mut below, mut dropped) = (0, 0, 0, 0, 0);
    for (i, (x, z)) in [-40.0f32, -5.0, 30.0]
        .iter()
        .flat_map(|&x| [-40.0f32, -5.0, 30.0].map(|z| (x, z)))
        .enumerate()
    {
        for yaw in ["0", "90", "180", "-90"] {
            // Two positions in three with a floor few places reach: their steps go to the
            // best place, flagged, or are dropped.
            let floor: &[&str] = match i % 3 {
                1 => &["--min-compatibility", "0.99", "--below-floor", "best"],
                2 => &["--min-compatibility", "0.99", "--below-floor", "drop"],
                _ => &[],
            };
            let user = format!("{x},2.2,{z}");
            let mut args = vec![
                "plan",
                &scene,
                "--story",
                "sleep,sit,swim",
                "--user",
                &user,
                "--yaw",
                yaw,
            ];
            args.extend_from_slice(floor);
            let text = dragonpath(&args);
            args.push("--json");
            let json = dragonpath(&args);
            let ctx = format!("{args:?}");
            assert_eq!(text.status.success(), json.status.success(), "{ctx}");
            if !json.status.success() {
                // A pose in a wall or a story with nothing left: both runs say so.
                assert!(!text.stderr.is_empty(), "{ctx}: an error without a message");
                continue;
            }
            plans += 1;
            let v: Value = serde_json::from_slice(&json.stdout).expect("JSON on stdout");
            let text = String::from_utf8(text.stdout).unwrap();
            let lines: Vec<&str> = text.lines().collect();
            let waypoints = v["waypoints"].as_array().expect("waypoints");
            for (k, w) in waypoints.iter().enumerate() {
                let line = lines[k];
                let action = w["action"].as_str().unwrap();
                assert!(line.starts_with(action), "{ctx}: line {k} {line:?}");
                let unseen = w["visibility"].as_f64().unwrap() <= 0.0;
                let cue = format!(
                    "out of view: look yaw {:.0}°, pitch {:.0}°",
                    w["look_yaw_deg"].as_f64().unwrap(),
                    w["look_pitch_deg"].as_f64().unwrap()
                );
                assert_eq!(line.contains(&cue), unseen, "{ctx}: {line:?} vs {w}");
                assert_eq!(line.contains("out of view"), unseen, "{ctx}: {line:?}");
                let flagged = w["below_floor"].as_bool().unwrap();
                assert_eq!(
                    line.contains("below its compatibility floor"),
                    flagged,
                    "{ctx}: {line:?} vs {w}"
                );
                if unseen {
                    out_of_view += 1;
                } else {
                    in_view += 1;
                }
                below += usize::from(flagged);
            }
            let gone = v["dropped"].as_array().expect("dropped");
            for (k, d) in gone.iter().enumerate() {
                let line = lines[waypoints.len() + k];
                let want = format!(
                    "{} dropped (step {})",
                    d["action"].as_str().unwrap(),
                    d["step"]
                );
                assert!(
                    line.split_whitespace()
                        .collect::<Vec<_>>()
                        .join(" ")
                        .starts_with(&want),
                    "{ctx}: {line:?} vs {d}"
                );
            }
            assert!(
                !lines[waypoints.len() + gone.len()].contains("dropped"),
                "{ctx}: more dropped lines than dropped steps"
            );
            dropped += gone.len();
        }
    }
    // The grid meets every kind of line, so none of the checks above held vacuously.
    eprintln!(
        "{plans} plans: {in_view} waypoints in view, {out_of_view} out of view, {below} below the floor, {dropped} steps dropped"
    );
    assert!(plans >= 24, "{plans} of 36 poses planned");
    assert!(
        in_view > 0 && out_of_view > 0 && below > 0 && dropped > 0,
        "{plans} plans: {in_view} in view, {out_of_view} out, {below} below, {dropped} dropped"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn plan_trims_story_names_and_refuses_a_pitch_beyond_vertical() {
    let dir = std::env::temp_dir().join(format!("dp-plan-args-{}", std::process::id()));
    let scene = bake_small(&dir);
    let base = ["plan", &scene, "--user", "-5,2.2,-5"];
    let ok = dragonpath(&[&base[..], &["--story", "sleep, sit", "--json"]].concat());
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    let v: Value = serde_json::from_slice(&ok.stdout).expect("JSON on stdout");
    let actions: Vec<&str> = v["waypoints"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w["action"].as_str().unwrap())
        .collect();
    assert_eq!(actions, ["sleep", "sit"]);
    for (flag, value) in [
        ("--pitch", "200"),
        ("--pitch", "-91"),
        ("--pitch", "nan"),
        ("--yaw", "nan"),
        ("--yaw", "inf"),
    ] {
        let out = dragonpath(&[&base[..], &["--story", "sit", flag, value]].concat());
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{flag} {value}: {err}");
        assert!(
            err.contains(flag) && err.contains("degrees"),
            "{flag} {value}: {err}"
        );
    }
    for value in ["-0.1", "1.5", "nan"] {
        let out =
            dragonpath(&[&base[..], &["--story", "sit", "--min-compatibility", value]].concat());
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{value}: {err}");
        assert!(
            err.contains("--min-compatibility") && err.contains("[0, 1]"),
            "{value}: {err}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
