//! `dragonpath bench`: cold plans and warm replans on a procedural scene, as JSON.

use dragonpath::bake::procedural::{Preset, generate_with_layout};
use dragonpath::bake::{BakeParams, bake};
use dragonpath::plan::astar::{SearchSpace, search};
use dragonpath::plan::cost::CostField;
use dragonpath::plan::pose::EYE_HEIGHT;
use dragonpath::plan::{
    Creature, Mode, PlanParams, PlanRequest, Prepared, StoryStep, UserPose, plan_with,
    replan_request,
};
use dragonpath::scene::Scene;
use glam::Vec3;
use rand::{RngExt, SeedableRng};
use std::time::Instant;

/// Percentile (nearest rank) of unsorted samples.
pub fn percentile(v: &[f64], q: f64) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    if s.is_empty() {
        return f64::NAN;
    }
    s[((q * s.len() as f64).ceil() as usize).clamp(1, s.len()) - 1]
}

/// User poses on open ground of the preset, seeded.
pub fn poses(
    scene: &Scene,
    layout: &dragonpath::bake::procedural::Layout,
    n: usize,
    seed: u64,
) -> Vec<UserPose> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let half = layout.size * 0.4;
    let mut out = Vec::new();
    while out.len() < n {
        let (x, z) = (rng.random_range(-half..half), rng.random_range(-half..half));
        if let Some(eye) = layout.standing_eye(scene, x, z, EYE_HEIGHT) {
            out.push(UserPose::looking(eye, rng.random_range(0.0..360.0), 5.0));
        }
    }
    out
}

/// Runs the benchmark and returns the JSON report.
pub fn run(preset: Preset, runs: usize) -> Result<serde_json::Value, Box<dyn std::error::Error>> {
    let (soup, layout) = generate_with_layout(preset, 1);
    let scene = bake(&soup, &BakeParams::default(), None)?;
    scene.exact_mesh();
    let prepared = Prepared::new(&scene);
    let story: Vec<StoryStep> = ["sleep", "sit", "swim"].map(StoryStep::new).to_vec();
    let mut cold = Vec::new();
    let mut warm = Vec::new();
    let (mut exp, mut exp_ms) = (0u64, 0.0f64);
    for (i, pose) in poses(&scene, &layout, runs, 7).into_iter().enumerate() {
        let mut req = PlanRequest::new(pose, story.clone());
        req.params.seed = i as u64 + 1;
        let t = Instant::now();
        let first = plan_with(&scene, &prepared, &req, None)?;
        cold.push(t.elapsed().as_secs_f64() * 1e3);
        exp += first.expansions;
        exp_ms += f64::from(first.timings.anneal_ms);
        // The user takes a step of 1 m sideways; the creature is 10 % along its curve.
        let side = pose.orientation * Vec3::X;
        let moved = UserPose {
            eye: pose.eye + side,
            ..pose
        };
        let t_c = first.curve.t_at_length(first.curve.length() * 0.1);
        let creature = Creature {
            position: first.curve.eval(t_c),
            heading: first.curve.tangent(t_c),
        };
        let done = first
            .waypoints
            .iter()
            .filter(|w| w.curve_t <= t_c)
            .count()
            .min(story.len() - 1);
        let params = PlanParams {
            seed: i as u64 + 1,
            ..Default::default()
        };
        let t = Instant::now();
        let req2 = replan_request(&first, done, creature, vec![moved], params)?;
        let next = plan_with(&scene, &prepared, &req2, None)?;
        warm.push(t.elapsed().as_secs_f64() * 1e3);
        exp += next.expansions;
        exp_ms += f64::from(next.timings.anneal_ms);
    }
    // Raw search rate: modified and traditional A* between random flyable leaves.
    let o = scene.octree();
    let flyable: Vec<u32> = (0..o.leaf_count() as u32)
        .filter(|&l| o.is_flyable(l))
        .collect();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let pose = poses(&scene, &layout, 1, 11)[0];
    let viewers = [pose];
    let mut rate = |mode: Mode| {
        let params = PlanParams {
            mode,
            ..Default::default()
        };
        let mut field = CostField::new(&scene, &prepared, &params, &viewers);
        let mut space = SearchSpace::new(o.leaf_count());
        let t = Instant::now();
        let mut n = 0u64;
        for _ in 0..40 {
            let (a, b) = (
                flyable[rng.random_range(0..flyable.len())],
                flyable[rng.random_range(0..flyable.len())],
            );
            if let Some(s) = search(
                &mut field,
                &mut space,
                a,
                b,
                Vec3::ZERO,
                false,
                dragonpath::plan::astar::MAX_EXPANSIONS,
            ) {
                n += u64::from(s.expansions);
            }
        }
        n as f64 / t.elapsed().as_secs_f64()
    };
    let modified_rate = rate(Mode::Flying);
    let traditional_rate = rate(Mode::Traditional);
    let stat = |v: &[f64]| serde_json::json!({ "p50": percentile(v, 0.5), "p99": percentile(v, 0.99), "mean": v.iter().sum::<f64>() / v.len() as f64, "runs": v.len() });
    let ffi_report = ffi(&scene, pose, runs.max(10));
    Ok(serde_json::json!({
        "c_abi": ffi_report,
        "preset": format!("{preset:?}").to_lowercase(),
        "leaves": o.leaf_count(),
        "story": ["sleep", "sit", "swim"],
        "cold_plan_ms": stat(&cold),
        "warm_replan_ms": stat(&warm),
        "astar_expansions_per_s": exp as f64 / (exp_ms / 1e3),
        "astar_modified_search_expansions_per_s": modified_rate,
        "astar_traditional_search_expansions_per_s": traditional_rate,
        "threads": 1,
    }))
}

/// Main-thread cost of the C ABI's `request_replan` and `poll`, and request → result latency
/// against the planner's own time, on `scene` through the real exported functions.
pub fn ffi(scene: &Scene, pose: UserPose, runs: usize) -> serde_json::Value {
    use dragonpath::ffi::*;
    let bytes = scene.to_bytes();
    let mut s: *mut DpScene = std::ptr::null_mut();
    let mut p: *mut DpPlanner = std::ptr::null_mut();
    // SAFETY: valid pointers to locals and the byte buffer; handles freed below.
    unsafe {
        assert_eq!(
            dp_scene_load_memory(bytes.as_ptr(), bytes.len(), &mut s),
            DpStatus::Ok
        );
        assert_eq!(dp_planner_create(s, std::ptr::null(), &mut p), DpStatus::Ok);
        let mut story = [0u32; 3];
        for (k, name) in [c"sleep", c"sit", c"swim"].iter().enumerate() {
            assert_eq!(
                dp_scene_find_action(s, name.as_ptr(), &mut story[k]),
                DpStatus::Ok
            );
        }
        assert_eq!(
            dp_planner_set_story(p, story.as_ptr(), 3, std::ptr::null(), std::ptr::null()),
            DpStatus::Ok
        );
    }
    let q = pose.orientation;
    let mut req = DpReplanRequest {
        struct_size: std::mem::size_of::<DpReplanRequest>() as u32,
        pose: DpPose {
            eye: DpVec3 {
                x: pose.eye.x,
                y: pose.eye.y,
                z: pose.eye.z,
            },
            orientation: DpQuat {
                x: q.x,
                y: q.y,
                z: q.z,
                w: q.w,
            },
            vfov_deg: pose.vfov_deg,
            aspect: pose.aspect,
            near_m: pose.near,
            far_m: pose.far,
        },
        ..Default::default()
    };
    let (mut request_us, mut poll_us, mut overhead) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..runs {
        req.pose.eye.x = pose.eye.x + (i % 5) as f32;
        let mut t = 0u64;
        let t0 = Instant::now();
        // SAFETY: live planner, valid request and out-pointer.
        let st = unsafe { dp_planner_request_replan(p, &req, &mut t) };
        request_us.push(t0.elapsed().as_secs_f64() * 1e6);
        assert_eq!(st, DpStatus::Ok);
        let mut state = 0u32;
        // Polls while it runs (their cost is what the main loop pays), a few per plan.
        for _ in 0..8 {
            let t1 = Instant::now();
            // SAFETY: live planner, valid out-pointer.
            unsafe { dp_planner_poll(p, t, &mut state) };
            poll_us.push(t1.elapsed().as_secs_f64() * 1e6);
        }
        // SAFETY: live planner, valid out-pointer.
        unsafe { dp_planner_wait(p, t, 60_000, &mut state) };
        let e2e_ms = t0.elapsed().as_secs_f64() * 1e3;
        let mut r: *mut DpResult = std::ptr::null_mut();
        let mut m = DpPlanMetrics::default();
        // SAFETY: live planner; the result is freed right away.
        unsafe {
            if dp_planner_take_result(p, t, &mut r) == DpStatus::Ok {
                dp_result_metrics(r, &mut m);
                dp_result_free(r);
                overhead.push((e2e_ms - f64::from(m.plan_ms)) / f64::from(m.plan_ms).max(1e-6));
            }
        }
    }
    // SAFETY: handles from above, freed once.
    unsafe {
        dp_planner_free(p);
        dp_scene_free(s);
    }
    let stat = |v: &[f64]| serde_json::json!({ "p50": percentile(v, 0.5), "p99": percentile(v, 0.99), "samples": v.len() });
    serde_json::json!({
        "request_replan_us": stat(&request_us),
        "poll_us": stat(&poll_us),
        "end_to_end_overhead_fraction": stat(&overhead),
        "note": "end to end = request until dp_planner_wait returns; overhead = (end to end - plan time) / plan time",
    })
}
