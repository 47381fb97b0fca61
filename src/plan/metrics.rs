//! What a plan is reported with: its cost terms re-accounted along the chosen path, and
//! properties of the final curve.

use super::anneal::Outcome;
use super::bezier::Bezier;
use super::cost::CostField;
use super::output::PlannedWaypoint;
use super::pose::UserPose;
use crate::scene::{LeafId, Scene};
use glam::Vec3;

/// The total cost (eq. 4) and its terms, each already weighted by its λ.
#[derive(Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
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
#[derive(Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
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

/// The cost breakdown of a plan: the waypoint terms of `wps`, and the path terms of every
/// segment of `out` ([`segment_terms`]; the creature's `heading` applies to the segment that
/// leaves its leaf `start`). `total` is the annealer's objective.
pub(super) fn breakdown(
    field: &mut CostField,
    out: &Outcome,
    wps: &[PlannedWaypoint],
    heading: Vec3,
    start: Option<LeafId>,
) -> CostBreakdown {
    let p = field.params.clone();
    let mut b = CostBreakdown::default();
    for w in wps {
        b.compatibility += p.lambda_way * p.lambda_l * field.compat_cost(w.leaf, w.action_index);
        b.waypoint_visibility += p.lambda_way * p.lambda_vw * field.vis.cost(field.scene, w.leaf);
    }
    if !field.traditional() {
        for (si, seg) in out.segments.iter().enumerate() {
            let h = if si == 0 && start == seg.leaves.first().copied() {
                heading
            } else {
                Vec3::ZERO
            };
            add_segment_terms(field, &seg.leaves, h, &mut b);
        }
    }
    b.total = p.lambda_way * out.way_cost + p.lambda_path * out.path_cost;
    b
}

/// The path terms of one segment (`leaves` from start to goal; `heading` the creature's at the
/// start, zero for none, as the search had it), each weighted by `λ_path` and its λ. Each step
/// is the search's own [`CostField::step`], split into its terms, so for a segment the user-aware
/// search found they add up to `λ_path` times its cost. (A segment between two fixed waypoints
/// is searched length-only; its terms here still price the user-aware costs of that path, and
/// only `total` counts what the planner minimised.)
pub fn segment_terms(field: &mut CostField, leaves: &[LeafId], heading: Vec3) -> CostBreakdown {
    let mut b = CostBreakdown::default();
    add_segment_terms(field, leaves, heading, &mut b);
    b.total = b.path_visibility + b.distance + b.neck + b.smoothness;
    b
}

/// Adds [`segment_terms`] to `b` step by step (the order of the sums is the plan's).
fn add_segment_terms(
    field: &mut CostField,
    leaves: &[LeafId],
    heading: Vec3,
    b: &mut CostBreakdown,
) {
    let p = field.params;
    for k in 1..leaves.len() {
        let (u, v) = (leaves[k - 1], leaves[k]);
        let from = if k >= 2 {
            field.centers[leaves[k - 2] as usize]
        } else {
            field.centers[u as usize] - heading
        };
        let step = field.step(from, u, v, false);
        let c = field.node_costs(v);
        let w = p.lambda_path * step.len;
        b.path_visibility += w * p.lambda_vp * c.visibility;
        b.distance += w * p.lambda_d * c.distance;
        b.neck += w * p.neck_weight * c.neck;
        b.smoothness += w * p.lambda_s * step.turn;
    }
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
