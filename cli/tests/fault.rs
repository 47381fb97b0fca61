//! Fault tests: a save killed midway, unwritable places, loading while planning.

use dragonpath::plan::{PlanParams, StoryStep, UserPose};
use dragonpath::runtime::{JobState, ReplanInput, ReplanService, SharedScene};
use dragonpath::scene::{Scene, SceneError};
use glam::Vec3;
use std::path::PathBuf;
use std::process::Command;
use std::sync::Arc;
use std::time::Duration;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dp-fault-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn bake_cmd(out: &PathBuf, seed: u32, voxel: &str) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_dragonpath"));
    c.args([
        "bake",
        "--preset",
        "small",
        "--seed",
        &seed.to_string(),
        "--min-voxel",
        voxel,
        "--json",
        "--out",
    ])
    .arg(out);
    c.stdout(std::process::Stdio::null());
    c
}

#[test]
fn killing_a_save_midway_leaves_the_old_file_intact() {
    let dir = tmp("kill");
    let path = dir.join("scene.dpscene");
    assert!(bake_cmd(&path, 1, "2").status().unwrap().success());
    let mut kept = std::fs::read(&path).unwrap();
    for round in 0..10u64 {
        let mut child = bake_cmd(&path, round as u32 + 2, "0.5").spawn().unwrap();
        std::thread::sleep(Duration::from_millis(30 + (round * 97) % 600));
        let _ = child.kill();
        let _ = child.wait();
        // Whatever happened, the file is a whole scene: the old one or the new one.
        let now = std::fs::read(&path).unwrap();
        Scene::from_bytes(&now)
            .unwrap_or_else(|e| panic!("round {round}: the scene file is damaged: {e}"));
        if now != kept {
            kept = now;
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn saving_into_an_unwritable_place_is_a_clear_error() {
    let bytes = {
        let dir = tmp("src");
        let p = dir.join("s.dpscene");
        assert!(bake_cmd(&p, 1, "2").status().unwrap().success());
        std::fs::read(p).unwrap()
    };
    let scene = Scene::from_bytes(&bytes).unwrap();
    // /proc refuses new files even to root; a missing folder is missing.
    for bad in [
        "/proc/dragonpath-test.dpscene",
        "/nonexistent-folder/x.dpscene",
    ] {
        match scene.save(std::path::Path::new(bad)) {
            Err(SceneError::Io { op, path, .. }) => {
                assert_eq!(op, "creating");
                assert!(
                    path.to_string_lossy().contains("dragonpath-test")
                        || path.to_string_lossy().contains("x.dpscene")
                );
            }
            other => panic!("{bad}: {other:?}"),
        }
    }
    let msg = scene
        .save(std::path::Path::new("/nonexistent-folder/x.dpscene"))
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("/nonexistent-folder") && msg.contains("No such file"),
        "{msg}"
    );
}

#[test]
fn loading_a_scene_while_a_planner_plans_on_the_previous_one_is_safe() {
    let dir = tmp("concurrent");
    let p = dir.join("s.dpscene");
    assert!(bake_cmd(&p, 3, "1").status().unwrap().success());
    let bytes = Arc::new(std::fs::read(&p).unwrap());
    let scene = SharedScene::new(Scene::from_bytes(&bytes).unwrap());
    let svc = ReplanService::new(scene.clone(), None).unwrap();
    drop(scene); // the service keeps it alive
    let loader = {
        let b = bytes.clone();
        std::thread::spawn(move || {
            for _ in 0..8 {
                let s = Scene::from_bytes(&b).unwrap();
                assert!(s.octree().leaf_count() > 0);
            }
        })
    };
    let story = Arc::new(vec![StoryStep::new("sit"), StoryStep::new("swim")]);
    let mut done = 0;
    for k in 0..6 {
        let pose = UserPose::looking(Vec3::new(k as f32, 3.0, 10.0), 0.0, 0.0);
        let t = svc.request(
            ReplanInput {
                viewers: vec![pose],
                creature: None,
                actions_done: 0,
                handover: None,
            },
            story.clone(),
            Arc::new(PlanParams::default()),
        );
        match svc.wait(t, Duration::from_secs(60)).unwrap() {
            JobState::Done(p) => {
                assert_eq!(p.waypoints.len(), 2);
                done += 1;
            }
            other => panic!("{other:?}"),
        }
    }
    loader.join().unwrap();
    assert_eq!(done, 6);
    let _ = std::fs::remove_dir_all(&dir);
}
