//! Planner benchmarks on the procedural campus, one thread: cold plan, warm replan after the
//! user moves 1 m, and A* (modified, traditional) against the `pathfinding` crate's A* on the
//! same leaf graph.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use dragonpath::bake::procedural::{Preset, generate_with_layout};
use dragonpath::bake::{BakeParams, bake};
use dragonpath::plan::astar::{MAX_EXPANSIONS, SearchSpace, passable, search};
use dragonpath::plan::cost::CostField;
use dragonpath::plan::pose::EYE_HEIGHT;
use dragonpath::plan::{
    Creature, Mode, PlanParams, PlanRequest, Prepared, StoryStep, UserPose, plan_with,
    replan_request,
};
use glam::Vec3;
use rand::{RngExt, SeedableRng};
use std::hint::black_box;

fn benches(c: &mut Criterion) {
    let (soup, layout) = generate_with_layout(Preset::Campus, 1);
    let scene = bake(&soup, &BakeParams::default(), None).unwrap();
    scene.exact_mesh();
    let prepared = Prepared::new(&scene);
    let eye = |x: f32, z: f32| layout.eye_at(x, z, EYE_HEIGHT);
    // Location 1 of the demo: east of the lake, looking west across it.
    let lc = layout.lake_center;
    let pose = UserPose::looking(eye(lc.x + 70.0, lc.y), 90.0, 5.0);
    let story: Vec<StoryStep> = ["sleep", "sit", "swim"].map(StoryStep::new).to_vec();
    let req = PlanRequest::new(pose, story);
    let first = plan_with(&scene, &prepared, &req, None).unwrap();

    let mut g = c.benchmark_group("plan_campus");
    g.sample_size(30);
    g.bench_function("cold_plan_3_actions", |b| {
        b.iter(|| plan_with(&scene, &prepared, black_box(&req), None).unwrap())
    });
    let t = first.curve.t_at_length(first.curve.length() * 0.1);
    let creature = Creature {
        position: first.curve.eval(t),
        heading: first.curve.tangent(t),
    };
    let moved = UserPose {
        eye: pose.eye + pose.orientation * Vec3::X,
        ..pose
    };
    let warm = replan_request(&first, 1, creature, vec![moved], PlanParams::default()).unwrap();
    g.bench_function("warm_replan_after_1m", |b| {
        b.iter(|| plan_with(&scene, &prepared, black_box(&warm), None).unwrap())
    });
    g.finish();

    // A* between random flyable leaves: ours (both modes) and the pathfinding crate.
    let o = scene.octree();
    let fly: Vec<u32> = (0..o.leaf_count() as u32)
        .filter(|&l| o.is_flyable(l))
        .collect();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let pairs: Vec<(u32, u32)> = (0..16)
        .map(|_| {
            (
                fly[rng.random_range(0..fly.len())],
                fly[rng.random_range(0..fly.len())],
            )
        })
        .collect();
    let viewers = [pose];
    let mut g = c.benchmark_group("astar_campus");
    g.sample_size(10);
    for mode in [Mode::Flying, Mode::Traditional] {
        let params = PlanParams {
            mode,
            ..Default::default()
        };
        let mut field = CostField::new(&scene, &prepared, &params, &viewers);
        let mut space = SearchSpace::new(o.leaf_count());
        let expansions: u64 = pairs
            .iter()
            .filter_map(|&(a, b)| {
                search(
                    &mut field,
                    &mut space,
                    a,
                    b,
                    Vec3::ZERO,
                    false,
                    MAX_EXPANSIONS,
                    f32::INFINITY,
                )
            })
            .map(|s| u64::from(s.expansions))
            .sum();
        eprintln!(
            "{mode:?}: {expansions} expansions for {} searches",
            pairs.len()
        );
        g.bench_with_input(
            BenchmarkId::new(format!("{mode:?}").to_lowercase(), pairs.len()),
            &pairs,
            |b, pairs| {
                b.iter(|| {
                    for &(a, z) in pairs {
                        black_box(search(
                            &mut field,
                            &mut space,
                            a,
                            z,
                            Vec3::ZERO,
                            false,
                            MAX_EXPANSIONS,
                            f32::INFINITY,
                        ));
                    }
                })
            },
        );
    }
    // The same traditional problem for the pathfinding crate: integer micrometres, same
    // Euclidean heuristic, same passability.
    let um = |a: u32, b: u32| {
        (f64::from(o.leaf_center(a).distance(o.leaf_center(b))) * 1e6).round() as u64
    };
    let mut crate_expansions = 0u64;
    for &(a, z) in &pairs {
        pathfinding::prelude::astar(
            &a,
            |&u| {
                crate_expansions += 1;
                o.neighbours(u)
                    .iter()
                    .filter(|&&v| v == z || passable(o, v, Mode::Traditional))
                    .map(|&v| (v, um(u, v)))
                    .collect::<Vec<_>>()
            },
            |&u| um(u, z),
            |&u| u == z,
        );
    }
    eprintln!(
        "pathfinding crate: {crate_expansions} expansions for {} searches",
        pairs.len()
    );
    g.bench_with_input(
        BenchmarkId::new("pathfinding_crate_traditional", pairs.len()),
        &pairs,
        |b, pairs| {
            b.iter(|| {
                for &(a, z) in pairs {
                    black_box(pathfinding::prelude::astar(
                        &a,
                        |&u| {
                            o.neighbours(u)
                                .iter()
                                .filter(|&&v| v == z || passable(o, v, Mode::Traditional))
                                .map(|&v| (v, um(u, v)))
                                .collect::<Vec<_>>()
                        },
                        |&u| um(u, z),
                        |&u| u == z,
                    ));
                }
            })
        },
    );
    g.finish();
}

criterion_group!(plan_benches, benches);
criterion_main!(plan_benches);
