//! `dragonpath bench`: cold plans and warm replans on a procedural scene, as JSON.

use dragonpath::bake::procedural::{Preset, generate_with_layout};
use dragonpath::bake::{BakeParams, bake};
use dragonpath::plan::astar::{SearchSpace, search};
use dragonpath::plan::cost::CostField;
use dragonpath::plan::{
    Creature, Mode, PlanParams, PlanRequest, Prepared, StoryStep, UserPose, look_toward, plan_with,
    replan_request,
};
use dragonpath::scene::Scene;
use glam::Vec3;
use rand::{RngExt, SeedableRng};
use std::time::{Duration, Instant};

/// Percentile (nearest rank) of unsorted samples.
pub fn percentile(v: &[f64], q: f64) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    if s.is_empty() {
        return f64::NAN;
    }
    s[((q * s.len() as f64).ceil() as usize).clamp(1, s.len()) - 1]
}

/// What `dragonpath bench` plans on.
pub enum Target {
    /// A procedural preset, baked with the default parameters (seed 1).
    Preset(Preset),
    /// A scene file.
    File(std::path::PathBuf),
}

/// How much `dragonpath bench` measures.
pub struct Options {
    /// Cold plans (each followed by a warm replan) through the Rust API.
    pub runs: usize,
    /// Frames of the simulated engine loop through the C ABI (one request and one poll each).
    pub frames: usize,
    /// Frame rate of that loop, Hz.
    pub hz: f64,
}

/// Percentiles of samples for the JSON. A percentile is given only where the samples resolve
/// it (p99 from ≥ 100 samples, p99.9 from ≥ 1,000): below that the nearest rank is the
/// maximum, which `max` already says.
pub fn summary(v: &[f64]) -> serde_json::Value {
    let q = |p: f64, need: usize| (v.len() >= need).then(|| percentile(v, p));
    serde_json::json!({
        "p50": q(0.5, 1),
        "p90": q(0.9, 10),
        "p99": q(0.99, 100),
        "p99_9": q(0.999, 1000),
        "max": v.iter().copied().fold(f64::NAN, f64::max),
        "mean": v.iter().sum::<f64>() / v.len().max(1) as f64,
        "samples": v.len(),
    })
}

/// The median of one phase of plans' timings, milliseconds.
fn phase_median(
    t: &[dragonpath::plan::Timings],
    phase: fn(&dragonpath::plan::Timings) -> f32,
) -> f64 {
    let v: Vec<f64> = t.iter().map(|x| f64::from(phase(x))).collect();
    percentile(&v, 0.5)
}

/// Heap bytes in use by this process (glibc's `mallinfo2`, summed over its arenas: live
/// allocations, mapped ones included), or 0 where that is not available. Unlike the resident
/// set it does not hide an allocation in memory an earlier one freed.
pub fn heap_bytes() -> u64 {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        // SAFETY: mallinfo2 has no preconditions.
        let m = unsafe { libc::mallinfo2() };
        (m.uordblks + m.hblkhd) as u64
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    {
        0
    }
}

/// `n` users standing where eval's users stand ([`crate::situations::stand`]), seeded.
pub fn poses(scene: &Scene, prepared: &Prepared, n: usize, seed: u64) -> Vec<UserPose> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    (0..n * 20)
        .filter_map(|_| crate::situations::stand(scene, prepared, &mut rng))
        .take(n)
        .collect()
}

/// The bench's story: sleep, sit, swim where the scene has them, else its first three actions.
fn story_of(scene: &Scene) -> Vec<String> {
    let names = scene.actions();
    let want = ["sleep", "sit", "swim"];
    if want.iter().all(|w| names.iter().any(|n| n == w)) {
        want.map(String::from).to_vec()
    } else {
        names.iter().take(3).cloned().collect()
    }
}

/// Runs the benchmark and returns the JSON report.
pub fn run(
    target: &Target,
    opt: &Options,
) -> Result<serde_json::Value, Box<dyn std::error::Error>> {
    let t = Instant::now();
    let (scene, name) = match target {
        Target::Preset(p) => {
            let (soup, _) = generate_with_layout(*p, 1);
            (
                bake(&soup, &BakeParams::default(), None)?,
                format!("{p:?}").to_lowercase(),
            )
        }
        Target::File(f) => (
            Scene::load(f).map_err(|e| crate::named(f, e))?,
            f.display().to_string(),
        ),
    };
    let bake_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    scene.exact_mesh();
    let prepared = Prepared::new(&scene);
    let setup_ms = t.elapsed().as_secs_f64() * 1e3;
    let story_names = story_of(&scene);
    let story: Vec<StoryStep> = story_names.iter().map(|n| StoryStep::new(n)).collect();
    let all_poses = poses(&scene, &prepared, opt.runs.max(2), 7);
    if all_poses.len() < 2 {
        return Err(format!("{name}: found no open ground to stand the user on").into());
    }
    let mut cold = Vec::new();
    let (mut quick_ms, mut quick_ratio) = (Vec::new(), Vec::new());
    let mut warm = Vec::new();
    let mut warm_done = Vec::new();
    let mut warm_phases: Vec<dragonpath::plan::Timings> = Vec::new();
    let (mut exp, mut exp_ms) = (0u64, 0.0f64);
    for (i, &pose) in all_poses.iter().enumerate().take(opt.runs) {
        let mut req = PlanRequest::new(pose, story.clone());
        req.params.seed = i as u64 + 1;
        let t = Instant::now();
        let first = plan_with(&scene, &prepared, &req, None)?;
        cold.push(t.elapsed().as_secs_f64() * 1e3);
        // The same plan with the quick deadline: its time, and its cost against the full one.
        let mut q = req.clone();
        q.params.deadline_ms = Some(QUICK_DEADLINE_MS);
        let t = Instant::now();
        let quick = plan_with(&scene, &prepared, &q, None)?;
        quick_ms.push(t.elapsed().as_secs_f64() * 1e3);
        quick_ratio.push(f64::from(quick.costs.total / first.costs.total));
        exp += first.expansions;
        exp_ms += f64::from(first.timings.anneal_ms);
        // The user takes a step of 1 m sideways; the creature is 10 % along its curve. The
        // replan plans the whole story again (no action done), as long as the cold plan.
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
        let params = PlanParams {
            seed: i as u64 + 1,
            ..Default::default()
        };
        let t = Instant::now();
        let req2 = replan_request(&first, 0, creature, vec![moved], params.clone())?;
        let next = plan_with(&scene, &prepared, &req2, None)?;
        warm.push(t.elapsed().as_secs_f64() * 1e3);
        warm_phases.push(next.timings.clone());
        exp += next.expansions;
        exp_ms += f64::from(next.timings.anneal_ms);
        // The replan after an action: the first one done, the creature resting at its place.
        if let Some(w) = first.waypoints.first().filter(|_| story.len() > 1) {
            let at = Creature {
                position: w.position,
                heading: first.curve.tangent(w.curve_t),
            };
            let t = Instant::now();
            let req3 = replan_request(&first, 1, at, vec![moved], params)?;
            plan_with(&scene, &prepared, &req3, None)?;
            warm_done.push(t.elapsed().as_secs_f64() * 1e3);
        }
    }
    let astar = astar_rates(&scene, &prepared, all_poses[0]);
    let bytes = scene.to_bytes();
    let first = first_request(&bytes, &story_names, &all_poses[..all_poses.len().min(5)])?;
    let engine = engine_loop(&bytes, &story_names, all_poses[1], opt)?;
    let contention = poll_contention(&bytes, &story_names, all_poses[1], 200_000)?;
    Ok(serde_json::json!({
        "scene": name,
        "leaves": scene.octree().leaf_count(),
        "scene_file_bytes": bytes.len(),
        "bake_or_load_s": bake_s,
        "per_scene_setup_ms": setup_ms,
        "story": story_names,
        "threads": 1,
        "cold_plan_ms": summary(&cold),
        // Each cold plan's pose and time, so a slow one can be planned again with `dragonpath
        // plan SCENE --story STORY --user X,Y,Z --yaw Y --pitch P --seed S`.
        "cold_plans": all_poses.iter().zip(&cold).enumerate().map(|(i, (p, ms))| {
            let (yaw, pitch) = look_toward(Vec3::ZERO, p.orientation * Vec3::NEG_Z);
            serde_json::json!({"user": p.eye.to_array(), "yaw_deg": yaw, "pitch_deg": pitch, "seed": i + 1, "ms": ms})
        }).collect::<Vec<_>>(),
        // Cold plans with deadline_ms = QUICK_DEADLINE_MS: what an engine trades for a bounded
        // first plan (at least one of the beam's starts is priced, so a plan may take a little longer).
        "cold_plan_with_deadline": {
            "deadline_ms": QUICK_DEADLINE_MS,
            "ms": summary(&quick_ms),
            "cost_over_full_p50": percentile(&quick_ratio, 0.5),
            "cost_over_full_p90": (quick_ratio.len() >= 10).then(|| percentile(&quick_ratio, 0.9)),
            "cost_over_full_max": quick_ratio.iter().copied().fold(f64::NAN, f64::max),
            "over_5pct_share": quick_ratio.iter().filter(|&&r| r > 1.05).count() as f64 / quick_ratio.len().max(1) as f64,
        },
        "warm_replan_ms": summary(&warm),
        "warm_replan_one_done_ms": summary(&warm_done),
        // Where a warm replan's time goes (each phase's own median, so they need not add up).
        "warm_replan_phases_ms": {
            "setup": phase_median(&warm_phases, |t| t.setup_ms),
            "anneal": phase_median(&warm_phases, |t| t.anneal_ms),
            "curve": phase_median(&warm_phases, |t| t.curve_ms),
            "metrics": phase_median(&warm_phases, |t| t.metrics_ms),
        },
        "astar_expansions_per_s": exp as f64 / (exp_ms / 1e3),
        "astar": astar,
        "first_request": first,
        "engine_loop": engine,
        "poll_under_contention_us": contention,
        "notes": {
            "warm_replan": "the whole story again (no action done) after a 1 m step, creature 10 % along the cold plan's curve, warm-started from it",
            "warm_replan_one_done": "the same step, the first action done: the rest of the story from the creature at its place, warm-started (the replan an engine makes as the story goes on)",
            "percentiles": "p99 only from >= 100 samples, p99.9 from >= 1000 (else null: the nearest rank would be the maximum)",
            "cold_plans": "each cold plan's pose, annealer seed and time: `dragonpath plan SCENE --story (story) --user X,Y,Z --yaw Y --pitch P --seed S` plans it again (on a scene baked with `dragonpath bake --preset P --seed 1`)",
            "warm_replan_phases_ms": "the same-story-length warm replans' phases from the plan's own timings, each phase's median (so they need not add up to the replan's median)",
        },
    }))
}

#[cfg(cpp_grid_astar)]
unsafe extern "C" {
    /// The plain grid A* of `cli/src/grid_astar.cpp`: `searches` searches between random open
    /// cells of an `nx × ny × nz` grid with `blocked_share` of its cells blocked; returns the
    /// expansions, writes the seconds the searches took, how many reached their goal and the
    /// cells on their paths.
    fn dp_cpp_grid_astar(
        nx: u32,
        ny: u32,
        nz: u32,
        blocked_share: f64,
        connectivity: u32,
        searches: u32,
        seed: u64,
        seconds: *mut f64,
        found: *mut u32,
        cells_on_paths: *mut u64,
    ) -> u64;
}

/// The C++ reference grid: about twice the campus's leaves, flat like a campus.
const CPP_GRID: [u32; 3] = [128, 32, 128];
/// Share of the reference grid's cells blocked.
const CPP_GRID_BLOCKED: f64 = 0.2;

/// A* alone between random flyable leaves: expansions per second of the modified search
/// (the paper's costs) and the traditional one, and the traditional one against the
/// `pathfinding` crate's A* on the same graph (same leaves, passability, Euclidean costs and
/// heuristic; its successors are an iterator over the same adjacency, no allocation).
fn astar_rates(scene: &Scene, prepared: &Prepared, pose: UserPose) -> serde_json::Value {
    use dragonpath::plan::astar::{MAX_EXPANSIONS, passable};
    let o = scene.octree();
    let flyable: Vec<u32> = (0..o.leaf_count() as u32)
        .filter(|&l| o.is_flyable(l))
        .collect();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let pairs: Vec<(u32, u32)> = (0..40)
        .map(|_| {
            (
                flyable[rng.random_range(0..flyable.len())],
                flyable[rng.random_range(0..flyable.len())],
            )
        })
        .collect();
    let viewers = [pose];
    let ours = |mode: Mode| {
        let params = PlanParams {
            mode,
            ..Default::default()
        };
        let mut field = CostField::new(scene, prepared, &params, &viewers);
        let mut space = SearchSpace::new(o.leaf_count());
        let (mut n, mut found) = (0u64, 0usize);
        let t = Instant::now();
        for &(a, b) in &pairs {
            if let Some(s) = search(
                &mut field,
                &mut space,
                a,
                b,
                Vec3::ZERO,
                false,
                MAX_EXPANSIONS,
                f32::INFINITY,
            ) {
                n += u64::from(s.expansions);
                found += 1;
            }
        }
        (n, found, t.elapsed().as_secs_f64())
    };
    let (mod_n, mod_found, mod_s) = ours(Mode::Flying);
    let (trad_n, trad_found, trad_s) = ours(Mode::Traditional);
    let um = |a: u32, b: u32| {
        (f64::from(prepared.centers[a as usize].distance(prepared.centers[b as usize])) * 1e6)
            .round() as u64
    };
    let (mut pf_n, mut pf_found) = (0u64, 0usize);
    let t = Instant::now();
    for &(a, z) in &pairs {
        let r = pathfinding::prelude::astar(
            &a,
            |&u| {
                pf_n += 1;
                o.neighbours(u)
                    .iter()
                    .filter(move |&&v| v == z || passable(o, v, Mode::Traditional))
                    .map(move |&v| (v, um(u, v)))
            },
            |&u| um(u, z),
            |&u| u == z,
        );
        pf_found += usize::from(r.is_some());
    }
    let pf_s = t.elapsed().as_secs_f64();
    #[cfg(cpp_grid_astar)]
    let cpp = |connectivity: u32| {
        let (mut seconds, mut found, mut cells) = (0.0f64, 0u32, 0u64);
        // SAFETY: a C function without preconditions (noexcept); the out-pointers are valid
        // locals.
        let n = unsafe {
            dp_cpp_grid_astar(
                CPP_GRID[0],
                CPP_GRID[1],
                CPP_GRID[2],
                CPP_GRID_BLOCKED,
                connectivity,
                pairs.len() as u32,
                3,
                &mut seconds,
                &mut found,
                &mut cells,
            )
        };
        serde_json::json!({
            "connectivity": connectivity,
            "expansions_per_s": n as f64 / seconds,
            "expansions": n,
            "found": found,
            "expansions_per_search": n as f64 / f64::from(found.max(1)),
            "cells_per_path": cells as f64 / f64::from(found.max(1)),
        })
    };
    #[cfg(not(cpp_grid_astar))]
    let cpp = |_: u32| serde_json::Value::Null;
    serde_json::json!({
        "searches": pairs.len(),
        "modified_expansions_per_s": mod_n as f64 / mod_s,
        "modified_expansions_per_search": mod_n as f64 / mod_found.max(1) as f64,
        "traditional_expansions_per_search": trad_n as f64 / trad_found.max(1) as f64,
        "traditional_expansions_per_s": trad_n as f64 / trad_s,
        "astar_vs_pathfinding": {
            "ours_traditional_ms": trad_s * 1e3,
            "pathfinding_ms": pf_s * 1e3,
            "speedup": pf_s / trad_s,
            "ours_found": trad_found,
            "pathfinding_found": pf_found,
            "ours_expansions": trad_n,
            "pathfinding_expansions": pf_n,
            "note": "same 40 leaf pairs, graph, passability and Euclidean heuristic; ours in f32 cell units, pathfinding in integer micrometres; speedup = pathfinding time / ours",
        },
        "cpp_grid_astar": {
            "six": cpp(6),
            "twenty_six": cpp(26),
            "grid": CPP_GRID,
            "blocked_share": CPP_GRID_BLOCKED,
            "note": "cli/src/grid_astar.cpp at -O2 (six and twenty_six are null where the tool was built without a C++ compiler): a plain grid A* (Euclidean moves and heuristic, a binary heap and one 16-byte search state per cell, both reused between searches, the path walked back) between as many random open cells of a random grid; the reference of issue 18's A* goal",
        },
    })
}

/// RAII for the C handles the benchmark makes.
struct Handles {
    scene: *mut dragonpath::ffi::DpScene,
    planners: Vec<*mut dragonpath::ffi::DpPlanner>,
}

impl Drop for Handles {
    fn drop(&mut self) {
        // SAFETY: handles created by `open`/`planner` below, each freed once.
        unsafe {
            for &p in &self.planners {
                dragonpath::ffi::dp_planner_free(p);
            }
            dragonpath::ffi::dp_scene_free(self.scene);
        }
    }
}

fn ffi_check(st: dragonpath::ffi::DpStatus, what: &str) -> Result<(), String> {
    if st == dragonpath::ffi::DpStatus::Ok {
        Ok(())
    } else {
        Err(format!("{what}: {st:?}"))
    }
}

impl Handles {
    /// Loads `bytes` through the C ABI.
    fn open(bytes: &[u8]) -> Result<Handles, String> {
        let mut s = std::ptr::null_mut();
        // SAFETY: a valid buffer and out-pointer.
        ffi_check(
            unsafe { dragonpath::ffi::dp_scene_load_memory(bytes.as_ptr(), bytes.len(), &mut s) },
            "dp_scene_load_memory",
        )?;
        Ok(Handles {
            scene: s,
            planners: Vec::new(),
        })
    }
    /// A planner with `story` set.
    fn planner(&mut self, story: &[String]) -> Result<*mut dragonpath::ffi::DpPlanner, String> {
        self.planner_with_deadline(story, None)
    }
    /// A planner with `story` set and the default parameters but `deadline_ms`.
    fn planner_with_deadline(
        &mut self,
        story: &[String],
        deadline_ms: Option<f32>,
    ) -> Result<*mut dragonpath::ffi::DpPlanner, String> {
        use dragonpath::ffi::*;
        let mut p = std::ptr::null_mut();
        // SAFETY: live scene, valid out-pointers; the planner is freed by Drop.
        unsafe {
            let mut params = DpPlannerParams::default();
            ffi_check(
                dp_planner_params_default(&mut params),
                "dp_planner_params_default",
            )?;
            if let Some(d) = deadline_ms {
                params.deadline_ms = d;
            }
            ffi_check(
                dp_planner_create(self.scene, &params, &mut p),
                "dp_planner_create",
            )?;
            self.planners.push(p);
            let mut ids = Vec::new();
            for n in story {
                let c = std::ffi::CString::new(n.as_str()).map_err(|e| e.to_string())?;
                let mut id = 0u32;
                ffi_check(
                    dp_scene_find_action(self.scene, c.as_ptr(), &mut id),
                    "dp_scene_find_action",
                )?;
                ids.push(id);
            }
            ffi_check(
                dp_planner_set_story(
                    p,
                    ids.as_ptr(),
                    ids.len(),
                    std::ptr::null(),
                    std::ptr::null(),
                ),
                "dp_planner_set_story",
            )?;
        }
        Ok(p)
    }
}

fn c_request(pose: UserPose) -> dragonpath::ffi::DpReplanRequest {
    use dragonpath::ffi::*;
    DpReplanRequest {
        struct_size: std::mem::size_of::<DpReplanRequest>() as u32,
        pose: pose.into(),
        ..Default::default()
    }
}

/// Requests `req` and waits for its plan; returns (milliseconds from the request to the
/// result, the planner's own plan time in ms).
fn request_and_wait(
    p: *mut dragonpath::ffi::DpPlanner,
    req: &dragonpath::ffi::DpReplanRequest,
) -> Result<(f64, f64), String> {
    use dragonpath::ffi::*;
    let t = Instant::now();
    let (mut ticket, mut state) = (0u64, 0u32);
    // SAFETY: live planner, valid request and out-pointers; the result is freed at once.
    unsafe {
        ffi_check(dp_planner_request_replan(p, req, &mut ticket), "request")?;
        ffi_check(dp_planner_wait(p, ticket, 120_000, &mut state), "wait")?;
        let ms = t.elapsed().as_secs_f64() * 1e3;
        let mut r = std::ptr::null_mut();
        ffi_check(dp_planner_take_result(p, ticket, &mut r), "take_result")?;
        let mut m = DpPlanMetrics::default();
        dp_result_metrics(r, &mut m);
        dp_result_free(r);
        Ok((ms, f64::from(m.plan_ms)))
    }
}

/// The deadline of the bench's quick plans, milliseconds: issue 18's first-request goal.
const QUICK_DEADLINE_MS: f32 = 50.0;

/// What an engine's first request costs, every per-scene setup included: for each pose in
/// turn, the scene is loaded from bytes through the C ABI, a planner made and a plan requested
/// at once; then a second request (the user 1 m on); then a second planner on the same scene
/// (it shares the per-scene data). Heap memory in use is sampled around each step. Several
/// poses, not one repeated: a first request costs its pose's cold plan, and poses differ by
/// ten times in that. The planner's own plan time is split off so what the setup adds shows.
fn first_request(
    bytes: &[u8],
    story: &[String],
    poses: &[UserPose],
) -> Result<serde_json::Value, String> {
    let (mut load, mut first, mut second, mut other) = (vec![], vec![], vec![], vec![]);
    let (mut first_plan, mut first_rest, mut quick) = (vec![], vec![], vec![]);
    let (mut mem_scene, mut mem_setup, mut mem_planner) = (vec![], vec![], vec![]);
    for &pose in poses {
        let mut moved = pose;
        moved.eye += pose.orientation * Vec3::X;
        let r0 = heap_bytes();
        let t = Instant::now();
        let mut h = Handles::open(bytes)?;
        load.push(t.elapsed().as_secs_f64() * 1e3);
        let r1 = heap_bytes();
        let p = h.planner(story)?;
        let (ms, plan_ms) = request_and_wait(p, &c_request(pose))?;
        first.push(ms);
        first_plan.push(plan_ms);
        first_rest.push(ms - plan_ms);
        let r2 = heap_bytes();
        second.push(request_and_wait(p, &c_request(moved))?.0);
        let q = h.planner(story)?;
        other.push(request_and_wait(q, &c_request(pose))?.0);
        let r3 = heap_bytes();
        // What an engine that sets a deadline gets first: a fresh scene again, so it pays
        // the per-scene setup too.
        let mut hq = Handles::open(bytes)?;
        let pq = hq.planner_with_deadline(story, Some(QUICK_DEADLINE_MS))?;
        quick.push(request_and_wait(pq, &c_request(pose))?.0);
        mem_scene.push((r1.saturating_sub(r0)) as f64 / 1048576.0);
        mem_setup.push((r2.saturating_sub(r1)) as f64 / 1048576.0);
        mem_planner.push((r3.saturating_sub(r2)) as f64 / 1048576.0);
    }
    let med = |v: &[f64]| percentile(v, 0.5);
    Ok(serde_json::json!({
        "repeats": poses.len(),
        "load_ms": med(&load),
        "first_request_ms": med(&first),
        "first_request_ms_all": first,
        "first_request_plan_ms": med(&first_plan),
        "first_request_with_deadline_ms": {
            "deadline_ms": QUICK_DEADLINE_MS,
            "p50": med(&quick),
            "max": quick.iter().copied().fold(f64::NAN, f64::max),
        },
        "first_request_setup_and_handoff_ms": med(&first_rest),
        "second_request_ms": med(&second),
        "second_planner_first_request_ms": med(&other),
        "memory_mib": {
            "scene_loaded": med(&mem_scene),
            "per_scene_setup_and_first_planner": med(&mem_setup),
            "second_planner": med(&mem_planner),
        },
        "note": "medians over the first poses (one fresh scene each); first_request_ms: request to result right after dp_scene_load_memory + dp_planner_create, so it includes the per-scene setup (occlusion mesh, candidate lists) and the worker's start; first_request_plan_ms: the planner's own time for that plan (dp_result_metrics plan_ms), the rest is setup and handoff; memory from deltas of the heap in use (glibc mallinfo2; medians)",
    }))
}

/// The engine's view: a loop at `opt.hz` for `opt.frames` frames in which a user walks
/// (1.5 m/s, turning 10°/s) and every frame calls `dp_planner_request_replan` (so the worker
/// is always planning: each request supersedes the running one) and `dp_planner_poll` of the
/// newest ticket, taking each result that is done. Times each call on the calling thread.
fn engine_loop(
    bytes: &[u8],
    story: &[String],
    pose: UserPose,
    opt: &Options,
) -> Result<serde_json::Value, String> {
    use dragonpath::ffi::*;
    let mut h = Handles::open(bytes)?;
    let p = h.planner(story)?;
    // Warm-up: the per-scene setup and a first plan, not timed.
    request_and_wait(p, &c_request(pose))?;
    let frame = Duration::from_secs_f64(1.0 / opt.hz.max(1.0));
    let (mut req_us, mut poll_us, mut take_us) = (
        Vec::with_capacity(opt.frames),
        Vec::with_capacity(opt.frames),
        Vec::new(),
    );
    let mut floor_us = Vec::with_capacity(opt.frames);
    let (mut busy, mut results, mut newest) = (0usize, 0usize, 0u64);
    let start = Instant::now();
    for f in 0..opt.frames {
        let time = f as f32 / opt.hz as f32;
        let yaw = time * 10.0;
        // Back and forth over 10 m of the open view it faces, turning its head.
        let walked = (time * 1.5) % 20.0;
        let mut user = UserPose {
            orientation: pose.orientation
                * glam::Quat::from_rotation_y((yaw % 60.0 - 30.0).to_radians()),
            ..pose
        };
        user.eye += pose.forward() * if walked > 10.0 { 20.0 - walked } else { walked };
        let req = c_request(user);
        let mut state = 0u32;
        if newest != 0 {
            // SAFETY: live planner, valid out-pointer.
            unsafe { dp_planner_poll(p, newest, &mut state) };
            busy += usize::from(state == DpJobState::Running as u32);
        }
        // The machine's floor: the same timing around nothing. Its tail is the scheduler's and
        // the hypervisor's, which no code on this thread can avoid.
        let t = Instant::now();
        std::hint::black_box(&req);
        floor_us.push(t.elapsed().as_secs_f64() * 1e6);
        let t = Instant::now();
        let mut ticket = 0u64;
        // SAFETY: live planner, valid request and out-pointer.
        let st = unsafe { dp_planner_request_replan(p, &req, &mut ticket) };
        req_us.push(t.elapsed().as_secs_f64() * 1e6);
        ffi_check(st, "request")?;
        if newest != 0 {
            let t = Instant::now();
            // SAFETY: as above.
            unsafe { dp_planner_poll(p, newest, &mut state) };
            poll_us.push(t.elapsed().as_secs_f64() * 1e6);
            if state == DpJobState::Done as u32 {
                let t = Instant::now();
                let mut r = std::ptr::null_mut();
                // SAFETY: a done ticket of this planner; the result is freed at once.
                unsafe {
                    if dp_planner_take_result(p, newest, &mut r) == DpStatus::Ok {
                        dp_result_free(r);
                        results += 1;
                    }
                }
                take_us.push(t.elapsed().as_secs_f64() * 1e6);
            }
        }
        newest = ticket;
        let next = start + frame * (f as u32 + 1);
        if let Some(d) = next.checked_duration_since(Instant::now()) {
            std::thread::sleep(d);
        }
    }
    drop(h);
    let wake_us = wake_floor(opt);
    Ok(serde_json::json!({
        "frames": opt.frames,
        "unpark_idle_thread_us": wake_us,
        "hz": opt.hz,
        "request_replan_us": summary(&req_us),
        "poll_us": summary(&poll_us),
        "take_result_us": summary(&take_us),
        "empty_timing_us": summary(&floor_us),
        "frames_with_worker_running": busy,
        "results_taken": results,
        "note": "one request and one poll per frame while a user walks; every request supersedes the running plan, so the worker is planning nearly always",
    }))
}

/// The machine's floor for waking a thread: the same loop as [`engine_loop`], but each frame
/// only unparks a plain thread that then computes for 3 ms and parks again (what the planner's
/// worker does with a short plan). No DragonPath code runs; its tail is what the scheduler and
/// hypervisor make of a wake-up on this machine.
fn wake_floor(opt: &Options) -> serde_json::Value {
    use std::sync::atomic::{AtomicBool, Ordering};
    let stop = std::sync::Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    let helper = std::thread::spawn(move || {
        while !s.load(Ordering::Relaxed) {
            std::thread::park();
            let t = Instant::now();
            while t.elapsed() < Duration::from_millis(3) {
                std::hint::spin_loop();
            }
        }
    });
    let frame = Duration::from_secs_f64(1.0 / opt.hz.max(1.0));
    let mut us = Vec::with_capacity(opt.frames);
    let start = Instant::now();
    for f in 0..opt.frames {
        let t = Instant::now();
        helper.thread().unpark();
        us.push(t.elapsed().as_secs_f64() * 1e6);
        if let Some(d) = (start + frame * (f as u32 + 1)).checked_duration_since(Instant::now()) {
            std::thread::sleep(d);
        }
    }
    stop.store(true, Ordering::Relaxed);
    helper.thread().unpark();
    let _ = helper.join();
    summary(&us)
}

/// `dp_planner_poll` under contention: one thread polls `n` times as fast as it can while
/// another requests replans in a tight loop (so the worker starts, cancels and publishes all
/// the while). Microseconds per poll on the polling thread.
fn poll_contention(
    bytes: &[u8],
    story: &[String],
    pose: UserPose,
    n: usize,
) -> Result<serde_json::Value, String> {
    use dragonpath::ffi::*;
    use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
    let mut h = Handles::open(bytes)?;
    let p = h.planner(story)?;
    request_and_wait(p, &c_request(pose))?;
    struct Planner(*mut DpPlanner);
    // SAFETY: the C ABI allows a planner to be used from several threads at once.
    unsafe impl Sync for Planner {}
    impl Planner {
        fn get(&self) -> *mut DpPlanner {
            self.0
        }
    }
    let planner = Planner(p);
    let stop = AtomicBool::new(false);
    let newest = AtomicU64::new(0);
    let mut polls = Vec::with_capacity(n);
    std::thread::scope(|s| {
        s.spawn(|| {
            let mut k = 0u32;
            while !stop.load(Ordering::Relaxed) {
                let mut user = pose;
                user.eye.x += (k % 7) as f32 * 0.5;
                k += 1;
                let mut t = 0u64;
                // SAFETY: live planner, valid request and out-pointer.
                if unsafe { dp_planner_request_replan(planner.get(), &c_request(user), &mut t) }
                    == DpStatus::Ok
                {
                    newest.store(t, Ordering::Relaxed);
                }
                std::thread::sleep(Duration::from_micros(200));
            }
        });
        while newest.load(Ordering::Relaxed) == 0 {
            std::thread::yield_now();
        }
        for _ in 0..n {
            let ticket = newest.load(Ordering::Relaxed);
            let mut state = 0u32;
            let t = Instant::now();
            // SAFETY: live planner, valid out-pointer.
            unsafe { dp_planner_poll(planner.get(), ticket, &mut state) };
            polls.push(t.elapsed().as_secs_f64() * 1e6);
        }
        stop.store(true, Ordering::Relaxed);
    });
    drop(h);
    Ok(summary(&polls))
}

/// The terminal table of [`run`]'s report.
pub fn print(r: &serde_json::Value) {
    let num = |v: &serde_json::Value| v.as_f64().map_or("-".to_string(), |x| format!("{x:.1}"));
    let row = |name: &str, v: &serde_json::Value, unit: &str| {
        println!(
            "{name:<34} p50 {:>8}  p99 {:>8}  p99.9 {:>8}  max {:>8} {unit}  ({} samples)",
            num(&v["p50"]),
            num(&v["p99"]),
            num(&v["p99_9"]),
            num(&v["max"]),
            v["samples"]
        );
    };
    println!(
        "{}: {} leaves, story {}, one worker thread",
        r["scene"].as_str().unwrap_or("?"),
        r["leaves"],
        r["story"]
    );
    row("cold plan (Rust API)", &r["cold_plan_ms"], "ms");
    let q = &r["cold_plan_with_deadline"];
    row(
        &format!("cold plan, deadline {} ms", num(&q["deadline_ms"])),
        &q["ms"],
        "ms",
    );
    println!(
        "  its cost over the full plan's: median {}, max {}; over 5 % costlier in {:.0} % of plans",
        q["cost_over_full_p50"]
            .as_f64()
            .map_or("-".into(), |x| format!("{x:.3}")),
        q["cost_over_full_max"]
            .as_f64()
            .map_or("-".into(), |x| format!("{x:.2}")),
        q["over_5pct_share"].as_f64().unwrap_or(f64::NAN) * 100.0
    );
    row("warm replan, same story length", &r["warm_replan_ms"], "ms");
    let w = &r["warm_replan_phases_ms"];
    println!(
        "  its phases, medians: setup (depth map, candidates) {} ms, anneal {} ms, curve {} ms, metrics {} ms",
        num(&w["setup"]),
        num(&w["anneal"]),
        num(&w["curve"]),
        num(&w["metrics"])
    );
    row(
        "warm replan, first action done",
        &r["warm_replan_one_done_ms"],
        "ms",
    );
    let e = &r["engine_loop"];
    row(
        &format!("request_replan, {} Hz loop", num(&e["hz"])),
        &e["request_replan_us"],
        "µs",
    );
    row("poll, same loop", &e["poll_us"], "µs");
    row(
        "poll under contention",
        &r["poll_under_contention_us"],
        "µs",
    );
    let f = &r["first_request"];
    println!(
        "first request incl. per-scene setup {} ms (of which, each a median: its plan {} ms, setup and handoff {} ms; load {} ms; second request {} ms; a second planner's first {} ms; over {} poses)",
        num(&f["first_request_ms"]),
        num(&f["first_request_plan_ms"]),
        num(&f["first_request_setup_and_handoff_ms"]),
        num(&f["load_ms"]),
        num(&f["second_request_ms"]),
        num(&f["second_planner_first_request_ms"]),
        f["repeats"]
    );
    let fq = &f["first_request_with_deadline_ms"];
    println!(
        "first request with deadline_ms {} incl. setup: median {} ms, max {} ms",
        num(&fq["deadline_ms"]),
        num(&fq["p50"]),
        num(&fq["max"])
    );
    let a = &r["astar"];
    println!(
        "A* expansions/s: modified {:.2} M, traditional {:.2} M; traditional vs the pathfinding crate: {:.2}x faster",
        a["modified_expansions_per_s"].as_f64().unwrap_or(0.0) / 1e6,
        a["traditional_expansions_per_s"].as_f64().unwrap_or(0.0) / 1e6,
        a["astar_vs_pathfinding"]["speedup"]
            .as_f64()
            .unwrap_or(f64::NAN)
    );
    let c = &a["cpp_grid_astar"];
    match (
        c["six"]["expansions_per_s"].as_f64(),
        c["twenty_six"]["expansions_per_s"].as_f64(),
    ) {
        (Some(six), Some(all)) => println!(
            "plain grid A* in C++ (reference): 6-connected {:.2} M, 26-connected {:.2} M expansions/s",
            six / 1e6,
            all / 1e6
        ),
        _ => println!("plain grid A* in C++ (reference): not built (no C++ compiler)"),
    }
}

/// Times `f` once, microseconds.
fn time_us(f: impl FnOnce()) -> f64 {
    let t = Instant::now();
    f();
    t.elapsed().as_secs_f64() * 1e6
}

/// `{p50, p95, max, mean, samples}` of samples.
fn stats(v: &[f64]) -> serde_json::Value {
    serde_json::json!({
        "p50": percentile(v, 0.5),
        "p95": percentile(v, 0.95),
        "max": v.iter().copied().fold(f64::NAN, f64::max),
        "mean": v.iter().sum::<f64>() / v.len().max(1) as f64,
        "samples": v.len(),
    })
}

/// Medians (ms) of each phase of a set of updates, for the JSON.
fn phase_medians(rs: &[dragonpath::live::UpdateReport]) -> serde_json::Value {
    let m = |f: &dyn Fn(&dragonpath::live::UpdateReport) -> f64| {
        percentile(&rs.iter().map(f).collect::<Vec<_>>(), 0.5)
    };
    serde_json::json!({
        "voxelize": m(&|r| r.phases.voxelize),
        "splice": m(&|r| r.phases.splice),
        "splice_leaves": m(&|r| r.splice.ms.leaves),
        "splice_adjacency": m(&|r| r.splice.ms.adjacency),
        "splice_flags": m(&|r| r.splice.ms.flags),
        "splice_prior": m(&|r| r.splice.ms.prior),
        "mesh": m(&|r| r.phases.mesh),
        "publish": m(&|r| r.phases.publish),
        "leaves_rebuilt": m(&|r| r.splice.inserted as f64),
        "prior_leaves": m(&|r| r.splice.prior_leaves as f64),
    })
}

/// Each triangle split in four (edge midpoints) until the mesh has at least `n` triangles:
/// the same surface, the triangle density of a spatial-mapping chunk.
fn subdivide(m: &dragonpath::scene::SceneMesh, n: usize) -> dragonpath::scene::SceneMesh {
    let mut m = m.clone();
    while m.triangles.len() < n && !m.triangles.is_empty() {
        let mut out = dragonpath::scene::SceneMesh {
            vertices: m.vertices.clone(),
            ..Default::default()
        };
        for (t, &l) in m.triangles.iter().zip(&m.labels) {
            let [a, b, c] = *t;
            let mut mid = |x: u32, y: u32| {
                out.vertices
                    .push((m.vertices[x as usize] + m.vertices[y as usize]) * 0.5);
                out.vertices.len() as u32 - 1
            };
            let (ab, bc, ca) = (mid(a, b), mid(b, c), mid(c, a));
            for tri in [[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]] {
                out.triangles.push(tri);
                out.labels.push(l);
            }
        }
        m = out;
    }
    m
}

/// `dragonpath bench --live`: a live world on the campus (seed 1) at the demo's voxels
/// (`BakeParams::default()`) with 8 m chunks: `update_chunk` for first arrivals (every chunk,
/// twice over, in random order into a world filling from empty; the first 100 untimed) and
/// for re-sends with ±2 cm noise (of random chunks in the full world; also with each chunk
/// subdivided to ≥ 2,000 triangles), then `set_obstacle` (add, move), `remove_obstacle`, and
/// the point query of a snapshot (`Octree::locate` + `is_solid`).
pub fn live() -> Result<serde_json::Value, Box<dyn std::error::Error>> {
    use dragonpath::live::{World, chunk_soup};
    use dragonpath::scene::obstacle::Obstacle;
    use rand::seq::SliceRandom;
    const WARMUP: usize = 100;
    const RESENDS: usize = 3000;
    let (soup, _) = generate_with_layout(Preset::Campus, 1);
    let params = super::live::world_params(&soup)?;
    let chunks = chunk_soup(&soup, super::live::TILE);
    let tris: Vec<f64> = chunks
        .iter()
        .map(|(_, m)| m.triangles.len() as f64)
        .collect();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let noisy = |m: &dragonpath::scene::SceneMesh, rng: &mut rand_chacha::ChaCha8Rng| {
        let mut m = m.clone();
        for v in &mut m.vertices {
            *v += Vec3::new(
                rng.random_range(-0.02..0.02),
                rng.random_range(-0.02..0.02),
                rng.random_range(-0.02..0.02),
            );
        }
        m
    };

    // (a) First arrivals: all chunks, twice (removed in between), random order.
    let world = World::new(params.clone())?;
    let (mut arrival, mut arrival_tris, mut seen) = (Vec::new(), Vec::new(), 0usize);
    for pass in 0..2 {
        let mut order: Vec<usize> = (0..chunks.len()).collect();
        order.shuffle(&mut rng);
        for &i in &order {
            let (id, m) = &chunks[i];
            let r = world.update_chunk(*id, noisy(m, &mut rng))?;
            seen += 1;
            if seen > WARMUP {
                arrival.push(r.ms);
                arrival_tris.push(m.triangles.len() as f64);
            }
        }
        if pass == 0 {
            for (id, _) in &chunks {
                world.remove_chunk(*id);
            }
        }
    }
    let full = world.scene();
    let world_tris = full.scene.mesh().triangles.len();
    let leaves = full.scene.octree().leaf_count();

    // (b) Noisy re-sends of random chunks in the full world.
    let mut resend = Vec::new();
    for k in 0..WARMUP + RESENDS {
        let (id, m) = &chunks[rng.random_range(0..chunks.len())];
        let r = world.update_chunk(*id, noisy(m, &mut rng))?;
        if k >= WARMUP {
            resend.push(r.ms);
        }
    }
    // (c) The same with chunks of spatial-mapping density (≥ 2,000 triangles).
    let (mut dense, mut dense_tris, mut dense_reports) = (Vec::new(), Vec::new(), Vec::new());
    let mut dense_chunks: Vec<usize> = (0..chunks.len()).collect();
    dense_chunks.shuffle(&mut rng);
    dense_chunks.truncate(1200);
    for (k, &i) in dense_chunks.iter().enumerate() {
        let (id, m) = &chunks[i];
        let d = subdivide(m, 2000);
        dense_tris.push(d.triangles.len() as f64);
        let r = world.update_chunk(*id, noisy(&d, &mut rng))?;
        if k >= 20 {
            dense.push(r.ms);
            dense_reports.push(r);
        }
    }
    for &i in &dense_chunks {
        let (id, m) = &chunks[i];
        world.update_chunk(*id, m.clone())?;
    }

    // (d) A headset-scale world (the `WorldParams` defaults: 64 × 32 × 64 m at 0.25 m voxels,
    // leaves up to 4 m) over the middle of the campus, fed its 8 m chunks subdivided to
    // spatial-mapping density (≥ 2,000 triangles), then re-sent with noise.
    let (headset, headset_tris, headset_leaves, headset_reports) = {
        let (lo, hi) = soup.bounds().ok_or("empty campus")?;
        let mid = (lo + hi) * 0.5;
        let ground = lo.y;
        let region = (
            Vec3::new(mid.x - 32.0, ground - 1.0, mid.z - 32.0),
            Vec3::new(mid.x + 32.0, ground + 31.0, mid.z + 32.0),
        );
        let mut hp = dragonpath::live::WorldParams::new(region);
        hp.labels = soup.label_set.clone();
        hp.default_label = params.default_label;
        let hw = World::new(hp)?;
        let inside: Vec<&(u64, dragonpath::scene::SceneMesh)> = chunks
            .iter()
            .filter(|(_, m)| {
                m.vertices.iter().any(|v| {
                    v.x >= region.0.x && v.x <= region.1.x && v.z >= region.0.z && v.z <= region.1.z
                })
            })
            .collect();
        let dense: Vec<(u64, dragonpath::scene::SceneMesh)> = inside
            .iter()
            .map(|(id, m)| (*id, subdivide(m, 2000)))
            .collect();
        for (id, m) in &dense {
            hw.update_chunk(*id, noisy(m, &mut rng))?;
        }
        let (mut ms, mut tr, mut reps) = (Vec::new(), Vec::new(), Vec::new());
        for k in 0..WARMUP + 1000 {
            let (id, m) = &dense[rng.random_range(0..dense.len())];
            let r = hw.update_chunk(*id, noisy(m, &mut rng))?;
            if k >= WARMUP {
                ms.push(r.ms);
                tr.push(m.triangles.len() as f64);
                reps.push(r);
            }
        }
        (ms, tr, hw.scene().scene.octree().leaf_count(), reps)
    };

    // Obstacles: add 4,000 new ids, move each, remove them; three rounds.
    let capsule = |rng: &mut rand_chacha::ChaCha8Rng| {
        let a = Vec3::new(
            rng.random_range(-100.0..100.0),
            0.0,
            rng.random_range(-100.0..100.0),
        );
        Obstacle::Capsule {
            a,
            b: a + Vec3::Y * 1.8,
            radius: 0.3,
        }
    };
    let (mut add, mut mv, mut rm) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..3 {
        for id in 1..=4000u64 {
            let o = capsule(&mut rng);
            add.push(time_us(|| {
                world.set_obstacle(id, o).expect("valid obstacle")
            }));
        }
        for _ in 0..2 {
            for id in 1..=4000u64 {
                let o = capsule(&mut rng);
                mv.push(time_us(|| {
                    world.set_obstacle(id, o).expect("valid obstacle")
                }));
            }
        }
        for id in 1..=4000u64 {
            rm.push(time_us(|| {
                assert!(world.remove_obstacle(id));
            }));
        }
    }
    // Obstacle changes with a handful of pedestrians (the session's case).
    let mut few = Vec::new();
    for k in 0..20_000u64 {
        let o = capsule(&mut rng);
        few.push(time_us(|| {
            world.set_obstacle(k % 8 + 1, o).expect("valid obstacle")
        }));
    }

    // Point queries on a snapshot.
    let snap = world.scene();
    let o = snap.scene.octree();
    let (lo, hi) = params.bounds;
    let pts: Vec<Vec3> = (0..200_000)
        .map(|_| {
            Vec3::new(
                rng.random_range(lo.x..hi.x),
                rng.random_range(lo.y..hi.y),
                rng.random_range(lo.z..hi.z),
            )
        })
        .collect();
    let t = Instant::now();
    let solid = pts
        .iter()
        .filter(|&&p| o.locate(p).is_some_and(|l| o.is_solid(l)))
        .count();
    let query_us = t.elapsed().as_secs_f64() * 1e6 / pts.len() as f64;
    let snapshot_us: Vec<f64> = (0..10_000)
        .map(|_| time_us(|| drop(world.scene())))
        .collect();

    Ok(serde_json::json!({
        "preset": "campus",
        "seed": 1,
        "min_voxel": params.min_voxel,
        "max_leaf": params.max_leaf,
        "clearance": params.clearance,
        "ceiling_y": params.ceiling_y,
        "chunk_m": super::live::TILE,
        "chunks": chunks.len(),
        "world_triangles": world_tris,
        "world_leaves": leaves,
        "triangles_per_chunk": stats(&tris),
        "update_first_arrival_ms": stats(&arrival),
        "update_first_arrival_triangles": stats(&arrival_tris),
        "update_resend_noisy_ms": stats(&resend),
        "update_resend_dense_ms": stats(&dense),
        "update_resend_dense_triangles": stats(&dense_tris),
        "update_resend_dense_phase_p50_ms": phase_medians(&dense_reports),
        "headset_world_leaves": headset_leaves,
        "headset_update_resend_dense_ms": stats(&headset),
        "headset_update_resend_dense_triangles": stats(&headset_tris),
        "headset_update_resend_dense_phase_p50_ms": phase_medians(&headset_reports),
        "set_obstacle_add_us": stats(&add),
        "set_obstacle_move_us": stats(&mv),
        "set_obstacle_move_8_obstacles_us": stats(&few),
        "remove_obstacle_us": stats(&rm),
        "point_query_us_mean": query_us,
        "point_query_points": pts.len(),
        "point_query_solid": solid,
        "scene_snapshot_us": stats(&snapshot_us),
        "goals": {
            "update_p95_ms_for_2000_triangle_chunk": 5.0,
            "obstacle_change_us": 5.0,
        },
        "note": "first arrivals: every chunk twice (removed between), random order, into a world filling up; the first 100 untimed. Re-sends: random chunks of the full world with ±2 cm noise; dense: chunks subdivided (edge midpoints) to ≥ 2,000 triangles. Obstacle calls timed one by one (Instant overhead included); add/move/remove with up to 4,000 obstacles present.",
    }))
}

/// Prints [`live`]'s report.
pub fn print_live(r: &serde_json::Value) {
    let f = |v: &serde_json::Value, d: usize| {
        format!(
            "p50 {:.*}, p95 {:.*}, max {:.*} (n {})",
            d,
            v["p50"].as_f64().unwrap_or(f64::NAN),
            d,
            v["p95"].as_f64().unwrap_or(f64::NAN),
            d,
            v["max"].as_f64().unwrap_or(f64::NAN),
            v["samples"]
        )
    };
    println!(
        "live world on the campus: {} chunks of {} m, {} triangles, {} leaves, {} m voxels",
        r["chunks"], r["chunk_m"], r["world_triangles"], r["world_leaves"], r["min_voxel"]
    );
    println!(
        "triangles per chunk            {}",
        f(&r["triangles_per_chunk"], 0)
    );
    println!(
        "update_chunk first arrival  ms {}",
        f(&r["update_first_arrival_ms"], 2)
    );
    println!(
        "update_chunk noisy re-send  ms {}",
        f(&r["update_resend_noisy_ms"], 2)
    );
    println!(
        "update_chunk dense re-send  ms {} ({} triangles p50)",
        f(&r["update_resend_dense_ms"], 2),
        r["update_resend_dense_triangles"]["p50"]
    );
    println!(
        "headset world (64 × 32 × 64 m, 0.25 m voxels, {} leaves): dense re-send ms {} ({} triangles p50)",
        r["headset_world_leaves"],
        f(&r["headset_update_resend_dense_ms"], 2),
        r["headset_update_resend_dense_triangles"]["p50"]
    );
    println!(
        "set_obstacle add            µs {}",
        f(&r["set_obstacle_add_us"], 3)
    );
    println!(
        "set_obstacle move           µs {}",
        f(&r["set_obstacle_move_us"], 3)
    );
    println!(
        "set_obstacle move (8 obst.) µs {}",
        f(&r["set_obstacle_move_8_obstacles_us"], 3)
    );
    println!(
        "remove_obstacle             µs {}",
        f(&r["remove_obstacle_us"], 3)
    );
    println!(
        "point query (locate+solid)  µs {:.3} mean; snapshot µs {}",
        r["point_query_us_mean"].as_f64().unwrap_or(f64::NAN),
        f(&r["scene_snapshot_us"], 3)
    );
}
