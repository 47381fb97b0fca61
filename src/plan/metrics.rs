//! What a plan is reported with: its cost terms re-accounted along the chosen path, and
//! properties of the final curve.

use super::anneal::Outcome;
use super::bezier::Bezier;
use super::cost::{CostField, turn_cost};
use super::output::PlannedWaypoint;
use super::pose::UserPose;
use crate::scene::{LeafId, Scene};
use glam::Vec3;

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

pub(super) fn breakdown(
    field: &mut CostField,
    out: &Outcome,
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
