//! What a plan is: placed waypoints, the curve, the path, costs, metrics and timings.

use super::bezier::Bezier;
use super::metrics::{CostBreakdown, CurveMetrics};
use super::request::StoryStep;
use crate::scene::LeafId;
use glam::Vec3;

/// One placed action.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct PlannedWaypoint {
    /// Index of its step in the request's story (after a [`Plan::dropped`] step, waypoint `k`
    /// is no longer step `k`).
    pub step: usize,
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
    /// No candidate the path could reach within `D_max` met the step's compatibility floor, so
    /// the step was placed at about the best compatibility there was, or, where the path reaches
    /// none of those places either, without a floor
    /// ([`BelowFloor::BestAvailable`](super::BelowFloor)).
    pub below_floor: bool,
    /// Where the first viewer must look to see the waypoint: yaw about +Y in degrees, in
    /// (−180, 180] (0 looks along −Z, 90 along −X, as
    /// [`UserPose::looking`](super::UserPose::looking)), from the first viewer's eye to the
    /// waypoint, scene frame. An app cues the user with it when
    /// [`visibility`](Self::visibility) is 0 (no viewer sees the place).
    pub look_yaw_deg: f32,
    /// Pitch above the horizon of the same direction, degrees, in [−90, 90].
    pub look_pitch_deg: f32,
}

/// Yaw and pitch, degrees, that turn a [`UserPose::looking`](super::UserPose::looking) view
/// from `eye` toward `target` (yaw 0 looks along −Z, 90 along −X; pitch up).
pub fn look_toward(eye: Vec3, target: Vec3) -> (f32, f32) {
    let d = target - eye;
    let flat = (d.x * d.x + d.z * d.z).sqrt();
    (
        (-d.x).atan2(-d.z).to_degrees(),
        d.y.atan2(flat).to_degrees(),
    )
}

/// A story step left out because no place reached its compatibility floor
/// ([`BelowFloor::Drop`](super::BelowFloor)).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct DroppedStep {
    /// Index in the request's story.
    pub step: usize,
    /// Action name.
    pub action: String,
    /// The floor it missed.
    pub floor: f32,
    /// The best compatibility within `D_max`.
    pub best: f32,
}

/// Where the time went, milliseconds.
#[derive(Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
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
    /// The story it plans: the request's, less any [`dropped`](Plan::dropped) steps.
    pub story: Vec<StoryStep>,
    /// One per step of `story`.
    pub waypoints: Vec<PlannedWaypoint>,
    /// Steps of the request left out ([`BelowFloor::Drop`](super::BelowFloor)), in order.
    pub dropped: Vec<DroppedStep>,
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
    /// Proposals rejected by a cost bound before all of their path searches ran.
    pub pruned: u32,
    /// Leaves expanded: by the A* searches and by the trees that bound segment costs from
    /// below (`plan::bound`).
    pub expansions: u64,
    /// Regions within D_max of the user that the scene had not loaded (a streaming scene,
    /// [`crate::runtime::stream`]): the plan treated them as solid, unknown space. 0 for a
    /// scene loaded whole.
    pub unknown_nearby: u32,
}
