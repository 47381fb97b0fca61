//! `#[repr(C)]` types of the C ABI. Fixed-width fields only; no `bool`, no glam types.

use super::result::DpResult;
use std::ffi::{c_char, c_void};

/// Status of every fallible call. `DP_STATUS_OK` is 0; everything else is an error whose text
/// `dp_last_error_message` gives on the same thread.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DpStatus {
    /// Success.
    Ok = 0,
    /// A required pointer argument was NULL.
    ErrNullArgument = 1,
    /// An argument is out of range: NaN/infinite numbers, unknown enum values, bad sizes.
    ErrInvalidArgument = 2,
    /// An output buffer is too small; the count out-parameter holds the size needed.
    ErrBufferTooSmall = 3,
    /// A file could not be read or written.
    ErrIo = 4,
    /// Scene or mesh data is corrupt, truncated or malformed.
    ErrCorruptData = 5,
    /// Scene data of a format version this build does not read.
    ErrUnsupportedVersion = 6,
    /// An input exceeds a documented limit.
    ErrLimit = 7,
    /// A ticket that this planner never issued, or whose result is no longer kept.
    ErrUnknownTicket = 8,
    /// The request is not finished yet.
    ErrNotReady = 9,
    /// The plan was cancelled or superseded by a newer request.
    ErrCancelled = 10,
    /// No path reaches a story action's place.
    ErrUnreachable = 11,
    /// No place for a story action within reach.
    ErrNoCandidates = 12,
    /// A panic was caught inside the library; the library stays usable.
    ErrPanic = 13,
    /// Anything else (e.g. the OS refused a thread).
    ErrInternal = 14,
    /// A component the call needs is missing or incompatible: the ONNX Runtime library (not
    /// found, not ONNX Runtime, or too old). The scene's semantic prior still works.
    ErrUnavailable = 15,
    /// The scene holds no such data: a scene without a geo frame (`dp_scene_geo_frame`).
    ErrNotFound = 16,
}

/// State of a replan request (`uint32_t`).
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DpJobState {
    /// Queued.
    Pending = 0,
    /// Being planned on the planner's worker thread.
    Running = 1,
    /// A result is ready: `dp_planner_take_result`.
    Done = 2,
    /// Failed: `dp_planner_take_result` returns the error and its message.
    Failed = 3,
    /// Cancelled or superseded by a newer request.
    Cancelled = 4,
}

/// Movement modes (`uint32_t`).
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DpMode {
    /// 3-D flight with the modified A* (paper eq. 11).
    Flying = 0,
    /// 2.5-D along surfaces.
    Surface = 1,
    /// Plain shortest paths (the paper's baseline).
    Traditional = 2,
}

/// What the planner does with an action that has no place within D_max reaching the
/// compatibility floor (`DpPlannerParams::below_floor`, `uint32_t`).
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DpBelowFloor {
    /// Place it among the places within 0.05 of the best compatibility within D_max (where
    /// the path reaches none of them: without a floor); its waypoint carries
    /// `DP_WAYPOINT_BELOW_FLOOR`.
    BestAvailable = 0,
    /// Leave it out; `dp_result_dropped_steps` lists it, `DP_RESULT_STEPS_DROPPED` is set.
    Drop = 1,
    /// Fail the plan with `DP_STATUS_ERR_NO_CANDIDATES` naming the action.
    Fail = 2,
}

/// A point or direction, metres, scene frame (right-handed, +Y up).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DpVec3 {
    /// x, metres.
    pub x: f32,
    /// y (up), metres.
    pub y: f32,
    /// z, metres.
    pub z: f32,
}

/// A point in double precision, metres, scene frame (right-handed, +Y up; for a geo-registered
/// scene x east, y up, z south). Double, because a float's 24 bits lose centimetres a few
/// kilometres from the origin.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DpVec3d {
    /// x (east), metres.
    pub x: f64,
    /// y (up), metres.
    pub y: f64,
    /// z (south), metres.
    pub z: f64,
}

/// A WGS84 position: the origin of a scene's geo frame (the point at scene (0, 0, 0)), or any
/// point converted with `dp_scene_scene_to_geo`. The scene frame around the origin is x east,
/// y up, z south on the plane tangent to the ellipsoid there; heights are ellipsoidal (GPS,
/// ARCore), not above sea level.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DpGeoFrame {
    /// Latitude, degrees north, in [−90, 90].
    pub lat_deg: f64,
    /// Longitude, degrees east, in [−180, 180].
    pub lon_deg: f64,
    /// Height above the WGS84 ellipsoid, metres (within ±100 km for an origin).
    pub height_m: f64,
}

/// A unit quaternion (x, y, z, w), scene frame.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DpQuat {
    /// x.
    pub x: f32,
    /// y.
    pub y: f32,
    /// z.
    pub z: f32,
    /// w.
    pub w: f32,
}

/// The user's head: the camera looks along its local −Z with +Y up (glTF convention).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DpPose {
    /// Eye position, metres.
    pub eye: DpVec3,
    /// Head orientation, unit quaternion.
    pub orientation: DpQuat,
    /// Vertical field of view, degrees (HoloLens 2: 29).
    pub vfov_deg: f32,
    /// Width / height of the view (HoloLens 2: 1.52).
    pub aspect: f32,
    /// Near plane, metres (> 0).
    pub near_m: f32,
    /// Far plane, metres (> near).
    pub far_m: f32,
}

/// Counts describing a scene. Set `struct_size` to `sizeof(DpSceneInfo)` before the call.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DpSceneInfo {
    /// `sizeof(DpSceneInfo)`, set by the caller.
    pub struct_size: u32,
    /// All leaves.
    pub leaf_count: u32,
    /// Leaves holding geometry.
    pub solid_count: u32,
    /// Free leaves resting on geometry.
    pub surface_count: u32,
    /// Free leaves the creature may occupy.
    pub flyable_count: u32,
    /// Triangles kept for occlusion.
    pub triangle_count: u32,
    /// Actions with compatibility values.
    pub action_count: u32,
    /// Semantic labels.
    pub label_count: u32,
    /// Finest voxel edge, metres.
    pub min_voxel_m: f32,
    /// Creature clearance radius, metres.
    pub clearance_m: f32,
    /// Root cube min corner, metres.
    pub bounds_min: DpVec3,
    /// Root cube max corner, metres.
    pub bounds_max: DpVec3,
    /// Bytes held in memory.
    pub bytes_in_memory: u64,
}

/// Bake parameters. Fill with `dp_bake_params_default`, then change fields.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DpBakeParams {
    /// `sizeof(DpBakeParams)`.
    pub struct_size: u32,
    /// Finest voxel edge, metres (> 0).
    pub min_voxel_m: f32,
    /// Largest free leaf edge below the ceiling, metres (≥ min_voxel_m).
    pub max_leaf_m: f32,
    /// Creature clearance radius, metres (≥ 0).
    pub clearance_m: f32,
    /// Height above the highest geometry up to which `max_leaf_m` applies, metres.
    pub ceiling_m: f32,
}

/// Engine geometry to bake: triangles with a label per triangle, in the scene frame.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct DpBakeMesh {
    /// `sizeof(DpBakeMesh)`.
    pub struct_size: u32,
    /// Vertex positions, 3 floats each, metres.
    pub positions: *const f32,
    /// Number of vertices.
    pub vertex_count: u32,
    /// Triangle vertex indices, 3 per triangle.
    pub indices: *const u32,
    /// Number of triangles.
    pub triangle_count: u32,
    /// Label per triangle: an index into `label_names`.
    pub triangle_labels: *const u32,
    /// Label names (UTF-8, NUL-terminated); built-in ones are ground, grass, water, tree,
    /// building, road, rock; others are added.
    pub label_names: *const *const c_char,
    /// Number of label names.
    pub label_count: u32,
}

/// Planner parameters (`dp_planner_params_default` gives the paper's, and the compatibility
/// floor 0.5, which is beyond the paper).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DpPlannerParams {
    /// `sizeof(DpPlannerParams)`.
    pub struct_size: u32,
    /// λ_way (eq. 4), default 50.
    pub lambda_way: f32,
    /// λ_path (eq. 4), default 1.
    pub lambda_path: f32,
    /// λ_l (eq. 5), default 0.9.
    pub lambda_l: f32,
    /// λ_vw (eq. 5), default 0.1.
    pub lambda_vw: f32,
    /// λ_vp (eq. 6), default 0.7.
    pub lambda_vp: f32,
    /// λ_d (eq. 6), default 0.2.
    pub lambda_d: f32,
    /// λ_s (eq. 6), default 0.1.
    pub lambda_s: f32,
    /// λ_g (eq. 11), default 0.8.
    pub lambda_g: f32,
    /// λ_h (eq. 11), default 0.2.
    pub lambda_h: f32,
    /// D_max, metres (eq. 9), default 250.
    pub d_max_m: f32,
    /// Annealing convergence share, default 0.03.
    pub convergence: f32,
    /// Movement mode, a `DpMode` value.
    pub mode: u32,
    /// Annealing seed.
    pub seed: u64,
    /// Deadline per request, milliseconds, counted from `dp_planner_request_replan` (time the
    /// request waited for the planner's per-scene setup or for the plan before it counts);
    /// on expiry the best plan so far, flagged. At least one of the search's starts is priced
    /// (its full path searches), so a plan may end a little after it. 0 = none.
    pub deadline_ms: f32,
    /// Comfortable distance band near edge, metres; near = far = 0 turns it off.
    pub comfort_near_m: f32,
    /// Comfortable distance band far edge, metres.
    pub comfort_far_m: f32,
    /// Neck-comfort weight, 0 = off.
    pub neck_weight: f32,
    /// Elevation that costs nothing, degrees.
    pub neck_free_deg: f32,
    /// Several viewers: 0 = best, 1 = mean.
    pub viewer_combine: u32,
    /// Least compatibility in [0, 1] of a free waypoint while some candidate within D_max
    /// reaches it; 0 = off (the paper). Default 0.5.
    pub min_compatibility: f32,
    /// A `DpBelowFloor` value: what happens when no candidate reaches the floor. Default 0.
    pub below_floor: u32,
    /// Annealing chains of a first plan (a replan runs its warm chain only), 1..=16. Default 4.
    pub chains: u32,
    /// A replan keeps each previous waypoint unless moving it lowers the total cost by more
    /// than this share, in [0, 1]; 0 = off. Default 0.05.
    pub replan_hysteresis: f32,
    /// 1: a step with places at its floor that the user sees gets only those; 0: off (the
    /// paper). Default 1.
    pub keep_in_view: u32,
    /// Degrees by which the view cone is widened on every side when pricing visibility, for
    /// apps that cue the user to turn their head, in [0, 60]; waypoint visibility and
    /// `DP_WAYPOINT_OUT_OF_VIEW` then refer to the widened view. Default 0 (the paper).
    pub view_margin_deg: f32,
    /// Least distance between the places of two consecutive story steps when one of them is
    /// free, metres, in [0, 50]: a place that suits two actions does not take both, so the
    /// creature flies between them. Dropped for the whole plan when the planner finds no start
    /// that keeps it; two fixed steps may share a place; a replan keeps the next step this far
    /// from the place of the action done last. 0 = off (the paper). Default 2.
    pub min_step_separation_m: f32,
}

/// One replan request: the user now and, if flying, the creature now.
///
/// Latency-aware handover: with `has_creature = 1` and `creature_curve` set to the result the
/// creature is flying, the new curve does not start where the creature was at the request but
/// where it will be `handover_lead_ms` later at `creature_speed_mps`: the result's curve is the
/// flown curve from `creature_curve_length_m` up to that point, then the new plan, leaving it
/// with the same position and tangent direction. Take the result, then resume the creature at
/// `dp_result_length_nearest` of its current position: within the lead there is no jump.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DpReplanRequest {
    /// `sizeof(DpReplanRequest)`.
    pub struct_size: u32,
    /// The user's head pose.
    pub pose: DpPose,
    /// 1 if `creature_position` / `creature_heading` (or `creature_curve`) are set, else 0.
    pub has_creature: u32,
    /// Creature position, metres, scene frame. Not used with `creature_curve`.
    pub creature_position: DpVec3,
    /// Creature direction of flight (any length, zero for none). Not used with
    /// `creature_curve`.
    pub creature_heading: DpVec3,
    /// Story actions already performed; they are dropped from the plan.
    pub actions_done: u32,
    /// The result whose curve the creature is flying, or NULL (no handover: the new curve
    /// starts at `creature_position`). Read during the call only: the request keeps its own
    /// reference, so the result may be freed right after. Must be NULL when `has_creature`
    /// is 0.
    pub creature_curve: *const DpResult,
    /// With `creature_curve`: where the creature is on it, arc length from its start in
    /// metres (clamped to the curve; `dp_result_evaluate_at_length` gives its position).
    pub creature_curve_length_m: f32,
    /// With `creature_curve`: the creature's speed along it, metres per second (≥ 0;
    /// 0 = hovering: the result starts where it is).
    pub creature_speed_mps: f32,
    /// With `creature_curve`: how long after the request the result joins the flown curve,
    /// milliseconds (≥ 0). 0 = automatic: 1.25 × the slowest of this planner's last 8
    /// request-to-result times + 34 ms, within [50, 2000]; 300 before any result. Take the
    /// result within the lead: later, the creature has flown past the join.
    pub handover_lead_ms: f32,
}

impl Default for DpReplanRequest {
    /// All zero, `creature_curve` NULL (set `struct_size` and `pose`).
    fn default() -> Self {
        DpReplanRequest {
            struct_size: 0,
            pose: DpPose::default(),
            has_creature: 0,
            creature_position: DpVec3::default(),
            creature_heading: DpVec3::default(),
            actions_done: 0,
            creature_curve: std::ptr::null(),
            creature_curve_length_m: 0.0,
            creature_speed_mps: 0.0,
            handover_lead_ms: 0.0,
        }
    }
}

/// A placed story action.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DpWaypoint {
    /// Where the action happens, metres.
    pub position: DpVec3,
    /// Action index in the scene (`dp_scene_action_name`).
    pub action: u32,
    /// 1 if fixed by the designer.
    pub fixed: u32,
    /// Global curve parameter at the waypoint (`dp_result_evaluate`).
    pub curve_t: f32,
    /// Compatibility Z_a in [0, 1].
    pub compatibility: f32,
    /// Visibility σ / V_max in [0, 1] from the user.
    pub visibility: f32,
    /// `DP_WAYPOINT_*` flags.
    pub flags: u32,
    /// Where the user must look to see it, from their eye: yaw about +Y in degrees (0 looks
    /// along −Z, 90 along −X; right-handed scene frame) — cue the user with it when
    /// `DP_WAYPOINT_OUT_OF_VIEW` is set.
    pub look_yaw_deg: f32,
    /// Pitch above the horizon of the same direction, degrees.
    pub look_pitch_deg: f32,
    /// Index of its step in the story this plan covers (`story[actions_done..]`): waypoint k
    /// is step k unless steps were dropped (`DP_RESULT_STEPS_DROPPED`). Reaching it means
    /// `actions_done + step + 1` actions are done.
    pub step: u32,
}

/// Waypoint flag: no place within D_max reached the compatibility floor, so the action is at
/// the best place found (`DP_BELOW_FLOOR_BEST_AVAILABLE`).
pub const DP_WAYPOINT_BELOW_FLOOR: u32 = 1;
/// Waypoint flag: the user does not see the place from the request's pose (visibility 0):
/// `look_yaw_deg` / `look_pitch_deg` say where to look.
pub const DP_WAYPOINT_OUT_OF_VIEW: u32 = 2;

/// The total cost and its terms (paper eq. 4–10), each weighted by its λ.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DpCostBreakdown {
    /// λ_way Σ λ_l C_l.
    pub compatibility: f32,
    /// λ_way Σ λ_vw C_v.
    pub waypoint_visibility: f32,
    /// λ_path Σ λ_vp C_v.
    pub path_visibility: f32,
    /// λ_path Σ λ_d C_d.
    pub distance: f32,
    /// λ_path Σ λ_s C_s.
    pub smoothness: f32,
    /// Neck-comfort term.
    pub neck: f32,
    /// Total (eq. 4).
    pub total: f32,
}

/// Result flag: the deadline cut annealing short (best plan so far).
pub const DP_RESULT_DEADLINE_HIT: u32 = 1;
/// Result flag: some story steps were left out (`DP_BELOW_FLOOR_DROP`); see
/// `dp_result_dropped_steps`.
pub const DP_RESULT_STEPS_DROPPED: u32 = 2;
/// Result flag: regions within D_max of the user were not loaded when this was planned (a
/// streaming scene, `dp_stream_*`); the plan kept out of them as unknown space.
pub const DP_RESULT_UNKNOWN_NEARBY: u32 = 4;

/// Curve metrics and planning statistics.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DpPlanMetrics {
    /// Share of arc length in view and unoccluded, [0, 1].
    pub visible_fraction: f32,
    /// Arc length, metres.
    pub length_m: f32,
    /// Largest turn between 1 m chords, degrees.
    pub max_turn_deg: f32,
    /// Mean distance to the user, metres.
    pub mean_distance_m: f32,
    /// Smallest distance to the user, metres.
    pub min_distance_m: f32,
    /// Time the planner spent, milliseconds.
    pub plan_ms: f32,
    /// Annealing iterations.
    pub iterations: u32,
    /// `DP_RESULT_*` flags.
    pub flags: u32,
}

/// One leaf for debug overlays.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DpLeafInfo {
    /// Centre, metres.
    pub center: DpVec3,
    /// Edge length, metres.
    pub size_m: f32,
    /// Leaf flag bits, `DP_LEAF_*`: solid, surface, open to the sky, clear of geometry.
    pub flags: u32,
    /// Label index, or 255 for none.
    pub label: u32,
    /// Compatibility for the requested action, [0, 1].
    pub compatibility: f32,
    /// Visibility σ / V_max for the given pose, or −1 when no pose was given.
    pub visibility: f32,
}

/// `DpLeafInfo::flags` bit: the leaf is a finest cell that intersects scene geometry.
pub const DP_LEAF_SOLID: u32 = 1;
/// `DpLeafInfo::flags` bit: a free leaf with geometry directly below (ground, roof, water).
pub const DP_LEAF_SURFACE: u32 = 2;
/// `DpLeafInfo::flags` bit: a free leaf connected to the sky through free leaves (not inside
/// a closed building, not under the terrain).
pub const DP_LEAF_OPEN: u32 = 4;
/// `DpLeafInfo::flags` bit: the leaf centre is at least the creature clearance radius away
/// from all solid leaves.
pub const DP_LEAF_CLEAR: u32 = 8;
const _: () = {
    use crate::scene::octree::flags;
    assert!(DP_LEAF_SOLID == flags::SOLID as u32);
    assert!(DP_LEAF_SURFACE == flags::SURFACE as u32);
    assert!(DP_LEAF_OPEN == flags::OPEN as u32);
    assert!(DP_LEAF_CLEAR == flags::CLEAR as u32);
    assert!((DP_LEAF_SOLID | DP_LEAF_SURFACE | DP_LEAF_OPEN | DP_LEAF_CLEAR) == flags::ALL as u32);
};

/// A sampled location for the compatibility predictor and the camera that photographs it
/// (paper section 4): render an RGB8 image from `eye` along `forward` (up is +Y) with vertical
/// field of view `vfov_deg`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DpLocationSample {
    /// Index of the surface leaf the location lies in.
    pub leaf: u32,
    /// The location on the geometry, metres.
    pub point: DpVec3,
    /// Camera position, metres.
    pub eye: DpVec3,
    /// Unit view direction, towards `point`.
    pub forward: DpVec3,
    /// Vertical field of view, degrees.
    pub vfov_deg: f32,
}

/// Bake progress: called on the baking thread with the fraction done; return 0 to cancel.
/// NULL for none.
pub type DpProgressCallback = Option<extern "C" fn(userdata: *mut c_void, fraction: f32) -> u32>;

/// Log sink: level 0 error, 1 warning, 2 info; `message` is valid during the call only.
/// May be called on any thread, including planner worker threads. NULL for none.
pub type DpLogCallback =
    Option<extern "C" fn(userdata: *mut c_void, level: u32, message: *const c_char)>;

/// What a point of a scene is (`dp_scene_query_point`, `dp_world_query_point`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DpPointInfo {
    /// Index of the leaf holding the point.
    pub leaf: u32,
    /// The leaf's flag bits, `DP_LEAF_*` (solid, surface, open to the sky, clear).
    pub flags: u32,
    /// 1 if the creature may be here: free, open to the sky, clear of geometry (and, for a
    /// world, farther than the clearance from every obstacle).
    pub flyable: u32,
    /// Label index (geometry's if solid, what it rests on if a surface), or 255 for none.
    pub label: u32,
    /// Distance to the nearest solid leaf, metres, capped at the cap asked for (0 in solid).
    pub clearance_m: f32,
    /// Distance to the nearest obstacle, metres (0 inside one; +infinity without obstacles
    /// or for a plain scene).
    pub obstacle_distance_m: f32,
}

/// The first solid leaf along a segment (`dp_scene_first_hit`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DpSegmentHit {
    /// 1 if the segment enters a solid leaf; the other fields are then set, else zero.
    pub hit: u32,
    /// Where it enters, metres.
    pub point: DpVec3,
    /// Distance from the segment's start, metres.
    pub distance_m: f32,
    /// Index of the solid leaf.
    pub leaf: u32,
    /// Its label index, or 255 for none.
    pub label: u32,
}

/// Kind of a `DpObstacle` (`uint32_t`).
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DpObstacleKind {
    /// A ball: centre `a`, `radius_m`.
    Sphere = 0,
    /// A capsule: axis `a`–`b`, `radius_m` (a standing person: feet to head).
    Capsule = 1,
    /// A box: centre `a`, half extents `b`, `rotation`.
    Box = 2,
}

/// A moving obstacle, scene frame, metres.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DpObstacle {
    /// `sizeof(DpObstacle)`.
    pub struct_size: u32,
    /// `DpObstacleKind`.
    pub kind: u32,
    /// Sphere or box centre; capsule end.
    pub a: DpVec3,
    /// Capsule end; box half extents (≥ 0).
    pub b: DpVec3,
    /// Sphere or capsule radius, metres (≥ 0).
    pub radius_m: f32,
    /// Box rotation (unit quaternion; ignored for spheres and capsules).
    pub rotation: DpQuat,
}

/// Parameters of a live world (`dp_world_params_default`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DpWorldParams {
    /// `sizeof(DpWorldParams)`.
    pub struct_size: u32,
    /// Min corner of the region the world covers, metres.
    pub bounds_min: DpVec3,
    /// Max corner, metres.
    pub bounds_max: DpVec3,
    /// Finest voxel edge, metres (> 0).
    pub min_voxel_m: f32,
    /// Largest free leaf edge below the ceiling, metres (≥ min_voxel_m).
    pub max_leaf_m: f32,
    /// Creature clearance radius, metres (≥ 0).
    pub clearance_m: f32,
    /// Height (y, metres) above which sky leaves grow unlimited.
    pub ceiling_y_m: f32,
    /// Label index for triangles given without one (built-in labels: 0 ground, 1 grass,
    /// 2 water, 3 tree, 4 building, 5 road, 6 rock).
    pub default_label: u32,
}

/// What one chunk update did.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DpUpdateInfo {
    /// The world's scene version after the update.
    pub scene_version: u64,
    /// Aligned octree nodes rebuilt.
    pub nodes_rebuilt: u32,
    /// Leaves removed.
    pub leaves_removed: u32,
    /// Leaves inserted.
    pub leaves_inserted: u32,
    /// Wall time of the update on the calling thread, milliseconds.
    pub update_ms: f32,
}

/// Whether a result's curve is still flyable (`dp_planner_check_result`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DpBlockCheck {
    /// 1 if the curve, from the arc length asked for on, enters solid geometry known now or
    /// comes closer than the clearance to an obstacle.
    pub blocked: u32,
    /// Arc length of the first such point, metres (0 when not blocked).
    pub at_length_m: f32,
}

/// How a streaming scene chooses what to keep in memory (`dp_stream_open`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DpStreamParams {
    /// `sizeof(DpStreamParams)`, set by the caller (`dp_stream_params_default` does).
    pub struct_size: u32,
    /// Regions whose cube comes within this distance of the focus are loaded, metres (≥ 0).
    pub radius_m: f32,
    /// A loaded region is dropped once farther than `radius_m` plus this, metres (≥ 0).
    pub unload_margin_m: f32,
    /// Most bytes of region data in memory; past it the nearest regions are kept.
    pub budget_bytes: u64,
}

/// What a streaming scene holds and has done (`dp_stream_stats`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DpStreamStats {
    /// `sizeof(DpStreamStats)`, set by the caller.
    pub struct_size: u32,
    /// Regions in the file.
    pub regions: u32,
    /// Regions in memory.
    pub resident: u32,
    /// Regions within the radius left out for the budget.
    pub over_budget: u32,
    /// Regions within the radius still waiting to be loaded.
    pub pending: u32,
    /// Bytes of region data in memory.
    pub resident_bytes: u64,
    /// Region loads since the start.
    pub loaded_total: u64,
    /// Regions dropped since the start.
    pub dropped_total: u64,
    /// Snapshots published (1: the first, with nothing loaded).
    pub version: u64,
    /// Median time of the newest (up to 4,096) region loads, milliseconds.
    pub load_ms_p50: f32,
    /// 95th percentile of the same, milliseconds.
    pub load_ms_p95: f32,
    /// Longest of the same, milliseconds.
    pub load_ms_max: f32,
    /// Regions whose bytes failed their checks: they stay unknown and are not read again.
    pub load_errors: u32,
}
