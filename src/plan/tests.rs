//! Planner tests: the paper's Figure 8 as properties, baselines, determinism, constraints,
//! replanning and the beyond-the-paper options.
//!
//! Over 700 lines on purpose: every test here plans on the one shared wall scene and its
//! helpers below, and reads best as one list of the planner's properties.

use super::*;
use crate::bake::procedural::{Preset, generate_with_layout};
use crate::bake::{BakeParams, TriangleSoup, bake};
use crate::plan::pose::EYE_HEIGHT;
use crate::scene::LeafKind;
use crate::scene::octree::flags;
use std::sync::OnceLock;

const SIT: Vec3 = Vec3::new(35.0, 0.0, -110.0);
const SWIM: Vec3 = Vec3::new(-35.0, 0.0, -110.0);

/// Flat lawn with a 16 m wide, 20 m tall wall 30 m in front of the user; *sit* suits only a
/// spot right of the wall's shadow, *swim* only a spot left of it.
fn wall_scene() -> &'static Scene {
    static S: OnceLock<Scene> = OnceLock::new();
    S.get_or_init(|| {
        let mut soup = TriangleSoup::new();
        let grass = soup.builtin("grass");
        let h = 128.0;
        let step = 8.0;
        let n = (2.0 * h / step) as i32;
        for i in 0..n {
            for j in 0..n {
                let (x, z) = (-h + i as f32 * step, -h + j as f32 * step);
                soup.push_quad(
                    Vec3::new(x, 0.0, z),
                    Vec3::new(x, 0.0, z + step),
                    Vec3::new(x + step, 0.0, z + step),
                    Vec3::new(x + step, 0.0, z),
                    grass,
                );
            }
        }
        let wall = soup.builtin("building");
        soup.push_box(
            Vec3::new(-8.0, 0.0, -31.0),
            Vec3::new(8.0, 20.0, -30.0),
            wall,
        );
        let mut s = bake(
            &soup,
            &BakeParams {
                min_voxel: 2.0,
                max_leaf: 16.0,
                ..Default::default()
            },
            None,
        )
        .unwrap();
        let o = s.octree();
        let actions: Vec<String> = s.actions().to_vec();
        let (sit, swim) = (
            s.action_index("sit").unwrap(),
            s.action_index("swim").unwrap(),
        );
        let mut v = vec![0.0f32; o.leaf_count() * actions.len()];
        for i in 0..o.leaf_count() as LeafId {
            if o.leaf_kind(i) != LeafKind::Surface {
                continue;
            }
            let c = o.leaf_center(i);
            let flat = |p: Vec3| Vec2::new(c.x - p.x, c.z - p.z).length();
            v[i as usize * actions.len() + sit] = if flat(SIT) < 6.0 { 1.0 } else { 0.1 };
            v[i as usize * actions.len() + swim] = if flat(SWIM) < 6.0 { 1.0 } else { 0.1 };
        }
        s.set_compatibility(actions, &v, "test".into()).unwrap();
        s
    })
}
use glam::Vec2;

fn user() -> UserPose {
    UserPose::looking(Vec3::new(0.0, EYE_HEIGHT, 0.0), 0.0, 0.0)
}

/// The creature waits at the *swim* spot and must fly to a place to sit.
fn fly_to_sit(params: PlanParams) -> Plan {
    let mut req = PlanRequest::new(user(), vec![StoryStep::new("sit")]);
    req.creature = Some(Creature {
        position: SWIM + Vec3::new(0.0, 3.0, 0.0),
        heading: Vec3::X,
    });
    req.params = params;
    let p = plan(wall_scene(), &req, None).unwrap();
    assert_curve_avoids_solid(wall_scene(), &p);
    p
}

fn assert_curve_avoids_solid(scene: &Scene, p: &Plan) {
    let o = scene.octree();
    let len = p.curve.length();
    let n = (len / 0.1).ceil() as usize;
    for k in 0..=n {
        let q = p.curve.point_at_length(len * k as f32 / n as f32);
        let l = o.locate(q).expect("curve stays in the scene");
        assert!(!o.is_solid(l), "curve enters solid leaf {l} at {q}");
    }
    for w in p.path.windows(2) {
        assert!(
            !o.is_solid(w[1]) && (w[0] == w[1] || o.neighbours(w[0]).contains(&w[1])),
            "path jumps or enters solid"
        );
    }
}

/// Annealer seeds every figure-8 property is checked over.
const FIGURE_8_SEEDS: [u64; 6] = [1, 2, 3, 4, 5, 6];

fn ablated(seed: u64, f: impl FnOnce(&mut PlanParams)) -> PlanParams {
    let mut p = PlanParams {
        seed,
        ..Default::default()
    };
    f(&mut p);
    p
}

/// Runs `check` (the full plan, the ablated one) for every seed in [`FIGURE_8_SEEDS`] and
/// asserts it held for at least `at_least` of them, naming the seeds where it did not.
fn figure_8_over_seeds(
    at_least: usize,
    ablate: impl Fn(&mut PlanParams),
    check: impl Fn(&Plan, &Plan) -> bool,
) {
    let failed: Vec<String> = FIGURE_8_SEEDS
        .iter()
        .filter_map(|&seed| {
            let full = fly_to_sit(ablated(seed, |_| {}));
            let other = fly_to_sit(ablated(seed, &ablate));
            (!check(&full, &other))
                .then(|| format!("seed {seed}: {:?} vs {:?}", other.metrics, full.metrics))
        })
        .collect();
    println!(
        "held for {} of {} seeds",
        FIGURE_8_SEEDS.len() - failed.len(),
        FIGURE_8_SEEDS.len()
    );
    assert!(
        FIGURE_8_SEEDS.len() - failed.len() >= at_least,
        "held for fewer than {at_least} of {} seeds: {failed:#?}",
        FIGURE_8_SEEDS.len()
    );
}

#[test]
fn figure_8_all_costs_keep_the_path_in_view() {
    figure_8_over_seeds(
        6,
        |_| {},
        |full, _| {
            full.waypoints[0].position.distance(SIT) < 8.0 && full.metrics.visible_fraction >= 0.9
        },
    );
}

#[test]
fn figure_8_without_visibility_more_of_the_path_is_occluded() {
    figure_8_over_seeds(
        6,
        |p| {
            p.lambda_vp = 0.0;
            p.lambda_vw = 0.0;
            p.keep_in_view = false;
        },
        |full, blind| blind.metrics.visible_fraction < full.metrics.visible_fraction - 0.1,
    );
}

#[test]
fn figure_8_without_distance_the_path_is_farther_from_the_user() {
    // At the paper's weights the distance term is small against the path length (C_d = d /
    // D_max): the flight bows toward the user by under a metre on average over 110 m. (A
    // lawn where any place suits used to stand here; there the nearest places in view are
    // tied without the term, and the test held only while the search missed the ties.)
    figure_8_over_seeds(
        6,
        |p| p.lambda_d = 0.0,
        |full, far| far.metrics.mean_distance > full.metrics.mean_distance + 0.25,
    );
}

#[test]
fn figure_8_without_smoothness_the_path_turns_more_sharply() {
    figure_8_over_seeds(
        6,
        |p| p.lambda_s = 0.0,
        |full, rough| rough.metrics.max_turn_deg > full.metrics.max_turn_deg,
    );
}

#[test]
fn figure_8_traditional_astar_is_shortest_and_not_user_aware() {
    figure_8_over_seeds(
        6,
        |p| p.mode = Mode::Traditional,
        |full, plain| {
            plain.metrics.length < full.metrics.length
                && plain.metrics.visible_fraction < full.metrics.visible_fraction - 0.1
        },
    );
}

#[test]
fn figure_8_without_compatibility_actions_land_at_incompatible_places() {
    // Neither the weight nor the floor (the floor alone would keep sit compatible).
    figure_8_over_seeds(
        6,
        |p| {
            p.lambda_l = 0.0;
            p.min_compatibility = 0.0;
        },
        |full, any| full.waypoints[0].compatibility > 0.9 && any.waypoints[0].compatibility < 0.5,
    );
}

#[test]
fn traditional_mode_is_exactly_as_short_as_an_independent_dijkstra() {
    let s = wall_scene();
    let o = s.octree();
    let params = ablated(PlanParams::default().seed, |p| p.mode = Mode::Traditional);
    let viewers = [user()];
    let prep = Prepared::new(s);
    let mut field = cost::CostField::new(s, &prep, &params, &viewers);
    let mut space = astar::SearchSpace::new(o.leaf_count());
    let start = o.locate(SWIM + Vec3::new(0.0, 3.0, 0.0)).unwrap();
    for goal_at in [
        SIT + Vec3::new(0.0, 2.2, 0.0),
        Vec3::new(0.0, 30.0, -60.0),
        Vec3::new(-3.0, 2.2, -33.0),
    ] {
        let goal = o.locate(goal_at).unwrap();
        let seg = astar::search(
            &mut field,
            &mut space,
            start,
            goal,
            Vec3::ZERO,
            false,
            astar::MAX_EXPANSIONS,
            f32::INFINITY,
        )
        .unwrap();
        let len: f64 = seg
            .leaves
            .windows(2)
            .map(|w| f64::from(o.leaf_center(w[0]).distance(o.leaf_center(w[1]))))
            .sum();
        // Integer micrometres per edge so the crate's Dijkstra can order costs.
        let um = |a: LeafId, b: LeafId| {
            (f64::from(o.leaf_center(a).distance(o.leaf_center(b))) * 1e6).round() as u64
        };
        let (_, best) = pathfinding::prelude::dijkstra(
            &start,
            |&u| {
                o.neighbours(u)
                    .iter()
                    .filter(|&&v| v == goal || astar::passable(o, v, Mode::Traditional))
                    .map(|&v| (v, um(u, v)))
                    .collect::<Vec<_>>()
            },
            |&u| u == goal,
        )
        .unwrap();
        let best = best as f64 / 1e6;
        assert!(
            (len - best).abs() < 1e-3 * best.max(1.0) + 1e-3,
            "A* {len} m vs Dijkstra {best} m to {goal_at}"
        );
        assert!(seg.leaves.iter().all(|&l| !o.is_solid(l)));
    }
}

/// The search's cost limit (what the annealer passes so a search need not finish a proposal
/// it would turn away): never a segment costlier than the limit; at or above a segment's cost,
/// the same segment; below it, none, for fewer expansions. Over 3 small campuses × 4 standing
/// users × 25 random pairs of flyable leaves, both the paper's costs and length only.
#[test]
fn a_cost_limit_turns_away_only_segments_that_cost_more() {
    use rand::{RngExt, SeedableRng};
    let (mut pairs, mut same, mut none_below) = (0usize, 0usize, 0usize);
    let (mut full_exp, mut below_exp) = (0u64, 0u64);
    for seed in 1..=3 {
        let fx = crate::testutil::small(seed);
        let s = &fx.scene;
        let o = s.octree();
        let prep = Prepared::new(s);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let flyable: Vec<LeafId> = (0..o.leaf_count() as LeafId)
            .filter(|&l| o.is_flyable(l))
            .collect();
        for pose in fx.standing_poses(&mut rng, 4, 0.3) {
            for traditional in [false, true] {
                let params = PlanParams::default();
                let viewers = [pose];
                let mut field = cost::CostField::new(s, &prep, &params, &viewers);
                let mut space = astar::SearchSpace::new(o.leaf_count());
                let mut run = |a, b, limit| {
                    let e = space.expansions;
                    let r = astar::search(
                        &mut field,
                        &mut space,
                        a,
                        b,
                        Vec3::ZERO,
                        traditional,
                        astar::MAX_EXPANSIONS,
                        limit,
                    );
                    (r, space.expansions - e)
                };
                for _ in 0..25 {
                    let a = flyable[rng.random_range(0..flyable.len())];
                    let b = flyable[rng.random_range(0..flyable.len())];
                    if a == b {
                        continue;
                    }
                    let (Some(full), e_full) = run(a, b, f32::INFINITY) else {
                        continue;
                    };
                    pairs += 1;
                    full_exp += e_full;
                    for limit in [full.cost * 0.5, full.cost * 0.99, full.cost * 1.01] {
                        let (r, e) = run(a, b, limit);
                        if let Some(seg) = &r {
                            assert!(seg.cost <= limit, "{} over the limit {limit}", seg.cost);
                        }
                        if limit > full.cost {
                            same += usize::from(r.is_some_and(|seg| seg == full));
                        } else {
                            none_below += usize::from(r.is_none());
                            if limit < full.cost * 0.6 {
                                below_exp += e;
                            }
                        }
                    }
                }
            }
        }
    }
    let same_rate = same as f64 / pairs as f64;
    let none_rate = none_below as f64 / (2 * pairs) as f64;
    let work = below_exp as f64 / full_exp as f64;
    println!(
        "{pairs} pairs: same segment above the limit {same_rate:.3}, none below {none_rate:.3}, \
         expansions at half the cost {work:.2} of the full search's"
    );
    assert!(pairs >= 200, "only {pairs} pairs");
    assert!(same_rate >= 0.99, "same segment in {same_rate:.3}");
    assert!(none_rate >= 0.95, "none below the cost in {none_rate:.3}");
    assert!(
        work < 0.7,
        "a limit at half the cost did {work:.2} of the work"
    );
}

#[test]
fn same_seed_same_plan_and_the_seed_matters() {
    let (soup, layout) = generate_with_layout(Preset::Small, 3);
    let s = bake(&soup, &BakeParams::default(), None).unwrap();
    let c = layout.lake_center;
    let eye = layout.eye_at(c.x + 30.0, c.y, EYE_HEIGHT);
    let run = |seed| {
        let mut r = PlanRequest::new(
            UserPose::looking(eye, 90.0, 0.0),
            ["sleep", "sit", "swim"].map(StoryStep::new).to_vec(),
        );
        r.params.seed = seed;
        plan(&s, &r, None).unwrap()
    };
    let (a, b) = (run(7), run(7));
    assert_eq!(a.waypoints, b.waypoints);
    assert_eq!(a.curve, b.curve);
    assert_curve_avoids_solid(&s, &a);
    let others: Vec<Plan> = (1..6).map(run).collect();
    assert!(
        others
            .iter()
            .any(|o| o.waypoints != a.waypoints || o.curve != a.curve)
    );
}

#[test]
fn fixed_waypoints_stay_fixed_and_the_curve_passes_through_them() {
    let s = wall_scene();
    let fixed = Vec3::new(-20.0, 9.0, -60.0);
    let mut req = PlanRequest::new(
        user(),
        vec![
            StoryStep::new("swim"),
            StoryStep::fixed("eat", fixed),
            StoryStep::new("sit"),
        ],
    );
    req.params.seed = 3;
    let p = plan(s, &req, None).unwrap();
    let leaf = s.octree().locate(fixed).unwrap();
    assert_eq!(p.waypoints[1].leaf, leaf);
    assert!(p.waypoints[1].fixed && !p.waypoints[0].fixed);
    assert!(
        p.curve
            .eval(p.waypoints[1].curve_t)
            .distance(s.octree().leaf_center(leaf))
            < 1e-3
    );
    assert_curve_avoids_solid(s, &p);
    // Inside the wall is refused with the step named.
    let bad = PlanRequest::new(
        user(),
        vec![StoryStep::fixed("sit", Vec3::new(0.0, 5.0, -30.5))],
    );
    match plan(s, &bad, None) {
        Err(e @ PlanError::BadPosition { step: 0, .. }) => {
            assert!(
                e.to_string().starts_with("story step 0 (sit): position"),
                "{e}"
            );
            assert!(e.to_string().ends_with("is inside geometry"), "{e}");
        }
        other => panic!("{other:?}"),
    }
    // The creature outside the scene is named as the creature, not as a step number.
    let mut away = PlanRequest::new(user(), vec![StoryStep::new("sit")]);
    away.creature = Some(Creature {
        position: Vec3::new(1.0e4, 5.0, 0.0),
        heading: Vec3::X,
    });
    match plan(s, &away, None) {
        Err(e @ PlanError::BadPosition { .. }) => {
            assert!(e.to_string().starts_with("the creature: position"), "{e}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn replan_continues_from_the_creature_position_and_tangent() {
    let s = wall_scene();
    let mut req = PlanRequest::new(user(), vec![StoryStep::new("swim"), StoryStep::new("sit")]);
    req.creature = Some(Creature {
        position: Vec3::new(0.0, 12.0, -15.0),
        heading: Vec3::NEG_Z,
    });
    let first = plan(s, &req, None).unwrap();
    // Part way along, the user steps 1 m right and turns a little.
    let t = first.curve.t_at_length(first.curve.length() * 0.3);
    let here = first.curve.eval(t);
    let heading = first.curve.tangent(t);
    let moved = UserPose::looking(Vec3::new(1.0, EYE_HEIGHT, 0.0), -5.0, 0.0);
    let done = first.waypoints.iter().filter(|w| w.curve_t <= t).count();
    let creature = Creature {
        position: here,
        heading,
    };
    let req2 = replan_request(&first, done, creature, vec![moved], PlanParams::default()).unwrap();
    let next = plan_with(s, &Prepared::new(s), &req2, None).unwrap();
    assert!(
        next.curve.eval(0.0).distance(here) < 1e-4,
        "no snap in position"
    );
    let angle = next
        .curve
        .tangent(0.0)
        .normalize()
        .dot(heading.normalize())
        .clamp(-1.0, 1.0)
        .acos()
        .to_degrees();
    assert!(angle < 1.0, "tangent jumps by {angle}°");
    assert_eq!(next.waypoints.len(), first.waypoints.len() - done);
    assert_curve_avoids_solid(s, &next);
}

#[test]
fn replan_warm_starts_only_steps_the_previous_plan_had_at_that_index() {
    let s = wall_scene();
    let story = vec![StoryStep::new("swim"), StoryStep::new("sit")];
    let first = plan(s, &PlanRequest::new(user(), story.clone()), None).unwrap();
    let pos = |k: usize| Some(first.waypoints[k].position);
    let params = PlanParams::default();
    let replan = |prev: Option<PreviousPlan>, story: &[StoryStep], done| {
        PlanRequest::replan(prev, story, done, None, vec![user()], params.clone())
    };
    let prev = |first_step| {
        Some(PreviousPlan {
            plan: &first,
            first_step,
        })
    };
    // Same story: every step warm; no creature is allowed.
    let r = replan(prev(0), &story, 0).unwrap();
    assert_eq!(r.warm_start, vec![pos(0), pos(1)]);
    assert_eq!(r.creature, None);
    // No previous plan: cold.
    assert_eq!(
        replan(None, &story, 0).unwrap().warm_start,
        vec![None, None]
    );
    // A changed step (now fixed) starts cold; the unchanged one stays warm.
    let changed = vec![StoryStep::new("swim"), StoryStep::fixed("sit", SIT)];
    assert_eq!(
        replan(prev(0), &changed, 0).unwrap().warm_start,
        vec![pos(0), None]
    );
    // The previous plan began at story step 1: its waypoint 0 is step 1 of the full story.
    let longer = vec![
        StoryStep::new("sit"),
        StoryStep::new("swim"),
        StoryStep::new("sit"),
    ];
    let r = replan(prev(1), &longer, 1).unwrap();
    assert_eq!(r.story, longer[1..]);
    assert_eq!(r.warm_start, vec![pos(0), pos(1)]);
    // Matching is by index: shifted by one, nothing matches.
    assert_eq!(
        replan(prev(0), &longer, 1).unwrap().warm_start,
        vec![None, None]
    );
    // Everything done.
    assert!(matches!(
        replan(prev(0), &story, 2),
        Err(PlanError::Invalid(_))
    ));
    assert!(matches!(
        replan(prev(0), &story, 9),
        Err(PlanError::Invalid(_))
    ));
}

/// The cost breakdown re-accounts each planned segment with the search's own step cost: its
/// path terms add up to the A* cost of that segment, and to an independent sum of eq. 6.
#[test]
fn the_breakdown_of_a_planned_segment_equals_its_astar_cost() {
    let s = wall_scene();
    let o = s.octree();
    let params = PlanParams {
        neck_weight: 0.5,
        ..Default::default()
    };
    assert!(params.lambda_vp > 0.0 && params.lambda_d > 0.0 && params.lambda_s > 0.0);
    let heading = Vec3::X;
    let mut req = PlanRequest::new(user(), vec![StoryStep::new("sit"), StoryStep::new("swim")]);
    req.creature = Some(Creature {
        position: SWIM + Vec3::new(0.0, 3.0, 0.0),
        heading,
    });
    req.params = params.clone();
    let planned = plan(s, &req, None).unwrap();
    let prep = Prepared::new(s);
    let mut field = cost::CostField::new(s, &prep, &params, &req.viewers);
    let mut space = astar::SearchSpace::new(o.leaf_count());
    // The planned segments: creature → sit (arriving with its heading), sit → swim.
    let ends = [
        (planned.path[0], planned.waypoints[0].leaf, heading),
        (
            planned.waypoints[0].leaf,
            planned.waypoints[1].leaf,
            Vec3::ZERO,
        ),
    ];
    let mut path = vec![planned.path[0]];
    let mut sum = metrics::CostBreakdown::default();
    for (a, b, h) in ends {
        let seg = astar::search(
            &mut field,
            &mut space,
            a,
            b,
            h,
            false,
            astar::MAX_EXPANSIONS,
            f32::INFINITY,
        )
        .expect("the planned segment is found again");
        path.extend(&seg.leaves[1..]);
        let t = metrics::segment_terms(&mut field, &seg.leaves, h);
        assert!(t.distance > 0.0 && t.path_visibility > 0.0 && t.smoothness > 0.0);
        let terms = t.path_visibility + t.distance + t.neck + t.smoothness;
        assert_eq!(t.total, terms);
        let tol = 1e-5 * seg.cost;
        assert!(
            (terms / params.lambda_path - seg.cost).abs() <= tol,
            "breakdown {terms} vs A* {}",
            seg.cost
        );
        // Eq. 6 summed independently of both: length × (λ_vp C_v + λ_d C_d + neck + λ_s C_s).
        let mut eq6 = 0.0f64;
        for k in 1..seg.leaves.len() {
            let (u, v) = (seg.leaves[k - 1], seg.leaves[k]);
            let (uc, vc) = (o.leaf_center(u), o.leaf_center(v));
            let from = if k >= 2 {
                o.leaf_center(seg.leaves[k - 2])
            } else {
                uc - h
            };
            let rate = params.lambda_vp * field.vis.cost(s, v)
                + params.lambda_d * field.distance_cost(vc)
                + params.neck_weight * field.neck_cost(vc)
                + params.lambda_s * cost::turn_cost(from, uc, vc);
            eq6 += f64::from(uc.distance(vc) / o.min_voxel() * rate);
        }
        assert!(
            (eq6 - f64::from(seg.cost)).abs() <= f64::from(tol),
            "eq. 6 {eq6} vs A* {}",
            seg.cost
        );
        sum.path_visibility += t.path_visibility;
        sum.distance += t.distance;
        sum.neck += t.neck;
        sum.smoothness += t.smoothness;
    }
    assert_eq!(path, planned.path, "these are the planned segments");
    // The plan's own breakdown is the same re-accounting (summed in one run, not per segment).
    let close = |a: f32, b: f32| (a - b).abs() <= 1e-5 * a.abs().max(b.abs());
    assert!(close(planned.costs.path_visibility, sum.path_visibility));
    assert!(close(planned.costs.distance, sum.distance));
    assert!(close(planned.costs.neck, sum.neck));
    assert!(close(planned.costs.smoothness, sum.smoothness));
}

#[test]
fn a_closed_box_is_unreachable_and_the_error_names_the_step() {
    let s = wall_scene();
    let mut req = PlanRequest::new(user(), vec![StoryStep::new("sit")]);
    req.creature = Some(Creature {
        position: Vec3::new(0.0, 40.0, -60.0),
        heading: Vec3::ZERO,
    });
    req.params.d_max = 1.0; // nothing to sit on within 1 m of the user's eye
    assert!(matches!(
        plan(s, &req, None),
        Err(PlanError::NoCandidates { step: 0, .. })
    ));
    let unknown = PlanRequest::new(user(), vec![StoryStep::new("dance")]);
    assert!(matches!(
        plan(s, &unknown, None),
        Err(PlanError::UnknownAction { step: 0, .. })
    ));
}

#[test]
fn cancel_flag_stops_planning_and_deadline_returns_best_so_far() {
    let s = wall_scene();
    let cancel = AtomicBool::new(true);
    let req = PlanRequest::new(user(), vec![StoryStep::new("swim"), StoryStep::new("sit")]);
    assert!(matches!(
        plan(s, &req, Some(&cancel)),
        Err(PlanError::Cancelled)
    ));
    let mut quick = req.clone();
    quick.params.deadline_ms = Some(1e-3);
    let p = plan(s, &quick, None).unwrap();
    assert!(p.deadline_hit);
    assert_eq!(p.waypoints.len(), 2);
}

/// A plan whose deadline has passed prices one of the beam's starts, not all of them (each
/// costs its full searches): over small campuses and standing users it searches no more than
/// with every start priced (as before), less in most, and is still a whole plan, flagged.
#[test]
fn a_passed_deadline_cuts_the_pricing_of_starts() {
    use rand::SeedableRng;
    let (mut plans, mut less) = (0, 0);
    for seed in 1..=3u64 {
        let f = crate::testutil::small(seed);
        let prep = Prepared::new(&f.scene);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed + 20);
        for pose in f.standing_poses(&mut rng, 4, 0.4) {
            let mut req =
                PlanRequest::new(pose, ["sleep", "sit", "swim"].map(StoryStep::new).to_vec());
            req.params.deadline_ms = Some(1e-3);
            let cut = plan_with(&f.scene, &prep, &req, None).unwrap();
            anneal::ALL_STARTS.with(|a| a.set(true));
            let all = plan_with(&f.scene, &prep, &req, None);
            anneal::ALL_STARTS.with(|a| a.set(false));
            let all = all.unwrap();
            assert!(cut.deadline_hit && cut.waypoints.len() == 3);
            assert!(
                cut.expansions <= all.expansions,
                "{} > {}",
                cut.expansions,
                all.expansions
            );
            plans += 1;
            less += usize::from(cut.expansions < all.expansions);
        }
    }
    assert_eq!(plans, 12);
    assert!(2 * less >= plans, "less search in only {less} of {plans}");
}

#[test]
fn surface_mode_walks_on_surfaces_only() {
    let s = wall_scene();
    let mut req = PlanRequest::new(user(), vec![StoryStep::new("sit")]);
    req.creature = Some(Creature {
        position: SWIM + Vec3::new(0.0, 2.2, 0.0),
        heading: Vec3::ZERO,
    });
    req.params.mode = Mode::Surface;
    let p = plan(s, &req, None).unwrap();
    let o = s.octree();
    assert!(
        p.path
            .iter()
            .all(|&l| o.leaf_flags(l) & flags::SURFACE != 0)
    );
    assert!(
        p.path.iter().all(|&l| o.leaf_center(l).y < 3.0),
        "walking never leaves the lawn"
    );
}

#[test]
fn option_several_viewers_best_visibility_sees_at_least_as_much() {
    let s = wall_scene();
    let behind = UserPose::looking(Vec3::new(0.0, EYE_HEIGHT, -200.0), 180.0, 0.0);
    let mut one = PlanRequest::new(user(), vec![StoryStep::new("sit")]);
    one.creature = Some(Creature {
        position: Vec3::new(0.0, 10.0, -50.0),
        heading: Vec3::ZERO,
    });
    let mut two = one.clone();
    two.viewers.push(behind);
    let viewers = two.viewers.clone();
    let prep = Prepared::new(s);
    let single = cost::CostField::new(s, &prep, &one.params, &one.viewers);
    let multi = cost::CostField::new(s, &prep, &two.params, &viewers);
    // A spot behind the wall seen only from the second viewer.
    let hidden = s.octree().locate(Vec3::new(0.0, 3.0, -45.0)).unwrap();
    let (mut a, mut b) = (single, multi);
    assert!(b.vis.cost(s, hidden) < a.vis.cost(s, hidden));
    let mut mean = PlanRequest {
        params: PlanParams {
            viewers: ViewerCombine::Mean,
            ..Default::default()
        },
        ..two.clone()
    };
    mean.viewers = viewers.clone();
    let mut m = cost::CostField::new(s, &prep, &mean.params, &mean.viewers);
    let cm = m.vis.cost(s, hidden);
    assert!(cm > b.vis.cost(s, hidden) && cm < a.vis.cost(s, hidden) + 1e-6);
    assert!(plan(s, &two, None).is_ok());
}

#[test]
fn option_comfort_band_keeps_the_curve_out_of_the_users_face() {
    let s = wall_scene();
    let run = |band| {
        let mut req = PlanRequest::new(user(), vec![StoryStep::new("sit")]);
        req.creature = Some(Creature {
            position: Vec3::new(-20.0, 3.0, -12.0),
            heading: Vec3::ZERO,
        });
        req.params.comfort_band = band;
        plan(s, &req, None).unwrap()
    };
    let near = run(None);
    let banded = run(Some((25.0, 60.0)));
    assert!(
        banded.metrics.min_distance > near.metrics.min_distance,
        "{:?} vs {:?}",
        banded.metrics,
        near.metrics
    );
}

#[test]
fn option_neck_comfort_lowers_the_curve() {
    let s = wall_scene();
    let run = |w| {
        let mut req = PlanRequest::new(user(), vec![StoryStep::new("sit")]);
        req.creature = Some(Creature {
            position: Vec3::new(-10.0, 50.0, -70.0),
            heading: Vec3::ZERO,
        });
        req.params.neck_weight = w;
        req.params.neck_free_deg = 5.0;
        plan(s, &req, None).unwrap()
    };
    let mean_y = |p: &Plan| {
        (0..=200)
            .map(|k| {
                p.curve
                    .point_at_length(p.curve.length() * k as f32 / 200.0)
                    .y
            })
            .sum::<f32>()
            / 201.0
    };
    let (free, comfy) = (run(0.0), run(10.0));
    assert!(
        mean_y(&comfy) < mean_y(&free) - 0.2,
        "{} vs {}",
        mean_y(&comfy),
        mean_y(&free)
    );
}

#[test]
fn depth_map_visibility_agrees_with_exact_ray_casts() {
    let (soup, layout) = generate_with_layout(Preset::Small, 4);
    let s = bake(
        &soup,
        &BakeParams {
            min_voxel: 1.0,
            ..Default::default()
        },
        None,
    )
    .unwrap();
    let o = s.octree();
    let c = layout.lake_center;
    let mut total = 0usize;
    let mut agree = 0usize;
    for (k, yaw) in [60.0f32, 90.0, 120.0, 200.0].into_iter().enumerate() {
        let ex = c.x + 25.0 + k as f32 * 5.0;
        let pose = UserPose::looking(layout.eye_at(ex, c.y, EYE_HEIGHT), yaw, 3.0);
        let map = visibility::DepthMap::render(&s, &pose, 640);
        let f = pose.frustum();
        let cell = o.min_voxel();
        for l in (0..o.leaf_count() as LeafId).step_by(7) {
            if o.is_solid(l) || !f.contains(o.leaf_center(l)) {
                continue;
            }
            let (lo, hi) = o.leaf_bounds(l);
            for q in [lo, hi, (lo + hi) * 0.5, Vec3::new(lo.x, hi.y, lo.z)] {
                if !f.contains(q) {
                    continue;
                }
                let exact = !s.segment_occluded_exact(pose.eye, q);
                let fast = map.point_visible(q);
                total += 1;
                if exact == fast {
                    agree += 1;
                    continue;
                }
                // A disagreement must sit within a voxel of a silhouette: geometry passes
                // within one voxel of the line of sight.
                let mesh = s.exact_mesh().unwrap();
                let len = pose.eye.distance(q);
                let near_edge = (4..=(len / 0.25) as usize).any(|k| {
                    use parry3d::query::PointQuery;
                    let x = pose.eye.lerp(q, (k as f32 * 0.25 / len).min(1.0));
                    mesh.distance_to_local_point(x, true) <= cell
                });
                assert!(
                    near_edge,
                    "{q}: exact {exact}, depth map {fast}, not near a silhouette"
                );
            }
        }
    }
    assert!(total > 2000, "{total} samples");
    assert!(agree as f64 >= 0.99 * total as f64, "{agree}/{total} agree");
}

#[test]
fn surface_leaves_thinner_than_the_clearance_are_still_landing_places() {
    // 1 m voxels with the default 1 m clearance: no surface leaf centre keeps the clearance,
    // yet the creature must still find places to sit (regression: "no candidate place").
    let mut soup = TriangleSoup::new();
    let g = soup.builtin("grass");
    soup.push_quad(
        Vec3::new(-40.0, 0.0, -40.0),
        Vec3::new(-40.0, 0.0, 40.0),
        Vec3::new(40.0, 0.0, 40.0),
        Vec3::new(40.0, 0.0, -40.0),
        g,
    );
    let s = bake(
        &soup,
        &BakeParams {
            min_voxel: 1.0,
            ..Default::default()
        },
        None,
    )
    .unwrap();
    let p = plan(
        &s,
        &PlanRequest::new(user(), vec![StoryStep::new("sit"), StoryStep::new("eat")]),
        None,
    )
    .unwrap();
    assert!(
        p.waypoints.iter().all(|w| w.compatibility > 0.4),
        "{:?}",
        p.waypoints
    );
    assert_curve_avoids_solid(&s, &p);
}

/// The best compatibility for `action` among the surface places within `d_max` metres of
/// `eye`, counted from the prepared candidate lists (not from the planner).
fn best_in_reach(scene: &Scene, prep: &Prepared, eye: Vec3, action: usize, d_max: f32) -> f32 {
    prep.surface
        .iter()
        .zip(&prep.surface_centers)
        .filter(|(_, c)| c.distance(eye) <= d_max)
        .map(|(&l, _)| scene.compatibility(l, action))
        .fold(0.0f32, f32::max)
}

/// Standing users on four small procedural campuses, random 3-action stories: every free waypoint is
/// at least `min_compatibility` suitable whenever a candidate within D_max is (counted here from
/// the prepared candidate lists, not from the planner), and `below_floor` flags exactly the
/// others.
#[test]
fn no_waypoint_below_the_floor_while_a_place_at_it_is_in_reach() {
    use rand::{RngExt, SeedableRng};
    let (mut plans, mut waypoints, mut flagged) = (0, 0, 0);
    for seed in 1..=4u64 {
        let f = crate::testutil::small(seed);
        let scene = &f.scene;
        let prep = Prepared::new(scene);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let poses = f.standing_poses(&mut rng, 4, 0.4);
        for pose in poses {
            let mut actions = scene.actions().to_vec();
            for i in (1..actions.len()).rev() {
                actions.swap(i, rng.random_range(0..=i));
            }
            let mut req = PlanRequest::new(
                pose,
                actions[..3].iter().map(|a| StoryStep::new(a)).collect(),
            );
            req.params.seed = seed;
            let p = plan_with(scene, &prep, &req, None).unwrap();
            plans += 1;
            for w in &p.waypoints {
                let best = best_in_reach(scene, &prep, pose.eye, w.action_index, req.params.d_max);
                waypoints += 1;
                if best >= 0.5 {
                    assert!(
                        w.compatibility >= 0.5,
                        "{} at {} with {best} in reach",
                        w.action,
                        w.compatibility
                    );
                    assert!(!w.below_floor);
                } else {
                    assert!(w.below_floor, "{} not flagged", w.action);
                    assert!(
                        w.compatibility >= best - BEST_AVAILABLE_MARGIN,
                        "{} at {} below its floor, with {best} in reach",
                        w.action,
                        w.compatibility
                    );
                    flagged += 1;
                }
            }
        }
    }
    assert_eq!(plans, 16);
    assert!(waypoints == 48 && flagged < waypoints);
}

/// A step whose floor no place within D_max reaches goes, by default, to about the best place
/// there is (within `BEST_AVAILABLE_MARGIN` of the best compatibility, counted here from the
/// prepared candidate lists), not wherever visibility and distance like best: over four small
/// campuses, standing users, five-action stories with a floor of 0.9. The same stories with
/// those steps' floors off (compatibility only as a weight, as before the margin) show the
/// test can tell.
#[test]
fn a_step_below_its_floor_goes_to_about_the_best_place_there_is() {
    use rand::SeedableRng;
    let (mut placed, mut near_best, mut lower) = (0, 0, 0);
    for seed in 1..=4u64 {
        let f = crate::testutil::small(seed);
        let scene = &f.scene;
        let prep = Prepared::new(scene);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed + 10);
        for pose in f.standing_poses(&mut rng, 6, 0.4) {
            let mut req = PlanRequest::new(
                pose,
                scene.actions().iter().map(|a| StoryStep::new(a)).collect(),
            );
            req.params.min_compatibility = 0.9;
            req.params.seed = seed;
            let best: Vec<f32> = scene
                .actions()
                .iter()
                .map(|a| {
                    let ai = scene.action_index(a).unwrap();
                    best_in_reach(scene, &prep, pose.eye, ai, req.params.d_max)
                })
                .collect();
            let p = plan_with(scene, &prep, &req, None).unwrap();
            let mut free = req.clone();
            for (k, s) in free.story.iter_mut().enumerate() {
                if best[k] < 0.9 {
                    s.min_compatibility = Some(0.0);
                }
            }
            let q = plan_with(scene, &prep, &free, None).unwrap();
            for (k, w) in p.waypoints.iter().enumerate() {
                assert_eq!(w.below_floor, best[k] < 0.9, "{} flagged", w.action);
                if !w.below_floor {
                    continue;
                }
                placed += 1;
                near_best += usize::from(w.compatibility >= best[k] - BEST_AVAILABLE_MARGIN);
                lower +=
                    usize::from(q.waypoints[k].compatibility < best[k] - BEST_AVAILABLE_MARGIN);
            }
        }
    }
    eprintln!(
        "{near_best} of {placed} below-floor steps within the margin of the best; without a floor {lower} went lower"
    );
    assert!(placed >= 20, "{placed} cases");
    assert_eq!(
        near_best, placed,
        "every below-floor step within the margin of the best"
    );
    assert!(lower > 0, "the cases tell the policy from no floor");
}

/// An action whose best place within reach misses its floor fails, is dropped, or is placed
/// and flagged, as the parameters say; never silently.
#[test]
fn an_unreachable_floor_fails_drops_or_flags_as_asked() {
    let f = crate::testutil::small(2);
    let scene = &f.scene;
    let prep = Prepared::new(scene);
    let eye = f.layout.eye_at(
        f.layout.lake_center.x + 30.0,
        f.layout.lake_center.y,
        EYE_HEIGHT,
    );
    let pose = UserPose::looking(eye, 90.0, 0.0);
    let sit = scene.action_index("sit").unwrap();
    let best = best_in_reach(scene, &prep, eye, sit, PlanParams::default().d_max);
    assert!(best < 1.0, "the test needs a floor above the best sit");
    let mut sit_step = StoryStep::new("sit");
    sit_step.min_compatibility = Some((best + 0.01).min(1.0));
    let story = vec![StoryStep::new("swim"), sit_step, StoryStep::new("sleep")];
    let with = |policy| {
        let mut r = PlanRequest::new(pose, story.clone());
        r.params.below_floor = policy;
        plan_with(scene, &prep, &r, None)
    };
    match with(BelowFloor::Fail) {
        Err(PlanError::NoCompatiblePlace {
            step: 1, action, ..
        }) => assert_eq!(action, "sit"),
        other => panic!("expected NoCompatiblePlace, got {other:?}"),
    }
    let dropped = with(BelowFloor::Drop).unwrap();
    assert_eq!(dropped.dropped.len(), 1);
    assert_eq!(
        (dropped.dropped[0].step, dropped.dropped[0].action.as_str()),
        (1, "sit")
    );
    let kept: Vec<&str> = dropped
        .waypoints
        .iter()
        .map(|w| w.action.as_str())
        .collect();
    assert_eq!(kept, ["swim", "sleep"]);
    // Waypoints name their own story step; a replan of the whole story warm-starts each
    // step from its own waypoint and the dropped one from nothing.
    let steps: Vec<usize> = dropped.waypoints.iter().map(|w| w.step).collect();
    assert_eq!(steps, [0, 2]);
    let again = PlanRequest::replan(
        Some(PreviousPlan {
            plan: &dropped,
            first_step: 0,
        }),
        &story,
        0,
        None,
        vec![pose],
        PlanParams::default(),
    )
    .unwrap();
    assert_eq!(
        again.warm_start,
        [
            Some(dropped.waypoints[0].position),
            None,
            Some(dropped.waypoints[1].position)
        ]
    );
    let placed = with(BelowFloor::BestAvailable).unwrap();
    assert!(placed.dropped.is_empty());
    let flags: Vec<bool> = placed.waypoints.iter().map(|w| w.below_floor).collect();
    assert_eq!(flags, [false, true, false]);
}

/// Every waypoint's look direction turns a view from the user's eye onto it: the forward
/// vector of `UserPose::looking(eye, yaw, pitch)` points at the waypoint (checked by the
/// angle between them), for in-view and out-of-view waypoints alike.
#[test]
fn each_waypoints_look_direction_points_the_view_at_it() {
    let f = crate::testutil::small(3);
    let prep = Prepared::new(&f.scene);
    let c = f.layout.lake_center;
    let (mut seen, mut unseen) = (0, 0);
    for (k, yaw) in [0.0f32, 90.0, 180.0, 270.0].into_iter().enumerate() {
        let eye = f.layout.eye_at(c.x + 30.0 + k as f32, c.y, EYE_HEIGHT);
        let pose = UserPose::looking(eye, yaw, 0.0);
        let req = PlanRequest::new(pose, ["swim", "sit", "sleep"].map(StoryStep::new).to_vec());
        let p = plan_with(&f.scene, &prep, &req, None).unwrap();
        for w in &p.waypoints {
            let fwd = UserPose::looking(eye, w.look_yaw_deg, w.look_pitch_deg).forward();
            let to = (w.position - eye).normalize();
            let angle = fwd.dot(to).clamp(-1.0, 1.0).acos().to_degrees();
            assert!(angle < 0.1, "{} off by {angle}°", w.action);
            if w.visibility > 0.0 {
                seen += 1
            } else {
                unseen += 1
            }
        }
    }
    assert_eq!(seen + unseen, 12);
    assert!(
        seen > 0 && unseen > 0,
        "{seen} seen, {unseen} unseen: both kinds checked"
    );
}

/// The wall scene's user turned to see the *sit* spot but not the *swim* spot.
fn facing_sit() -> UserPose {
    let d = SIT - user().eye;
    UserPose::looking(user().eye, (-d.x).atan2(-d.z).to_degrees(), 0.0)
}

#[test]
fn steps_that_can_be_seen_stay_in_view_when_another_cannot() {
    let scene = wall_scene();
    let pose = facing_sit();
    assert!(!pose.frustum().contains(SWIM), "the pond is out of view");
    let story = ["sit", "swim", "sit"].map(StoryStep::new).to_vec();
    let mut passed = 0;
    for seed in 1..=6 {
        let mut req = PlanRequest::new(pose, story.clone());
        req.params.seed = seed;
        let p = plan(scene, &req, None).unwrap();
        let sits_seen = p.waypoints.iter().filter(|w| w.action == "sit").all(|w| {
            w.visibility >= anneal::SEEN
                && pose.frustum().contains(w.position)
                && !scene.segment_occluded_exact(pose.eye, w.position + Vec3::Y * 0.25)
        });
        let swim = &p.waypoints[1];
        // The pond is the only place for it: out of view, at full compatibility.
        assert!(swim.compatibility > 0.9 && !pose.frustum().contains(swim.position));
        passed += usize::from(sits_seen);
    }
    assert_eq!(passed, 6, "sit seen in {passed} of 6 seeds");
    // For comparison (the eval measures the difference over many situations).
    let mut req = PlanRequest::new(pose, story);
    req.params.keep_in_view = false;
    let p = plan(scene, &req, None).unwrap();
    println!(
        "keep_in_view off: sit visibility {:?}",
        p.waypoints.iter().map(|w| w.visibility).collect::<Vec<_>>()
    );
}

#[test]
fn a_wider_view_margin_sees_what_the_narrow_view_does_not() {
    let pose = facing_sit();
    let wide = pose.widened(20.0);
    assert!((wide.vfov_deg - (pose.vfov_deg + 40.0)).abs() < 1e-3);
    let half_h = |p: &UserPose| {
        ((p.vfov_deg * 0.5).to_radians().tan() * p.aspect)
            .atan()
            .to_degrees()
    };
    assert!((half_h(&wide) - half_h(&pose) - 20.0).abs() < 1e-3);
    assert!(!pose.frustum().contains(SWIM) && wide.frustum().contains(SWIM));
    assert_eq!(pose.widened(0.0), pose);
    // The planner then keeps the pond's swim visible in its own cost, but reports the
    // curve's metrics against the user's real view.
    let mut req = PlanRequest::new(pose, vec![StoryStep::new("swim")]);
    req.params.view_margin_deg = 20.0;
    let p = plan(wall_scene(), &req, None).unwrap();
    assert!(p.waypoints[0].visibility > 0.0, "seen through the margin");
    assert!(p.metrics.visible_fraction < 0.5, "but not by the user");
    req.params.view_margin_deg = 61.0;
    assert!(
        matches!(plan(wall_scene(), &req, None), Err(PlanError::Param(e)) if e.name == "view_margin_deg")
    );
}

#[test]
fn more_chains_never_find_a_clearly_costlier_plan() {
    // The descent after the chains polishes the best chain's end, so four chains can end a
    // hair above one chain polished from a worse place; they must never end clearly above it,
    // and must be cheaper over all the plans.
    let f = crate::testutil::small(2);
    let prep = Prepared::new(&f.scene);
    let c = f.layout.lake_center;
    let (mut better, mut worse, mut n) = (0, 0, 0);
    let (mut sum_one, mut sum_four) = (0.0f64, 0.0f64);
    for (k, yaw) in [0.0f32, 72.0, 144.0, 216.0, 288.0].into_iter().enumerate() {
        let eye = f
            .layout
            .eye_at(c.x + 25.0 + 3.0 * k as f32, c.y - 10.0, EYE_HEIGHT);
        let pose = UserPose::looking(eye, yaw, 0.0);
        for seed in 1..=3 {
            let mut req =
                PlanRequest::new(pose, ["sit", "swim", "sleep"].map(StoryStep::new).to_vec());
            req.params.seed = seed;
            req.params.chains = 1;
            let one = plan_with(&f.scene, &prep, &req, None).unwrap().costs.total;
            req.params.chains = 4;
            let four = plan_with(&f.scene, &prep, &req, None).unwrap().costs.total;
            assert!(
                four <= one * 1.01 + 1e-3,
                "pose {k} seed {seed}: 4 chains {four} > 1 chain {one} by more than 1 %"
            );
            better += usize::from(four < one - 1e-3);
            worse += usize::from(four > one + 1e-3);
            sum_one += one as f64;
            sum_four += four as f64;
            n += 1;
        }
    }
    println!("4 chains cheaper than 1 in {better} of {n} plans, costlier in {worse}");
    assert!(
        sum_four <= sum_one,
        "4 chains cost {sum_four} in all against {sum_one} for 1"
    );
}

#[test]
fn replans_while_walking_keep_future_waypoints_in_place() {
    let story = ["sit", "swim", "sit"].map(StoryStep::new).to_vec();
    let walk = |hysteresis: f32, seed: u64| -> Vec<f32> {
        let params = PlanParams {
            seed,
            replan_hysteresis: hysteresis,
            ..Default::default()
        };
        let mut req = PlanRequest::new(user(), story.clone());
        req.params = params.clone();
        let mut prev = plan(wall_scene(), &req, None).unwrap();
        let mut moved = Vec::new();
        for k in 1..=10 {
            let pose = UserPose::looking(
                user().eye + Vec3::new(0.3 * k as f32, 0.0, -(k as f32)),
                0.0,
                0.0,
            );
            let r = PlanRequest::replan(
                Some(PreviousPlan {
                    plan: &prev,
                    first_step: 0,
                }),
                &story,
                0,
                None,
                vec![pose],
                params.clone(),
            )
            .unwrap();
            let next = plan(wall_scene(), &r, None).unwrap();
            moved.extend(
                prev.waypoints
                    .iter()
                    .zip(&next.waypoints)
                    .map(|(a, b)| a.position.distance(b.position)),
            );
            prev = next;
        }
        moved
    };
    let median = |mut v: Vec<f32>| {
        v.sort_by(f32::total_cmp);
        v[v.len() / 2]
    };
    let (mut with, mut without) = (Vec::new(), Vec::new());
    for seed in 1..=4 {
        with.extend(walk(0.05, seed));
        without.extend(walk(0.0, seed));
    }
    let n = with.len();
    let (m_with, m_without) = (median(with.clone()), median(without));
    let still = with.iter().filter(|&&d| d <= 2.0).count();
    println!(
        "walking 10 m: median move {m_with:.2} m with hysteresis, {m_without:.2} m without; {still} of {n} moves ≤ 2 m"
    );
    assert!(m_with <= 2.0, "median move {m_with} m");
    assert!(still * 10 >= n * 8, "only {still} of {n} moves ≤ 2 m");
}

#[test]
fn a_waypoint_in_the_creatures_own_leaf_is_still_on_the_curve() {
    let scene = wall_scene();
    let o = scene.octree();
    let mut checked = 0;
    let first = plan(
        scene,
        &PlanRequest::new(facing_sit(), vec![StoryStep::new("sit")]),
        None,
    )
    .unwrap()
    .waypoints[0]
        .position;
    for dx in [-0.3f32, 0.0, 0.3] {
        // In the leaf of the best place, away from its centre.
        let at = first + Vec3::new(dx, 0.1, 0.2);
        let leaf = o.locate(at).unwrap();
        let mut req = PlanRequest::new(facing_sit(), vec![StoryStep::new("sit")]);
        req.creature = Some(Creature {
            position: at,
            heading: Vec3::X,
        });
        let p = plan(scene, &req, None).unwrap();
        let w = &p.waypoints[0];
        checked += usize::from(w.leaf == leaf);
        let off = p.curve.eval(w.curve_t).distance(w.position);
        assert!(off < 0.05, "waypoint {off} m off the curve");
    }
    assert!(checked > 0, "no plan chose the creature's own leaf");
}

/// Standing users on three small campuses, 2-action stories with the creature starting 20 m
/// up: balls of 0.5 m are put on the first plan's curve at a quarter, half and three quarters
/// of its length, and the story is planned again with them. Sampled every 0.1 m (an
/// independent check: distances computed here, not `Blocked`), the new curve keeps the
/// clearance from every ball except within the leaves the plan must reach (its waypoints and
/// start, and their neighbours, where a ball may sit on the very place).
#[test]
fn replans_with_obstacles_on_the_curve_keep_the_clearance_from_them() {
    use crate::scene::obstacle::Obstacle;
    use rand::SeedableRng;
    let (mut cases, mut kept, mut samples) = (0, 0, 0);
    for seed in 1..=3u64 {
        let f = crate::testutil::small(seed);
        let scene = &f.scene;
        let prep = Prepared::new(scene);
        let o = scene.octree();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed + 40);
        let poses = f.standing_poses(&mut rng, 4, 0.4);
        for pose in poses {
            let mut req =
                PlanRequest::new(pose, vec![StoryStep::new("sit"), StoryStep::new("eat")]);
            req.params.seed = seed;
            req.creature = Some(Creature {
                position: pose.eye + Vec3::new(10.0, 20.0, 0.0),
                heading: Vec3::X,
            });
            let Ok(first) = plan_with(scene, &prep, &req, None) else {
                continue;
            };
            let len = first.curve.length();
            req.obstacles = [0.25, 0.5, 0.75]
                .iter()
                .map(|&k| Obstacle::Sphere {
                    center: first.curve.point_at_length(k * len),
                    radius: 0.5,
                })
                .collect();
            let Ok(p) = plan_with(scene, &prep, &req, None) else {
                continue;
            };
            cases += 1;
            // The balls do stand in the first plan's way.
            assert!(
                super::blocked::first_blocked(scene, &req.obstacles, &first.curve, 0.0, 0.1)
                    .is_some()
            );
            let mut must: Vec<LeafId> = p
                .waypoints
                .iter()
                .filter_map(|w| o.locate(w.position))
                .chain(o.locate(p.curve.eval(0.0)))
                .collect();
            let near: Vec<LeafId> = must
                .iter()
                .flat_map(|&l| o.neighbours(l).to_vec())
                .collect();
            must.extend(near);
            let n = (p.curve.length() / 0.1).ceil() as usize;
            let ok = (0..=n).all(|k| {
                let q = p.curve.point_at_length(k as f32 * 0.1);
                if o.locate(q).is_some_and(|l| must.contains(&l)) {
                    return true;
                }
                samples += 1;
                req.obstacles
                    .iter()
                    .all(|b| b.distance_to_point(q) >= scene.clearance() - 1e-3)
            });
            kept += usize::from(ok);
        }
    }
    assert!(cases >= 9, "{cases} of 12 situations planned twice");
    assert_eq!(
        kept, cases,
        "{kept} of {cases} replans keep the clearance ({samples} samples)"
    );
}

/// Consecutive steps never share a place (nor stand closer than the separation), over
/// campuses, poses, seeds and stories that repeat an action, where sharing is what the cost
/// alone would pick: a path of length zero costs nothing.
#[test]
fn consecutive_steps_are_kept_apart_even_when_one_place_suits_both() {
    use rand::{RngExt, SeedableRng};
    let (mut plans, mut pairs) = (0, 0);
    for seed in 1..=3u64 {
        let f = crate::testutil::small(seed);
        let scene = &f.scene;
        let prep = Prepared::new(scene);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed + 100);
        let poses = f.standing_poses(&mut rng, 4, 0.4);
        let actions = scene.actions().to_vec();
        for pose in poses {
            // An action twice in a row, then another: its best place would take both.
            let a = &actions[rng.random_range(0..actions.len())];
            let b = &actions[rng.random_range(0..actions.len())];
            let mut req = PlanRequest::new(
                pose,
                vec![StoryStep::new(a), StoryStep::new(a), StoryStep::new(b)],
            );
            req.params.seed = seed;
            let p = plan_with(scene, &prep, &req, None).unwrap();
            plans += 1;
            for w in p.waypoints.windows(2) {
                pairs += 1;
                let d = w[0].position.distance(w[1].position);
                assert!(
                    w[0].leaf != w[1].leaf && d >= req.params.min_step_separation,
                    "seed {seed}: {} and {} {d} m apart",
                    w[0].action,
                    w[1].action
                );
            }
            // The first action done, the creature resting at its place, the user a step
            // aside: the next place keeps apart from the done one, warm or not.
            let moved = UserPose {
                eye: pose.eye + Vec3::X,
                ..pose
            };
            let at = Creature {
                position: p.waypoints[0].position,
                heading: Vec3::ZERO,
            };
            for warm in [true, false] {
                let mut r =
                    replan::replan_request(&p, 1, at, vec![moved], req.params.clone()).unwrap();
                if !warm {
                    r.warm_start.clear();
                }
                let q = plan_with(scene, &prep, &r, None).unwrap();
                pairs += 1;
                let d = q.waypoints[0].position.distance(p.waypoints[0].position);
                assert!(
                    d >= req.params.min_step_separation,
                    "seed {seed}: replanned {} {d} m from the done {}",
                    q.waypoints[0].action,
                    p.waypoints[0].action
                );
            }
        }
    }
    assert_eq!((plans, pairs), (12, 48));
}

/// A separation no plan can keep (the only places at the floor are closer together) is
/// dropped for that plan rather than failing it; fixed steps may share a place.
#[test]
fn a_separation_no_plan_can_keep_is_dropped_and_fixed_steps_may_share_a_place() {
    // *sit* reaches the floor only within 6 m of SIT: two sits cannot be 20 m apart.
    let mut req = PlanRequest::new(user(), vec![StoryStep::new("sit"), StoryStep::new("sit")]);
    req.params.min_step_separation = 20.0;
    let p = plan(wall_scene(), &req, None).unwrap();
    assert_eq!(p.waypoints.len(), 2);
    assert!(p.waypoints.iter().all(|w| w.compatibility >= 0.5));
    // Kept at 2 m, the same story puts the sits apart.
    req.params.min_step_separation = 2.0;
    let p = plan(wall_scene(), &req, None).unwrap();
    assert!(p.waypoints[0].position.distance(p.waypoints[1].position) >= 2.0);
    // Two fixed steps at one place are the designer's choice.
    let at = SIT + Vec3::new(0.0, 3.0, 0.0);
    req.story = vec![StoryStep::fixed("sit", at), StoryStep::fixed("sit", at)];
    let p = plan(wall_scene(), &req, None).unwrap();
    assert_eq!(p.waypoints[0].leaf, p.waypoints[1].leaf);
}

/// Regression (eval case small-3 #16, story *sit, sleep*): sit's only good place is one that
/// sleep also likes, and with the separation one of them must step aside. The chains ended
/// with sleep holding it and sit on a roof, 9 % above the optimum, because no single move can
/// hand the place over; the descent's pair move does. The plan must come within 1 % of the
/// best of 16 long runs, and see its path as well as that optimum does.
#[test]
fn the_descent_hands_a_shared_place_to_the_step_that_needs_it() {
    let f = crate::testutil::small(3);
    let prep = Prepared::new(&f.scene);
    let eye = Vec3::new(10.614378, 0.746_536_4, -41.00016);
    let pose = UserPose::looking(eye, (-0.983_084_3f32).atan2(0.183_153_8).to_degrees(), 0.0);
    let story = vec![StoryStep::new("sit"), StoryStep::new("sleep")];
    let seed: u64 = 5_750_019_910_122_562_004;
    let mut req = PlanRequest::new(pose, story.clone());
    req.params.seed = seed;
    let ours = plan_with(&f.scene, &prep, &req, None).unwrap();
    let reference = (101..117u64)
        .map(|k| {
            let mut r = PlanRequest::new(pose, story.clone());
            r.params.seed = seed.wrapping_mul(1000).wrapping_add(k);
            r.params.max_iterations *= 4;
            r.params.window *= 4;
            plan_with(&f.scene, &prep, &r, None).unwrap()
        })
        .min_by(|a, b| a.costs.total.total_cmp(&b.costs.total))
        .unwrap();
    assert!(
        ours.costs.total <= reference.costs.total * 1.01,
        "ours {} vs the reference {}",
        ours.costs.total,
        reference.costs.total
    );
    assert!(ours.metrics.visible_fraction >= reference.metrics.visible_fraction - 0.05);
    let d = ours.waypoints[0]
        .position
        .distance(ours.waypoints[1].position);
    assert!(d >= req.params.min_step_separation, "{d} m apart");
}

/// The annealer's lower bounds (`plan::bound`) turn a proposal away only where its priced
/// cost would: plans with and without them are the same, cold (the descent) and after a 1 m
/// step (the hysteresis), and together they do less search work. 3 small campuses × 4
/// standing users × 2 annealer seeds, 24 cold plans and 24 replans.
#[test]
fn bounds_change_no_plan_and_save_search_work() {
    use rand::SeedableRng;
    let (mut n, mut same) = (0usize, 0usize);
    let (mut exp_with, mut exp_without) = (0u64, 0u64);
    let story = ["sit", "swim", "sleep"].map(StoryStep::new).to_vec();
    for scene_seed in 1..=3u64 {
        let fx = crate::testutil::small(scene_seed);
        let prep = Prepared::new(&fx.scene);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(scene_seed);
        for pose in fx.standing_poses(&mut rng, 4, 0.3) {
            for seed in 1..=2 {
                let run = |bounds: bool| {
                    super::anneal::NO_BOUNDS.with(|b| b.set(!bounds));
                    let mut req = PlanRequest::new(pose, story.clone());
                    req.params.seed = seed;
                    let first = plan_with(&fx.scene, &prep, &req, None).unwrap();
                    let t = first.curve.t_at_length(first.curve.length() * 0.1);
                    let creature = Creature {
                        position: first.curve.eval(t),
                        heading: first.curve.tangent(t),
                    };
                    let moved = UserPose {
                        eye: pose.eye + pose.orientation * Vec3::X,
                        ..pose
                    };
                    let params = PlanParams {
                        seed,
                        ..Default::default()
                    };
                    let r = replan_request(&first, 0, creature, vec![moved], params).unwrap();
                    let next = plan_with(&fx.scene, &prep, &r, None).unwrap();
                    super::anneal::NO_BOUNDS.with(|b| b.set(false));
                    (first, next)
                };
                let (with, without) = (run(true), run(false));
                for (a, b) in [(&with.0, &without.0), (&with.1, &without.1)] {
                    n += 1;
                    let leaves = |p: &Plan| p.waypoints.iter().map(|w| w.leaf).collect::<Vec<_>>();
                    same += usize::from(
                        leaves(a) == leaves(b) && (a.costs.total - b.costs.total).abs() < 1e-4,
                    );
                    exp_with += a.expansions;
                    exp_without += b.expansions;
                }
            }
        }
    }
    println!("bounds: {same} of {n} plans the same; expansions {exp_with} against {exp_without}");
    assert_eq!(
        same, n,
        "{same} of {n} plans the same with and without bounds"
    );
    assert!(
        exp_with < exp_without,
        "{exp_with} expansions with bounds, {exp_without} without"
    );
}

/// A replan whose previous place for one step is no longer allowed (a ball now stands on it)
/// keeps the other steps' places, as the hysteresis asks, and places that step anew clear of
/// the ball, with less search than planning the story from scratch: it resumes the warm chain
/// instead of running the cold plan's chains (which moved every place, and cost as much as a
/// cold plan). Small campuses, 3-step stories, 8 poses on each of 3 seeds.
#[test]
fn a_replan_that_loses_one_place_keeps_the_others() {
    use crate::scene::obstacle::Obstacle;
    use rand::SeedableRng;
    let story = ["sit", "eat", "sit"].map(StoryStep::new).to_vec();
    let (mut cases, mut kept, mut others, mut less_search, mut fresh) = (0, 0, 0, 0, 0);
    for seed in 1..=3u64 {
        let f = crate::testutil::small(seed);
        let scene = &f.scene;
        let prep = Prepared::new(scene);
        let o = scene.octree();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed + 70);
        for pose in f.standing_poses(&mut rng, 8, 0.4) {
            let mut req = PlanRequest::new(pose, story.clone());
            req.params.seed = seed;
            let Ok(first) = plan_with(scene, &prep, &req, None) else {
                continue;
            };
            if first.waypoints.len() != 3 {
                continue;
            }
            let lost = first.waypoints[1].position;
            let mut r = PlanRequest::replan(
                Some(PreviousPlan {
                    plan: &first,
                    first_step: 0,
                }),
                &story,
                0,
                None,
                vec![pose],
                req.params.clone(),
            )
            .unwrap();
            r.obstacles = vec![Obstacle::Sphere {
                center: lost,
                radius: 0.5,
            }];
            // The places kept are measured without the replan's fresh start, which may move
            // the whole story when that beats keeping it by the margin (checked below).
            super::anneal::NO_FRESH_START.with(|n| n.set(true));
            let without = plan_with(scene, &prep, &r, None);
            super::anneal::NO_FRESH_START.with(|n| n.set(false));
            let (Ok(next), Ok(with)) = (without, plan_with(scene, &prep, &r, None)) else {
                continue;
            };
            if with.waypoints != next.waypoints {
                fresh += 1;
                assert!(
                    with.costs.total < next.costs.total,
                    "a fresh start costs {} against {} kept",
                    with.costs.total,
                    next.costs.total
                );
            }
            assert_eq!(next.waypoints.len(), 3, "the replan dropped a step");
            cases += 1;
            let moved = next.waypoints[1].position;
            assert!(
                moved.distance(lost) >= 0.5 + scene.clearance() - 1e-3,
                "step 1 stays at {moved} by the ball at {lost}"
            );
            // The steps whose places the ball leaves free (well clear of its clearance).
            for i in [0, 2] {
                let p = first.waypoints[i].position;
                if p.distance(lost) < 0.5 + scene.clearance() + 2.0 {
                    continue;
                }
                others += 1;
                kept += usize::from(o.locate(next.waypoints[i].position) == o.locate(p));
            }
            less_search += usize::from(next.expansions < first.expansions);
        }
    }
    println!(
        "{cases} replans: {kept} of {others} places clear of the ball kept, {less_search} searched less than their cold plan; {fresh} moved to a cheaper fresh start"
    );
    // Measured: 26 of 27 and 18 of 24; running the cold plan's chains instead, 17 of 27
    // and 6 of 24.
    assert!(cases >= 16, "{cases} of 24 situations planned twice");
    assert!(others >= 20, "only {others} places left clear of the ball");
    assert!(
        kept * 10 >= others * 9,
        "only {kept} of {others} places kept"
    );
    assert!(
        less_search * 3 >= cases * 2,
        "only {less_search} of {cases} replans searched less than their cold plan"
    );
}

/// A replan after the user walked away checks the beam's best fresh story and takes it when it
/// beats the kept places by the hysteresis margin (`Annealer::fresh_start`): a joint move of
/// several places, which the warm chain's one-place moves rarely find. Small campuses, 3-step
/// stories, a cold plan at one standing pose replanned at another 15–60 m away, each replan
/// with and without the check, against a cold plan at the second pose, and again with the
/// creature halfway to the first step; 3 seeds × 60 pose pairs.
#[test]
fn a_replan_takes_a_fresh_story_that_beats_the_kept_one_by_the_margin() {
    use rand::SeedableRng;
    let story = ["sit", "eat", "sleep"].map(StoryStep::new).to_vec();
    let (mut cases, mut taken, mut over_with, mut over_without) = (0, 0, 0, 0);
    let (mut flown, mut flown_taken, mut target_moved) = (0, 0, 0);
    for seed in 1..=3u64 {
        let f = crate::testutil::small(seed);
        let scene = &f.scene;
        let prep = Prepared::new(scene);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed + 90);
        let poses = f.standing_poses(&mut rng, 120, 0.4);
        for pair in poses.chunks(2) {
            let [a, b] = pair else { continue };
            let d = a.eye.distance(b.eye);
            if !(15.0..=60.0).contains(&d) {
                continue;
            }
            let mut req = PlanRequest::new(*a, story.clone());
            req.params.seed = seed;
            let Ok(first) = plan_with(scene, &prep, &req, None) else {
                continue;
            };
            let r = PlanRequest::replan(
                Some(PreviousPlan {
                    plan: &first,
                    first_step: 0,
                }),
                &story,
                0,
                None,
                vec![*b],
                req.params.clone(),
            )
            .unwrap();
            super::anneal::NO_FRESH_START.with(|n| n.set(true));
            let without = plan_with(scene, &prep, &r, None);
            super::anneal::NO_FRESH_START.with(|n| n.set(false));
            let mut cold = PlanRequest::new(*b, story.clone());
            cold.params.seed = seed;
            let (Ok(without), Ok(with), Ok(cold)) = (
                without,
                plan_with(scene, &prep, &r, None),
                plan_with(scene, &prep, &cold, None),
            ) else {
                continue;
            };
            cases += 1;
            if with.waypoints != without.waypoints {
                taken += 1;
                // Taken only when it is cheaper than keeping, by the margin before the
                // hysteresis weighed each kept place again.
                assert!(
                    with.costs.total < without.costs.total,
                    "fresh {} against kept {}",
                    with.costs.total,
                    without.costs.total
                );
            }
            over_with += usize::from(with.costs.total > 1.05 * cold.costs.total);
            over_without += usize::from(without.costs.total > 1.05 * cold.costs.total);
            // The same replan with the creature on its way to the first step, halfway there
            // from the user: the step it flies to is the one a fresh story keeps.
            let target = first.waypoints[0].position;
            let from = (target + b.eye) * 0.5;
            let mut flying = r.clone();
            flying.creature = Some(Creature {
                position: from,
                heading: target - from,
            });
            super::anneal::NO_FRESH_START.with(|n| n.set(true));
            let without = plan_with(scene, &prep, &flying, None);
            super::anneal::NO_FRESH_START.with(|n| n.set(false));
            let (Ok(without), Ok(with)) = (without, plan_with(scene, &prep, &flying, None)) else {
                continue;
            };
            flown += 1;
            if with.waypoints != without.waypoints {
                flown_taken += 1;
                target_moved +=
                    usize::from(with.waypoints[0].position != without.waypoints[0].position);
            }
        }
    }
    println!(
        "{cases} replans: {taken} took a fresh story; over 1.05x a cold plan there: {over_with} with, {over_without} without; flying: {flown} replans, {flown_taken} took a fresh story, {target_moved} of them moved the step flown to"
    );
    // Measured: 105 replans, 8 took a fresh story; 3 over 1.05x a cold plan with the check,
    // 10 without. Flying: 87 replans, 4 took a fresh story and kept the step flown to; with a
    // fresh story free to move that step, 6 took one and 3 of them moved it.
    assert!(cases >= 80, "only {cases} pose pairs planned");
    assert!(flown >= 70, "only {flown} replans with the creature flying");
    assert!(
        flown_taken >= 1,
        "no replan with the creature flying took a fresh story"
    );
    assert_eq!(
        target_moved, 0,
        "{target_moved} of {flown_taken} fresh stories moved the step the creature flies to"
    );
    assert!(taken >= 1, "no replan took a fresh story");
    assert!(
        over_with < over_without,
        "{over_with} replans over 1.05x a cold plan with the check, {over_without} without"
    );
}
