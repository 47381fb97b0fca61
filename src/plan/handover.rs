//! Latency-aware handover (issue 14, item 6). A replan's result arrives a while after its
//! request, and the creature flies on meanwhile. So the replan plans from where the creature
//! *will be* a lead time after the request, on the curve it is flying, and its result is that
//! curve from where the creature was at the request up to the join point, followed by the new
//! plan leaving the join point along the flown curve's tangent there: same position, same
//! tangent direction (G1). An engine that takes the result at any time within the lead finds
//! the creature on the result's first part and resumes at the arc length nearest to it
//! ([`Bezier::nearest_length`]) without a jump.

use super::bezier::Bezier;
use super::metrics::curve_metrics;
use super::output::Plan;
use super::pose::UserPose;
use super::request::Creature;
use crate::scene::Scene;
use glam::Vec3;

/// Where a replan's curve leaves the curve the creature is flying.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Join {
    /// Global parameter on the flown curve where the creature was at the request.
    pub from_t: f32,
    /// Global parameter on the flown curve of the join point (≥ `from_t`).
    pub to_t: f32,
    /// The creature at the join point: its position on the flown curve (metres, scene frame)
    /// and the flown curve's unit tangent there. The replan is planned from it.
    pub creature: Creature,
}

/// The join for a creature at arc length `at_length` (metres) on `flown` that flies on
/// `travel` metres along it before the result is taken (speed × lead time; both clamped to
/// the curve: a creature at its end stays there).
pub fn join(flown: &Bezier, at_length: f32, travel: f32) -> Join {
    let len = flown.length();
    let s0 = at_length.clamp(0.0, len);
    let s1 = (s0 + travel.max(0.0)).min(len);
    let (from_t, to_t) = (flown.t_at_length(s0), flown.t_at_length(s1));
    Join {
        from_t,
        to_t,
        creature: Creature {
            position: flown.eval(to_t),
            heading: direction_at(flown, to_t),
        },
    }
}

/// The unit direction of flight at global parameter `t`: the tangent, or where it vanishes (a
/// corner with zero handles) the chord just behind (or, at the start, just ahead).
pub fn direction_at(c: &Bezier, t: f32) -> Vec3 {
    let d = c.tangent(t).normalize_or_zero();
    if d != Vec3::ZERO {
        return d;
    }
    const H: f32 = 1e-3;
    let back = (c.eval(t) - c.eval(t - H)).normalize_or_zero();
    if back != Vec3::ZERO {
        back
    } else {
        (c.eval(t + H) - c.eval(t)).normalize_or_zero()
    }
}

/// Puts the flown curve from `join.from_t` to `join.to_t` in front of `plan`'s curve (which
/// starts at the join point, planned from `join.creature`), shifts the waypoints' curve
/// parameters by the pieces added and recomputes the curve metrics for `viewer` over the whole
/// curve. The plan's path, costs and timings stay the new plan's.
pub fn splice(plan: &mut Plan, flown: &Bezier, join: &Join, scene: &Scene, viewer: &UserPose) {
    let lead_in = flown.section(join.from_t, join.to_t);
    if lead_in.is_empty() {
        return;
    }
    let shift = lead_in.len() as f32;
    let mut pieces = lead_in;
    pieces.extend_from_slice(plan.curve.pieces());
    plan.curve = Bezier::new(pieces);
    for w in &mut plan.waypoints {
        w.curve_t += shift;
    }
    let stops: Vec<f32> = plan.waypoints.iter().map(|w| w.curve_t).collect();
    plan.metrics = curve_metrics(scene, viewer, &plan.curve, &stops);
}
