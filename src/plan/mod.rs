//! The planner (paper section 5): visibility, cost terms, modified A*, simulated annealing and
//! Bézier fitting. Pure functions of (scene, user pose, story, parameters): no threads, no FFI.
//!
//! [`plan_with`] runs the steps in order: `setup` (check and resolve the request, candidate
//! places, warm-start leaves), [`anneal`] (waypoints and A* segments), `curve` (the Bézier
//! through the path) and [`metrics`] (cost breakdown and curve properties). [`request`] holds
//! what a plan is asked for, [`output`] what it gives, [`replan`] the request for a replan
//! (the one construction the replan service and the tools share), [`handover`] the join of a
//! replan onto the curve the creature is flying.

pub mod anneal;
pub mod astar;
pub mod bezier;
pub mod blocked;
pub mod bound;
pub mod cost;
mod curve;
pub mod handover;
pub mod metrics;
pub mod output;
pub mod params;
pub mod pose;
pub mod prepared;
pub mod replan;
pub mod request;
mod scratch;
mod setup;
pub mod visibility;

pub use metrics::{CostBreakdown, CurveMetrics, curve_metrics};
pub use output::{DroppedStep, Plan, PlannedWaypoint, Timings, look_toward};
pub use params::{BelowFloor, Mode, ParamError, PlanParams, ViewerCombine};
pub use pose::UserPose;
pub use prepared::Prepared;
pub use replan::{PreviousPlan, replan_request};
pub use request::{Creature, MAX_STORY, MAX_VIEWERS, Placement, PlanError, PlanRequest, StoryStep};
pub use setup::BEST_AVAILABLE_MARGIN;

use crate::scene::{LeafId, Scene};
use anneal::{AnnealError, Annealer, Candidates, Outcome, Slot};
use blocked::Blocked;
use cost::CostField;
use curve::Polyline;
use glam::Vec3;
use setup::ResolvedStep;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

fn ms(d: Duration) -> f32 {
    d.as_secs_f32() * 1e3
}

/// Plans a story (paper section 5). `cancel` is checked between annealing iterations.
/// Scans the scene for candidates first; callers that plan repeatedly use [`plan_with`].
pub fn plan(
    scene: &Scene,
    req: &PlanRequest,
    cancel: Option<&AtomicBool>,
) -> Result<Plan, PlanError> {
    plan_with(scene, &Prepared::new(scene), req, cancel)
}

/// [`plan`] with per-scene data prepared once ([`Prepared::new`]).
pub fn plan_with(
    scene: &Scene,
    prepared: &Prepared,
    req: &PlanRequest,
    cancel: Option<&AtomicBool>,
) -> Result<Plan, PlanError> {
    let t_start = Instant::now();
    setup::validate(req)?;
    let steps = setup::resolve_story(scene, req)?;
    let start = setup::creature_start(scene, req.creature)?;
    // Before the cost field (its depth maps are the expensive part of setup).
    let best = setup::best_within_reach(scene, prepared, req, &steps);
    if let Some(Reduced {
        request: kept,
        dropped,
        index,
    }) = floor_policy(scene, &steps, req, &best)?
    {
        // Plan the story without the dropped steps, then say which were dropped; waypoint
        // steps are renumbered into the request's story.
        let mut plan = plan_with(scene, prepared, &kept, cancel)?;
        for w in &mut plan.waypoints {
            w.step = index[w.step];
        }
        plan.dropped = dropped;
        return Ok(plan);
    }
    // The cost field sees the widened view; the curve's metrics below the user's own.
    let viewers: Vec<UserPose> = req
        .viewers
        .iter()
        .map(|v| v.widened(req.params.view_margin_deg))
        .collect();
    let mut field = CostField::new(scene, prepared, &req.params, &viewers);
    field.blocked = Blocked::new(scene, &req.obstacles, scene.clearance());
    let (slots, candidates, below_floor) =
        setup::candidate_slots(&mut field, prepared, req, &steps, &best)?;
    let warm = setup::warm_leaves(scene, req);
    let t_setup = t_start.elapsed();

    let deadline = req
        .params
        .deadline_ms
        .map(|d| t_start + Duration::from_secs_f32(d / 1e3));
    let (outcome, expansions) = match anneal_steps(
        &mut field, req, start, slots, candidates, &warm, cancel, deadline,
    ) {
        // Places at the floor (or, below it, the best places) exist but the path reaches none
        // of them: the floor is out of reach after all, so the policy decides (best
        // available: plan the step without a floor, flagged).
        Err(PlanError::Unreachable { step, .. })
            if setup::floor_reached(req, &best, step).is_some()
                && req.params.below_floor == BelowFloor::BestAvailable =>
        {
            let mut r = req.clone();
            r.story[step].min_compatibility = Some(0.0);
            let mut plan = plan_with(scene, prepared, &r, cancel)?;
            plan.story = req.story.clone();
            let z = setup::floor_of(req, step);
            for w in plan.waypoints.iter_mut().filter(|w| w.step == step) {
                w.below_floor = w.compatibility < z;
            }
            return Ok(plan);
        }
        other => other?,
    };
    let t_anneal = t_start.elapsed();

    let line = Polyline::new(scene.octree(), req.creature, start.map(|s| s.0), &outcome);
    let heading = start.map_or(Vec3::ZERO, |s| s.1);
    let (curve, keys) = curve::build_curve(
        scene,
        &field.blocked,
        &line.points,
        &line.path,
        &line.must,
        heading,
    );
    let t_curve = t_start.elapsed();

    let mut waypoints = place_waypoints(&mut field, &steps, &outcome, &line.waypoint_params(&keys));
    for (w, b) in waypoints.iter_mut().zip(below_floor) {
        w.below_floor = b;
    }
    let costs = metrics::breakdown(
        &mut field,
        &outcome,
        &waypoints,
        heading,
        start.map(|s| s.0),
    );
    let stops: Vec<f32> = waypoints.iter().map(|w| w.curve_t).collect();
    let metrics = curve_metrics(scene, &req.viewers[0], &curve, &stops);
    let t_end = t_start.elapsed();
    Ok(Plan {
        story: req.story.clone(),
        waypoints,
        dropped: Vec::new(),
        curve,
        path: line.path,
        costs,
        metrics,
        timings: Timings {
            setup_ms: ms(t_setup),
            anneal_ms: ms(t_anneal - t_setup),
            curve_ms: ms(t_curve - t_anneal),
            metrics_ms: ms(t_end - t_curve),
            total_ms: ms(t_end),
        },
        deadline_hit: outcome.deadline_hit,
        iterations: outcome.iterations,
        pruned: outcome.pruned,
        expansions,
        unknown_nearby: unknown_nearby(scene, req),
    })
}

/// Leaves standing for unloaded regions ([`Scene::unknown_leaves`]) whose box comes within
/// D_max of the first viewer's eye.
fn unknown_nearby(scene: &Scene, req: &PlanRequest) -> u32 {
    let Some(eye) = req.viewers.first().map(|v| v.eye) else {
        return 0;
    };
    let d2 = req.params.d_max * req.params.d_max;
    let o = scene.octree();
    scene
        .unknown_leaves()
        .iter()
        .filter(|&&id| {
            let (lo, hi) = o.leaf_bounds(id);
            crate::scene::point_box_dist2(eye, lo, hi) <= d2
        })
        .count() as u32
}

/// A request with its dropped steps taken out.
struct Reduced {
    /// The request without them.
    request: PlanRequest,
    /// What was dropped.
    dropped: Vec<DroppedStep>,
    /// For each step of `request`, its index in the original story.
    index: Vec<usize>,
}

/// What the floor policy asks for steps whose floor no candidate reaches: an error
/// ([`BelowFloor::Fail`]), the request without them ([`BelowFloor::Drop`]), or nothing to
/// change (`None`: best available, flagged on the waypoints).
fn floor_policy(
    scene: &Scene,
    steps: &[setup::ResolvedStep],
    req: &PlanRequest,
    best: &[Option<f32>],
) -> Result<Option<Reduced>, PlanError> {
    // The scene's spelling of an action (the request's may differ in case).
    let name = |i: usize| scene.actions()[steps[i].action].clone();
    let missed: Vec<(usize, f32, f32)> = best
        .iter()
        .enumerate()
        .filter_map(|(i, b)| {
            let z = setup::floor_of(req, i);
            b.filter(|&b| b < z).map(|b| (i, z, b))
        })
        .collect();
    let Some(&(step, floor, b)) = missed.first() else {
        return Ok(None);
    };
    let fail = || PlanError::NoCompatiblePlace {
        step,
        action: name(step),
        floor,
        best: b,
        d_max: req.params.d_max,
    };
    match req.params.below_floor {
        BelowFloor::BestAvailable => Ok(None),
        BelowFloor::Fail => Err(fail()),
        BelowFloor::Drop if missed.len() == req.story.len() => Err(fail()),
        BelowFloor::Drop => {
            let index: Vec<usize> = (0..req.story.len())
                .filter(|i| !missed.iter().any(|m| m.0 == *i))
                .collect();
            let mut kept = req.clone();
            kept.story = index.iter().map(|&i| req.story[i].clone()).collect();
            kept.warm_start = index
                .iter()
                .map(|&i| req.warm_start.get(i).copied().flatten())
                .collect();
            let dropped = missed
                .iter()
                .map(|&(step, floor, best)| DroppedStep {
                    step,
                    action: name(step),
                    floor,
                    best,
                })
                .collect();
            Ok(Some(Reduced {
                request: kept,
                dropped,
                index,
            }))
        }
    }
}

/// Anneals the waypoints (with their A* segments); returns the outcome and the expansions
/// (searches and bounding trees).
#[allow(clippy::too_many_arguments)]
fn anneal_steps(
    field: &mut CostField,
    req: &PlanRequest,
    start: Option<(LeafId, Vec3)>,
    slots: Vec<Slot>,
    candidates: Vec<Candidates>,
    warm: &[Option<LeafId>],
    cancel: Option<&AtomicBool>,
    deadline: Option<Instant>,
) -> Result<(Outcome, u64), PlanError> {
    let mut ann = Annealer::new(field, start, slots, candidates, req.params.seed);
    ann.previous_place = req.previous_place;
    let outcome = ann.run(warm, cancel, deadline).map_err(|e| match e {
        AnnealError::Cancelled => PlanError::Cancelled,
        AnnealError::Unreachable { slot } => PlanError::Unreachable {
            step: slot,
            action: req.story[slot].action.clone(),
        },
    })?;
    Ok((outcome, ann.expansions()))
}

/// The placed waypoints of the outcome; `curve_t` is each one's curve parameter.
fn place_waypoints(
    field: &mut CostField,
    steps: &[ResolvedStep],
    outcome: &Outcome,
    curve_t: &[f32],
) -> Vec<PlannedWaypoint> {
    let scene = field.scene;
    let o = scene.octree();
    outcome
        .leaves
        .iter()
        .zip(steps)
        .zip(curve_t)
        .enumerate()
        .map(|(i, ((&leaf, step), &t))| {
            let look = output::look_toward(field.viewers[0].eye, o.leaf_center(leaf));
            PlannedWaypoint {
                step: i,
                action: scene.actions()[step.action].clone(),
                action_index: step.action,
                leaf,
                position: o.leaf_center(leaf),
                compatibility: scene.compatibility(leaf, step.action),
                visibility: 1.0 - field.vis.cost(scene, leaf),
                fixed: step.fixed.is_some(),
                curve_t: t,
                below_floor: false,
                look_yaw_deg: look.0,
                look_pitch_deg: look.1,
            }
        })
        .collect()
}

#[cfg(all(test, feature = "bake"))]
mod tests;
