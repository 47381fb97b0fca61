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
