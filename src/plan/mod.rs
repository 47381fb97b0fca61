//! The planner (paper section 5): visibility, cost terms, modified A*, simulated annealing and
//! Bézier fitting. Pure functions of (scene, user pose, story, parameters): no threads, no FFI.

pub mod anneal;
pub mod astar;
pub mod bezier;
pub mod cost;
pub mod params;
pub mod pose;
pub mod prepared;
pub mod visibility;

pub use params::{Mode, ParamError, PlanParams, ViewerCombine};
pub use pose::UserPose;
pub use prepared::Prepared;

use crate::scene::{LeafId, Scene};
use anneal::{AnnealError, Annealer, Candidates, Slot};
use astar::Segment;
use bezier::{Bezier, fit_through, simplify};
use cost::{CostField, turn_cost};
use glam::Vec3;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

/// Longest story one plan accepts.
pub const MAX_STORY: usize = 64;
/// Most viewers one plan accepts.
pub const MAX_VIEWERS: usize = 16;

/// Where an action may take place.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum Placement {
    /// On surface leaves (ground, roofs, water): flying creatures perform actions on surfaces.
    Surface,
    /// In any flyable leaf (an action in mid-air).
    Air,
}

/// One story action.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct StoryStep {
    /// Action name, one of the scene's actions.
    pub action: String,
    /// A designer-fixed position (paper 6.3), metres; never moves.
    pub fixed: Option<Vec3>,
    /// Where the annealer may put it.
    pub placement: Placement,
}

impl StoryStep {
    /// A free surface action.
    pub fn new(action: &str) -> Self {
        StoryStep {
            action: action.to_string(),
            fixed: None,
            placement: Placement::Surface,
        }
    }
    /// A fixed action at `p`.
    pub fn fixed(action: &str, p: Vec3) -> Self {
        StoryStep {
            action: action.to_string(),
            fixed: Some(p),
            placement: Placement::Surface,
        }
    }
}

/// The creature's current state (for replans, paper 6.2).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Creature {
    /// Position, metres.
    pub position: Vec3,
    /// Direction of flight (any length; zero for none).
    pub heading: Vec3,
}

/// Everything a plan needs besides the scene.
#[derive(Clone, Debug)]
pub struct PlanRequest {
    /// Viewers; the first is the user the metrics refer to.
    pub viewers: Vec<UserPose>,
    /// The story.
    pub story: Vec<StoryStep>,
    /// Where the creature is now; `None` starts the path at the first waypoint.
    pub creature: Option<Creature>,
    /// Previous waypoint positions per story step, to warm-start from.
    pub warm_start: Vec<Option<Vec3>>,
    /// Weights and settings.
    pub params: PlanParams,
}

impl PlanRequest {
    /// A request for one viewer with default parameters.
    pub fn new(pose: UserPose, story: Vec<StoryStep>) -> Self {
        PlanRequest {
            viewers: vec![pose],
            story,
            creature: None,
            warm_start: Vec::new(),
            params: PlanParams::default(),
        }
    }
}

/// Why no plan came out.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// A parameter is out of range.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// A pose or the request is malformed.
    #[error("invalid request: {0}")]
    Invalid(String),
    /// The story names an action the scene has no compatibility for.
    #[error("story step {step}: unknown action {action:?} (the scene has {known})")]
    UnknownAction {
        /// Step index.
        step: usize,
        /// The name.
        action: String,
        /// The scene's actions, comma-separated.
        known: String,
    },
    /// A fixed position or the creature is not in free space.
    #[error("story step {step} ({action}): position {position} is {why}")]
    BadPosition {
        /// Step index (the creature is reported as step `usize::MAX`).
        step: usize,
        /// Action name.
        action: String,
        /// The position.
        position: Vec3,
        /// What is wrong.
        why: &'static str,
    },
    /// No place for an action within reach.
    #[error("story step {step} ({action}): no candidate place within {d_max} m of the user")]
    NoCandidates {
        /// Step index.
        step: usize,
        /// Action name.
        action: String,
        /// The distance limit used.
        d_max: f32,
    },
    /// No path reaches a waypoint.
    #[error(
        "story step {step} ({action}): no path reaches any place for it from the previous waypoint"
    )]
    Unreachable {
        /// Step index.
        step: usize,
        /// Action name.
        action: String,
    },
    /// The cancel flag was raised.
    #[error("cancelled")]
    Cancelled,
}

/// One placed action.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct PlannedWaypoint {
    /// Action name.
    pub action: String,
    /// Action index in the scene.
    pub action_index: usize,
    /// The leaf.
    pub leaf: LeafId,
    /// Where the action happens (leaf centre), metres.
    pub position: Vec3,
    /// `Z_a(v)` in `[0, 1]`.
    pub compatibility: f32,
    /// `σ_v / V_max` in `[0, 1]` from the first viewer (depth map).
    pub visibility: f32,
    /// Fixed by the designer.
    pub fixed: bool,
    /// Global curve parameter at this waypoint.
    pub curve_t: f32,
}

/// The total cost (eq. 4) and its terms, each already weighted by its λ.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct CostBreakdown {
    /// `λ_way · Σ λ_l C_l`.
    pub compatibility: f32,
    /// `λ_way · Σ λ_vw C_v` over waypoints.
    pub waypoint_visibility: f32,
    /// `λ_path · Σ λ_vp C_v` over the path.
    pub path_visibility: f32,
    /// `λ_path · Σ λ_d C_d`.
    pub distance: f32,
    /// `λ_path · Σ λ_s C_s`.
    pub smoothness: f32,
    /// `λ_path · Σ neck cost` (off by default).
    pub neck: f32,
    /// `λ_way C_way + λ_path C_path` (eq. 4).
    pub total: f32,
}

/// Properties of the final curve.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct CurveMetrics {
    /// Share of arc length (sampled every 0.5 m) inside the first viewer's frustum with an
    /// unoccluded line to the eye (exact ray casts).
    pub visible_fraction: f32,
    /// Arc length, metres.
    pub length: f32,
    /// Largest turn between successive 1 m chords of the curve away from the waypoints
    /// (within 3 m of one the creature stops, so turning there is no flaw), degrees.
    pub max_turn_deg: f32,
    /// Mean distance to the first viewer over the samples, metres.
    pub mean_distance: f32,
    /// Smallest distance to the first viewer, metres.
    pub min_distance: f32,
}

/// Where the time went, milliseconds.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Timings {
    /// Depth maps and candidate sets.
    pub setup_ms: f32,
    /// Annealing including path searches.
    pub anneal_ms: f32,
    /// Curve fitting and checking.
    pub curve_ms: f32,
    /// Curve metrics (exact ray casts).
    pub metrics_ms: f32,
    /// Everything.
    pub total_ms: f32,
}

/// A plan: where each action happens and the curve through them.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// The story it plans.
    pub story: Vec<StoryStep>,
    /// One per story step.
    pub waypoints: Vec<PlannedWaypoint>,
    /// The flight path.
    pub curve: Bezier,
    /// Leaves of the path in order (the A* result).
    pub path: Vec<LeafId>,
    /// Costs.
    pub costs: CostBreakdown,
    /// Curve metrics.
    pub metrics: CurveMetrics,
    /// Time spent.
    pub timings: Timings,
    /// The deadline cut annealing short: best plan so far.
    pub deadline_hit: bool,
    /// Annealing iterations.
    pub iterations: u32,
    /// Proposals rejected by the cost bound without a path search.
    pub pruned: u32,
    /// A* expansions.
    pub expansions: u64,
}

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
    let p = &req.params;
    p.validate()?;
    if req.viewers.is_empty() || req.viewers.len() > MAX_VIEWERS {
        return Err(PlanError::Invalid(format!(
            "{} viewers; 1..={MAX_VIEWERS} required",
            req.viewers.len()
        )));
    }
    for v in &req.viewers {
        v.validate().map_err(PlanError::Invalid)?;
    }
    if req.story.is_empty() || req.story.len() > MAX_STORY {
        return Err(PlanError::Invalid(format!(
            "story of {} steps; 1..={MAX_STORY} required",
            req.story.len()
        )));
    }
    let o = scene.octree();
    let mut slots = Vec::with_capacity(req.story.len());
    for (i, s) in req.story.iter().enumerate() {
        let action = scene
            .action_index(&s.action)
            .ok_or_else(|| PlanError::UnknownAction {
                step: i,
                action: s.action.clone(),
                known: scene.actions().join(", "),
            })?;
        let fixed = match s.fixed {
            None => None,
            Some(pos) => {
                let bad = |why| PlanError::BadPosition {
                    step: i,
                    action: s.action.clone(),
                    position: pos,
                    why,
                };
                let leaf = o.locate(pos).ok_or(bad("outside the scene"))?;
                if o.is_solid(leaf) {
                    return Err(bad("inside geometry"));
                }
                Some(leaf)
            }
        };
        slots.push((action, fixed));
    }
    let start = match req.creature {
        None => None,
        Some(c) => {
            let bad = |why| PlanError::BadPosition {
                step: usize::MAX,
                action: "creature".into(),
                position: c.position,
                why,
            };
            if !c.position.is_finite() || !c.heading.is_finite() {
                return Err(bad("not finite"));
            }
            let leaf = o.locate(c.position).ok_or(bad("outside the scene"))?;
            if o.is_solid(leaf) {
                return Err(bad("inside geometry"));
            }
            let h = c.heading.normalize_or_zero();
            Some((leaf, h))
        }
    };

    let mut field = CostField::new(scene, prepared, p, &req.viewers);
    // Candidate sets: one per placement kind, within D_max of the user.
    let mut kinds: Vec<Placement> = Vec::new();
    let mut slot_list = Vec::with_capacity(slots.len());
    let mut cand_sets = Vec::new();
    for (i, &(action, fixed)) in slots.iter().enumerate() {
        // A walking creature performs every action on a surface.
        let placement = if p.mode == Mode::Surface {
            Placement::Surface
        } else {
            req.story[i].placement
        };
        let idx = match kinds.iter().position(|k| *k == placement) {
            Some(k) => k,
            None => {
                let (list, grid) = match placement {
                    Placement::Surface => (&prepared.surface, &prepared.surface_grid),
                    Placement::Air => (&prepared.air, &prepared.air_grid),
                };
                let centers = match placement {
                    Placement::Surface => &prepared.surface_centers,
                    Placement::Air => &prepared.air_centers,
                };
                cand_sets.push(Candidates::new(&field, list, centers, grid));
                kinds.push(placement);
                kinds.len() - 1
            }
        };
        if fixed.is_none() && cand_sets[idx].all.is_empty() {
            return Err(PlanError::NoCandidates {
                step: i,
                action: req.story[i].action.clone(),
                d_max: p.d_max,
            });
        }
        slot_list.push(Slot {
            action,
            fixed,
            candidates: idx,
        });
    }
    let warm: Vec<Option<LeafId>> = (0..slots.len())
        .map(|i| {
            req.warm_start
                .get(i)
                .copied()
                .flatten()
                .and_then(|w| o.locate(w))
                .filter(|&l| o.is_flyable(l) || prepared::is_landing(scene, l))
        })
        .collect();
    let t_setup = t_start.elapsed();

    let deadline = p
        .deadline_ms
        .map(|d| t_start + Duration::from_secs_f32(d / 1e3));
    let mut ann = Annealer::new(&mut field, start, slot_list, cand_sets, p.seed);
    let outcome = ann.run(&warm, cancel, deadline).map_err(|e| match e {
        AnnealError::Cancelled => PlanError::Cancelled,
        AnnealError::Unreachable { slot } => PlanError::Unreachable {
            step: slot,
            action: req.story[slot].action.clone(),
        },
    })?;
    let expansions = ann.expansions();
    drop(ann);
    let t_anneal = t_start.elapsed();

    // Path polyline: the creature's exact position, then leaf centres; waypoints are keys.
    let mut points: Vec<Vec3> = Vec::new();
    let mut path: Vec<LeafId> = Vec::new();
    let mut must: Vec<usize> = Vec::new();
    let mut is_wp: Vec<bool> = Vec::new();
    if let Some(c) = req.creature {
        points.push(c.position);
        path.push(start.expect("creature has a leaf").0);
        must.push(0);
        is_wp.push(false);
    }
    for (k, &leaf) in outcome.leaves.iter().enumerate() {
        // With a creature, segment k ends at waypoint k; without, waypoint 0 starts the path.
        let si = if req.creature.is_some() {
            Some(k)
        } else {
            k.checked_sub(1)
        };
        let seg: Option<&Segment> = si.map(|s| &outcome.segments[s]);
        if let Some(seg) = seg {
            for &l in &seg.leaves[1..] {
                points.push(o.leaf_center(l));
                path.push(l);
            }
        } else {
            points.push(o.leaf_center(leaf));
            path.push(leaf);
        }
        must.push(points.len() - 1);
        is_wp.push(true);
    }
    let heading = start.map_or(Vec3::ZERO, |s| s.1);
    let (curve, keys) = build_curve(scene, &points, &path, &must, heading);
    let t_curve = t_start.elapsed();

    let mut waypoints = Vec::with_capacity(outcome.leaves.len());
    let mut wp_keys = must
        .iter()
        .zip(&is_wp)
        .filter(|(_, w)| **w)
        .map(|(m, _)| *m);
    for (k, &leaf) in outcome.leaves.iter().enumerate() {
        let pi = wp_keys.next().expect("one key per waypoint");
        let t = keys
            .iter()
            .position(|&x| x == pi)
            .expect("waypoints are keys") as f32;
        let action = slots[k].0;
        waypoints.push(PlannedWaypoint {
            action: scene.actions()[action].clone(),
            action_index: action,
            leaf,
            position: o.leaf_center(leaf),
            compatibility: scene.compatibility(leaf, action),
            visibility: 1.0 - field.vis.cost(scene, leaf),
            fixed: slots[k].1.is_some(),
            curve_t: t,
        });
    }
    let costs = breakdown(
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
        curve,
        path,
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
    })
}

/// The request for a replan after the user moved (paper 6.2): the creature continues from
/// `creature`, the first `done` actions of `previous` are dropped, and the rest warm-start from
/// their old places. Plan it with [`plan_with`].
pub fn replan_request(
    previous: &Plan,
    done: usize,
    creature: Creature,
    viewers: Vec<UserPose>,
    params: PlanParams,
) -> Result<PlanRequest, PlanError> {
    let done = done.min(previous.story.len());
    if done == previous.story.len() {
        return Err(PlanError::Invalid(
            "every action of the story is done".into(),
        ));
    }
    Ok(PlanRequest {
        viewers,
        story: previous.story[done..].to_vec(),
        creature: Some(creature),
        warm_start: previous.waypoints[done..]
            .iter()
            .map(|w| Some(w.position))
            .collect(),
        params,
    })
}

/// Arc-length spacing of the curve check samples, metres.
const CHECK_STEP: f32 = 0.25;

/// Fits the curve through the path and refines it until no sample enters a solid leaf or a
/// leaf too close to geometry (except near the start and the waypoints, where the creature
/// lands). Returns the curve and the polyline index of each curve key.
fn build_curve(
    scene: &Scene,
    points: &[Vec3],
    path: &[LeafId],
    must: &[usize],
    heading: Vec3,
) -> (Bezier, Vec<usize>) {
    let o = scene.octree();
    let tol = o.min_voxel();
    let mut keys: Vec<usize> = Vec::new();
    for w in must.windows(2) {
        let mut k = Vec::new();
        simplify(points, w[0], w[1], tol, &mut k);
        if !keys.is_empty() {
            k.remove(0);
        }
        keys.extend(k);
    }
    if keys.is_empty() {
        keys.push(0);
    }
    let allowed: Vec<LeafId> = must.iter().map(|&m| path[m]).collect();
    let mut scale = vec![1.0f32; keys.len()];
    for _round in 0..64 {
        let pts: Vec<Vec3> = keys.iter().map(|&k| points[k]).collect();
        let curve = fit_through(&pts, heading, &scale);
        let bad = bad_pieces(scene, &curve, &allowed);
        if bad.is_empty() {
            return (curve, keys);
        }
        for &i in bad.iter().rev() {
            let (a, b) = (keys[i], keys[i + 1]);
            if b > a + 1 {
                keys.insert(i + 1, (a + b) / 2);
                scale.insert(i + 1, 1.0);
            } else {
                scale[i] *= 0.5;
                scale[i + 1] *= 0.5;
                if scale[i] < 0.05 {
                    scale[i] = 0.0;
                }
                if scale[i + 1] < 0.05 {
                    scale[i + 1] = 0.0;
                }
            }
        }
    }
    // Still not clean: straight pieces through every leaf centre of the path. A segment
    // between the centres of two face-adjacent leaves stays inside the two of them.
    let keys: Vec<usize> = (0..points.len()).collect();
    let zero = vec![0.0; keys.len()];
    (fit_through(points, heading, &zero), keys)
}

/// Pieces of `curve` with a sample in a solid leaf, or in a non-flyable leaf other than the
/// `allowed` endpoint leaves and their neighbours.
fn bad_pieces(scene: &Scene, curve: &Bezier, allowed: &[LeafId]) -> Vec<usize> {
    let o = scene.octree();
    let mut bad = Vec::new();
    for (i, piece) in curve.pieces().iter().enumerate() {
        let len =
            piece[0].distance(piece[1]) + piece[1].distance(piece[2]) + piece[2].distance(piece[3]);
        let n = ((len / CHECK_STEP).ceil() as usize).clamp(2, 100_000);
        let ok = (0..=n).all(|k| {
            let p = bezier::de_casteljau(piece, k as f32 / n as f32);
            let Some(l) = o.locate(p) else { return false };
            if o.is_solid(l) {
                return false;
            }
            o.is_flyable(l)
                || allowed.contains(&l)
                || o.neighbours(l).iter().any(|n| allowed.contains(n))
        });
        if !ok {
            bad.push(i);
        }
    }
    bad
}

fn breakdown(
    field: &mut CostField,
    out: &anneal::Outcome,
    wps: &[PlannedWaypoint],
    heading: Vec3,
    start: Option<LeafId>,
) -> CostBreakdown {
    let p = field.params.clone();
    let o = field.scene.octree();
    let cell = o.min_voxel();
    let mut b = CostBreakdown::default();
    for w in wps {
        b.compatibility += p.lambda_way * p.lambda_l * field.compat_cost(w.leaf, w.action_index);
        b.waypoint_visibility += p.lambda_way * p.lambda_vw * field.vis.cost(field.scene, w.leaf);
    }
    let traditional = field.traditional();
    for (si, seg) in out.segments.iter().enumerate() {
        for k in 1..seg.leaves.len() {
            let (u, v) = (seg.leaves[k - 1], seg.leaves[k]);
            let (uc, vc) = (o.leaf_center(u), o.leaf_center(v));
            let len = uc.distance(vc) / cell;
            if traditional {
                continue;
            }
            b.path_visibility += p.lambda_path * len * p.lambda_vp * field.vis.cost(field.scene, v);
            b.distance += p.lambda_path * len * p.lambda_d * field.distance_cost(vc);
            b.neck += p.lambda_path * len * p.neck_weight * field.neck_cost(vc);
            let from = if k >= 2 {
                Some(o.leaf_center(seg.leaves[k - 2]))
            } else if si == 0 && start == Some(u) {
                (heading != Vec3::ZERO).then(|| uc - heading)
            } else {
                None
            };
            if let Some(a) = from {
                b.smoothness += p.lambda_path * len * p.lambda_s * turn_cost(a, uc, vc);
            }
        }
    }
    b.total = p.lambda_way * out.way_cost + p.lambda_path * out.path_cost;
    b
}

/// Samples the curve every 0.5 m for visibility and distance, every 1 m for turns;
/// `stops` are the waypoints' curve parameters.
pub fn curve_metrics(
    scene: &Scene,
    user: &UserPose,
    curve: &Bezier,
    stops: &[f32],
) -> CurveMetrics {
    let len = curve.length();
    let f = user.frustum();
    let n = ((len / 0.5).ceil() as usize).max(1);
    let (mut seen, mut dsum, mut dmin) = (0usize, 0.0f32, f32::INFINITY);
    for k in 0..=n {
        let q = curve.point_at_length(len * k as f32 / n as f32);
        if f.contains(q) && !scene.segment_occluded_exact(user.eye, q) {
            seen += 1;
        }
        let d = user.eye.distance(q);
        dsum += d;
        dmin = dmin.min(d);
    }
    let m = (len.floor() as usize).max(1);
    let pts: Vec<Vec3> = (0..=m)
        .map(|k| curve.point_at_length(len * k as f32 / m as f32))
        .collect();
    // Turns within 3 m of a waypoint do not count: the creature stops there to act.
    let stops: Vec<f32> = stops.iter().map(|&t| curve.length_at(t)).collect();
    let mut max_turn = 0.0f32;
    for (k, w) in pts.windows(3).enumerate() {
        let at = len * (k + 1) as f32 / m as f32;
        if stops.iter().any(|&s| (s - at).abs() < 3.0) {
            continue;
        }
        let (a, b) = (
            (w[1] - w[0]).normalize_or_zero(),
            (w[2] - w[1]).normalize_or_zero(),
        );
        if a != Vec3::ZERO && b != Vec3::ZERO {
            max_turn = max_turn.max(a.dot(b).clamp(-1.0, 1.0).acos().to_degrees());
        }
    }
    CurveMetrics {
        visible_fraction: seen as f32 / (n + 1) as f32,
        length: len,
        max_turn_deg: max_turn,
        mean_distance: dsum / (n + 1) as f32,
        min_distance: if dmin.is_finite() { dmin } else { 0.0 },
    }
}

#[cfg(all(test, feature = "bake"))]
mod tests;
