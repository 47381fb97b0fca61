//! `dragonpath bench --stream`: a user walks through a procedural scene stored by region while
//! a streaming scene keeps the regions around them loaded and a planner replans every second
//! of the walk. Reports the heap the stream and its planner hold (glibc `mallinfo2`, with the
//! baked scene freed first), region load and snapshot times, and the plans' view of unknown
//! regions.

use crate::bench::{heap_bytes, summary};
use dragonpath::bake::procedural::{Preset, generate_with_layout};
use dragonpath::bake::{BakeParams, bake};
use dragonpath::plan::{PlanParams, StoryStep, UserPose};
use dragonpath::runtime::stream::{StreamParams, StreamingScene};
use dragonpath::runtime::{JobState, ReplanInput, ReplanService, SceneSource};
use glam::Vec3;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// What the walk is.
pub struct WalkOptions {
    /// Walk length, metres.
    pub walk_m: f32,
    /// Walking speed, metres per second of walk time.
    pub speed_mps: f32,
    /// Walk seconds per real second (> 1 walks faster than the loader would need to keep up).
    pub speedup: f32,
    /// Region edge, metres.
    pub region_m: f32,
    /// Engine frames per real second.
    pub hz: f32,
}

pub fn run(
    preset: Preset,
    o: &WalkOptions,
) -> Result<serde_json::Value, Box<dyn std::error::Error>> {
    let t0 = Instant::now();
    let (soup, layout) = generate_with_layout(preset, 1);
    let mut scene = bake(&soup, &BakeParams::default(), None)?;
    let bake_s = t0.elapsed().as_secs_f64();
    scene.set_region_size(Some(o.region_m));
    let dir = std::env::temp_dir().join(format!("dp-bench-stream-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let path = dir.join("scene.dpscene");
    scene.save(&path)?;
    let file_bytes = std::fs::metadata(&path)?.len();
    let whole_leaves = scene.octree().leaf_count();
    let whole_heap_bytes = scene.info().bytes_in_memory;
    let story: Vec<StoryStep> = scene
        .actions()
        .iter()
        .filter(|a| ["sleep", "sit", "swim"].contains(&a.as_str()))
        .map(|a| StoryStep::new(a))
        .collect();
    // The walk: along the diagonal through the centre, `walk_m` long, on the terrain.
    let half = 0.5 * o.walk_m / std::f32::consts::SQRT_2;
    let a = Vec3::new(-half, 0.0, -half);
    let b = Vec3::new(half, 0.0, half);
    let at = |s: f32| {
        let p = a + (b - a) * (s / o.walk_m).clamp(0.0, 1.0);
        layout.eye_at(p.x, p.z, dragonpath::plan::pose::EYE_HEIGHT)
    };
    drop(scene);
    drop(soup);
    let heap0 = heap_bytes();
    // The resident set from here on: the bake's freed memory handed back, the peak reset.
    let rss0_mb = reset_peak_rss();

    let stream = Arc::new(StreamingScene::open(&path, StreamParams::default())?);
    let regions = stream.regions().len();
    let service = ReplanService::with_source(stream.clone() as Arc<dyn SceneSource>, None)?;
    let story = Arc::new(story);
    let params = Arc::new(PlanParams::default());
    // Settle at the start before walking (an app's loading screen).
    let t_first = Instant::now();
    stream.set_focus(at(0.0));
    stream.wait_settled(Duration::from_secs(120));
    let first_load_ms = t_first.elapsed().as_secs_f64() * 1e3;

    let frame = Duration::from_secs_f32(1.0 / o.hz);
    let walk_per_frame = o.speed_mps * o.speedup / o.hz;
    let frames = (o.walk_m / walk_per_frame).ceil() as usize;
    let replan_every = o.hz.round().max(1.0) as usize; // one real second
    let (mut heap_max, mut resident_max) = (0u64, 0u64);
    let mut heap_curve = Vec::new();
    let mut plan_ms = Vec::new();
    let mut unknown_plans = 0usize;
    let mut unknown_max = 0u32;
    let mut failed = Vec::new();
    let mut snapshot_us = Vec::new();
    let mut tickets: Vec<u64> = Vec::new();
    let start = Instant::now();
    for f in 0..frames {
        let s = f as f32 * walk_per_frame;
        let eye = at(s);
        stream.set_focus(eye);
        if f % replan_every == 0 {
            let heading = (b - a).normalize();
            let yaw = heading.x.atan2(-heading.z).to_degrees();
            let pose = UserPose::looking(eye, yaw, 0.0);
            let t = Instant::now();
            let snap = stream.snapshot();
            snapshot_us.push(t.elapsed().as_secs_f64() * 1e6);
            drop(snap);
            tickets.push(service.request(
                ReplanInput {
                    viewers: vec![pose],
                    creature: None,
                    actions_done: 0,
                    handover: None,
                },
                story.clone(),
                params.clone(),
            ));
            let st = stream.stats();
            resident_max = resident_max.max(st.resident_bytes);
            let h = heap_bytes().saturating_sub(heap0);
            heap_max = heap_max.max(h);
            heap_curve.push(serde_json::json!({"walk_m": s, "heap_mb": h as f64 / 1048576.0,
                "resident_regions": st.resident, "region_mb": st.resident_bytes as f64 / 1048576.0}));
        }
        // Results as they come, without waiting.
        tickets.retain(|&t| match service.poll(t) {
            Ok(JobState::Done(p)) => {
                plan_ms.push(f64::from(p.timings.total_ms));
                if p.unknown_nearby > 0 {
                    unknown_plans += 1;
                    unknown_max = unknown_max.max(p.unknown_nearby);
                }
                false
            }
            Ok(JobState::Failed(e)) => {
                failed.push(e.to_string());
                false
            }
            Ok(JobState::Cancelled) | Err(_) => false,
            Ok(_) => true,
        });
        let next = start + frame * (f as u32 + 1);
        if let Some(d) = next.checked_duration_since(Instant::now()) {
            std::thread::sleep(d);
        }
    }
    let walk_s = start.elapsed().as_secs_f64();
    let rss_peak_mb = proc_status_mb("VmHWM:");
    let st = stream.stats();
    drop(service);
    let load: Vec<f64> = st.load_ms.iter().map(|&x| f64::from(x)).collect();
    let publish: Vec<f64> = st.publish_ms.iter().map(|&x| f64::from(x)).collect();
    std::fs::remove_dir_all(&dir).ok();
    failed.truncate(5);
    Ok(serde_json::json!({
        "preset": format!("{preset:?}").to_lowercase(),
        "bake_s": bake_s,
        "file_bytes": file_bytes,
        "whole_scene": {"leaves": whole_leaves, "bytes_in_memory": whole_heap_bytes},
        "regions": regions,
        "region_m": o.region_m,
        "stream_params": StreamParams::default(),
        "walk": {"m": o.walk_m, "speed_mps": o.speed_mps, "speedup": o.speedup, "frames": frames, "real_s": walk_s},
        "first_load_ms": first_load_ms,
        "heap_mb_max": heap_max as f64 / 1048576.0,
        "rss_mb_before_stream": rss0_mb,
        "rss_mb_peak_during_walk": rss_peak_mb,
        "region_data_mb_max": resident_max as f64 / 1048576.0,
        "heap_curve": heap_curve,
        "region_load_ms": summary(&load),
        "snapshot_publish_ms": summary(&publish),
        "snapshot_take_us": summary(&snapshot_us),
        "loaded_total": st.loaded_total,
        "dropped_total": st.dropped_total,
        "over_budget_at_end": st.over_budget,
        "load_errors": st.last_error,
        "plans": {"done": plan_ms.len(), "failed": failed, "plan_ms": summary(&plan_ms),
                  "with_unknown_nearby": unknown_plans, "unknown_nearby_max": unknown_max},
    }))
}

pub fn print(r: &serde_json::Value) {
    println!(
        "{} walk {} m at {} m/s ×{}: {} regions of {} m, file {:.0} MB (whole scene in memory {:.0} MB)",
        r["preset"].as_str().unwrap_or(""),
        r["walk"]["m"],
        r["walk"]["speed_mps"],
        r["walk"]["speedup"],
        r["regions"],
        r["region_m"],
        r["file_bytes"].as_f64().unwrap_or(0.0) / 1048576.0,
        r["whole_scene"]["bytes_in_memory"].as_f64().unwrap_or(0.0) / 1048576.0
    );
    println!(
        "heap max {:.1} MiB (region data {:.1} MiB), resident set {:.0} MiB before the stream, peak {:.0} MiB during the walk; first load {:.0} ms",
        r["heap_mb_max"].as_f64().unwrap_or(0.0),
        r["region_data_mb_max"].as_f64().unwrap_or(0.0),
        r["rss_mb_before_stream"].as_f64().unwrap_or(f64::NAN),
        r["rss_mb_peak_during_walk"].as_f64().unwrap_or(f64::NAN),
        r["first_load_ms"].as_f64().unwrap_or(0.0)
    );
    let s = |v: &serde_json::Value| {
        format!(
            "p50 {:.2} p99 {} max {:.2} (n {})",
            v["p50"].as_f64().unwrap_or(f64::NAN),
            v["p99"].as_f64().map_or("-".into(), |x| format!("{x:.2}")),
            v["max"].as_f64().unwrap_or(f64::NAN),
            v["samples"]
        )
    };
    println!("region load ms    {}", s(&r["region_load_ms"]));
    println!("snapshot build ms {}", s(&r["snapshot_publish_ms"]));
    println!("snapshot take µs  {}", s(&r["snapshot_take_us"]));
    println!(
        "plans {} ({} with unknown regions within D_max), plan ms {}",
        r["plans"]["done"],
        r["plans"]["with_unknown_nearby"],
        s(&r["plans"]["plan_ms"])
    );
}

/// A `/proc/self/status` line's value in MiB (`None` off Linux).
fn proc_status_mb(key: &str) -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let kb: f64 = s
        .lines()
        .find(|l| l.starts_with(key))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()?;
    Some(kb / 1024.0)
}

/// Hands freed heap back to the system and resets the peak resident set (`VmHWM`), so that
/// the peak read later is the walk's, not the bake's; returns the resident set now, MiB.
fn reset_peak_rss() -> Option<f64> {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        // SAFETY: malloc_trim has no preconditions.
        unsafe { libc::malloc_trim(0) };
        // Linux ≥ 4.0: writing 5 resets the peak resident set size.
        let _ = std::fs::write("/proc/self/clear_refs", "5");
    }
    proc_status_mb("VmRSS:")
}
