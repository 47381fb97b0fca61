//! Conversions between the `#[repr(C)]` types and the crate's own, in one place each way.
//! Checked conversions (`TryFrom`) record their error through [`fail`] and yield its status.

use super::boundary::{Fallible, fail};
use super::types::*;
use crate::plan::{BelowFloor, Mode, PlanParams, UserPose, ViewerCombine};
use crate::runtime::JobState;
use glam::{Quat, Vec3};

impl From<DpVec3> for Vec3 {
    fn from(v: DpVec3) -> Vec3 {
        Vec3::new(v.x, v.y, v.z)
    }
}

impl From<Vec3> for DpVec3 {
    fn from(v: Vec3) -> DpVec3 {
        DpVec3 {
            x: v.x,
            y: v.y,
            z: v.z,
        }
    }
}

impl From<[f32; 3]> for DpVec3 {
    fn from([x, y, z]: [f32; 3]) -> DpVec3 {
        DpVec3 { x, y, z }
    }
}

impl TryFrom<&DpPose> for UserPose {
    type Error = DpStatus;
    fn try_from(p: &DpPose) -> Fallible<UserPose> {
        let q = p.orientation;
        let pose = UserPose {
            eye: p.eye.into(),
            orientation: Quat::from_xyzw(q.x, q.y, q.z, q.w),
            vfov_deg: p.vfov_deg,
            aspect: p.aspect,
            near: p.near_m,
            far: p.far_m,
        };
        pose.validate()
            .map_err(|e| fail(DpStatus::ErrInvalidArgument, format!("pose: {e}")))?;
        Ok(pose)
    }
}

/// The C pose of a crate pose (the inverse of the checked conversion above; a crate pose is
/// valid already).
impl From<UserPose> for DpPose {
    fn from(p: UserPose) -> DpPose {
        let q = p.orientation;
        DpPose {
            eye: p.eye.into(),
            orientation: DpQuat {
                x: q.x,
                y: q.y,
                z: q.z,
                w: q.w,
            },
            vfov_deg: p.vfov_deg,
            aspect: p.aspect,
            near_m: p.near,
            far_m: p.far,
        }
    }
}

impl From<Mode> for DpMode {
    fn from(m: Mode) -> DpMode {
        match m {
            Mode::Flying => DpMode::Flying,
            Mode::Surface => DpMode::Surface,
            Mode::Traditional => DpMode::Traditional,
        }
    }
}

/// The C struct of `PlanParams`; fields the C struct does not carry keep their defaults on the
/// way back ([`TryFrom<&DpPlannerParams>`]). `dp_planner_params_default` is this of the defaults.
impl From<&PlanParams> for DpPlannerParams {
    fn from(p: &PlanParams) -> DpPlannerParams {
        let (comfort_near_m, comfort_far_m) = p.comfort_band.unwrap_or((0.0, 0.0));
        DpPlannerParams {
            struct_size: std::mem::size_of::<DpPlannerParams>() as u32,
            lambda_way: p.lambda_way,
            lambda_path: p.lambda_path,
            lambda_l: p.lambda_l,
            lambda_vw: p.lambda_vw,
            lambda_vp: p.lambda_vp,
            lambda_d: p.lambda_d,
            lambda_s: p.lambda_s,
            lambda_g: p.lambda_g,
            lambda_h: p.lambda_h,
            d_max_m: p.d_max,
            convergence: p.convergence,
            mode: DpMode::from(p.mode) as u32,
            seed: p.seed,
            deadline_ms: p.deadline_ms.unwrap_or(0.0),
            comfort_near_m,
            comfort_far_m,
            neck_weight: p.neck_weight,
            neck_free_deg: p.neck_free_deg,
            viewer_combine: match p.viewers {
                ViewerCombine::Best => 0,
                ViewerCombine::Mean => 1,
            },
            min_compatibility: p.min_compatibility,
            below_floor: match p.below_floor {
                BelowFloor::BestAvailable => DpBelowFloor::BestAvailable,
                BelowFloor::Drop => DpBelowFloor::Drop,
                BelowFloor::Fail => DpBelowFloor::Fail,
            } as u32,
            chains: p.chains,
            replan_hysteresis: p.replan_hysteresis,
            keep_in_view: u32::from(p.keep_in_view),
            view_margin_deg: p.view_margin_deg,
            min_step_separation_m: p.min_step_separation,
        }
    }
}

/// The `values[v]` a C enum argument `v` names, or `ErrInvalidArgument` saying it is not `what`.
fn enum_arg<T: Copy>(v: u32, name: &str, what: &str, values: &[T]) -> Fallible<T> {
    values.get(v as usize).copied().ok_or_else(|| {
        fail(
            DpStatus::ErrInvalidArgument,
            format!("{name} {v} is not {what}"),
        )
    })
}

/// Validated parameters from the C struct (its `struct_size` is checked by the caller).
impl TryFrom<&DpPlannerParams> for PlanParams {
    type Error = DpStatus;
    fn try_from(p: &DpPlannerParams) -> Fallible<PlanParams> {
        let mode = enum_arg(
            p.mode,
            "params.mode",
            "a DpMode (0..=2)",
            &[Mode::Flying, Mode::Surface, Mode::Traditional],
        )?;
        let viewers = enum_arg(
            p.viewer_combine,
            "params.viewer_combine",
            "0 or 1",
            &[ViewerCombine::Best, ViewerCombine::Mean],
        )?;
        let below_floor = enum_arg(
            p.below_floor,
            "params.below_floor",
            "a DpBelowFloor (0..=2)",
            &[
                BelowFloor::BestAvailable,
                BelowFloor::Drop,
                BelowFloor::Fail,
            ],
        )?;
        let keep_in_view = enum_arg(
            p.keep_in_view,
            "params.keep_in_view",
            "0 or 1",
            &[false, true],
        )?;
        let out = PlanParams {
            lambda_way: p.lambda_way,
            lambda_path: p.lambda_path,
            lambda_l: p.lambda_l,
            lambda_vw: p.lambda_vw,
            lambda_vp: p.lambda_vp,
            lambda_d: p.lambda_d,
            lambda_s: p.lambda_s,
            lambda_g: p.lambda_g,
            lambda_h: p.lambda_h,
            d_max: p.d_max_m,
            convergence: p.convergence,
            mode,
            seed: p.seed,
            deadline_ms: (p.deadline_ms != 0.0).then_some(p.deadline_ms),
            comfort_band: (p.comfort_near_m != 0.0 || p.comfort_far_m != 0.0)
                .then_some((p.comfort_near_m, p.comfort_far_m)),
            neck_weight: p.neck_weight,
            neck_free_deg: p.neck_free_deg,
            viewers,
            min_compatibility: p.min_compatibility,
            below_floor,
            chains: p.chains,
            replan_hysteresis: p.replan_hysteresis,
            keep_in_view,
            view_margin_deg: p.view_margin_deg,
            min_step_separation: p.min_step_separation_m,
            ..PlanParams::default()
        };
        out.validate()
            .map_err(|e| fail(DpStatus::ErrInvalidArgument, e.to_string()))?;
        Ok(out)
    }
}

/// The C struct of the bake parameters it carries.
#[cfg(feature = "bake")]
impl From<&crate::bake::BakeParams> for DpBakeParams {
    fn from(d: &crate::bake::BakeParams) -> DpBakeParams {
        DpBakeParams {
            struct_size: std::mem::size_of::<DpBakeParams>() as u32,
            min_voxel_m: d.min_voxel,
            max_leaf_m: d.max_leaf,
            clearance_m: d.clearance,
            ceiling_m: d.ceiling,
        }
    }
}

/// Bake parameters from the C struct; what it does not carry keeps the defaults.
#[cfg(feature = "bake")]
impl From<&DpBakeParams> for crate::bake::BakeParams {
    fn from(p: &DpBakeParams) -> crate::bake::BakeParams {
        crate::bake::BakeParams {
            min_voxel: p.min_voxel_m,
            max_leaf: p.max_leaf_m,
            clearance: p.clearance_m,
            ceiling: p.ceiling_m,
            ..Default::default()
        }
    }
}

impl From<&JobState> for DpJobState {
    fn from(s: &JobState) -> DpJobState {
        match s {
            JobState::Pending => DpJobState::Pending,
            JobState::Running => DpJobState::Running,
            JobState::Done(_) => DpJobState::Done,
            JobState::Failed(_) => DpJobState::Failed,
            JobState::Cancelled => DpJobState::Cancelled,
        }
    }
}

impl From<&crate::plan::PlannedWaypoint> for DpWaypoint {
    fn from(w: &crate::plan::PlannedWaypoint) -> DpWaypoint {
        DpWaypoint {
            position: w.position.into(),
            action: w.action_index as u32,
            fixed: u32::from(w.fixed),
            curve_t: w.curve_t,
            compatibility: w.compatibility,
            visibility: w.visibility,
            flags: if w.below_floor {
                DP_WAYPOINT_BELOW_FLOOR
            } else {
                0
            } | if w.visibility > 0.0 {
                0
            } else {
                DP_WAYPOINT_OUT_OF_VIEW
            },
            look_yaw_deg: w.look_yaw_deg,
            look_pitch_deg: w.look_pitch_deg,
            step: w.step as u32,
        }
    }
}

impl From<&crate::plan::CostBreakdown> for DpCostBreakdown {
    fn from(c: &crate::plan::CostBreakdown) -> DpCostBreakdown {
        DpCostBreakdown {
            compatibility: c.compatibility,
            waypoint_visibility: c.waypoint_visibility,
            path_visibility: c.path_visibility,
            distance: c.distance,
            smoothness: c.smoothness,
            neck: c.neck,
            total: c.total,
        }
    }
}

impl From<&crate::plan::Plan> for DpPlanMetrics {
    fn from(p: &crate::plan::Plan) -> DpPlanMetrics {
        let m = &p.metrics;
        DpPlanMetrics {
            visible_fraction: m.visible_fraction,
            length_m: m.length,
            max_turn_deg: m.max_turn_deg,
            mean_distance_m: m.mean_distance,
            min_distance_m: m.min_distance,
            plan_ms: p.timings.total_ms,
            iterations: p.iterations,
            flags: if p.deadline_hit {
                DP_RESULT_DEADLINE_HIT
            } else {
                0
            } | if p.dropped.is_empty() {
                0
            } else {
                DP_RESULT_STEPS_DROPPED
            } | if p.unknown_nearby > 0 {
                DP_RESULT_UNKNOWN_NEARBY
            } else {
                0
            },
        }
    }
}

#[cfg(feature = "bake")]
impl From<&crate::bake::sampling::LocationSample> for DpLocationSample {
    fn from(s: &crate::bake::sampling::LocationSample) -> DpLocationSample {
        DpLocationSample {
            leaf: s.leaf,
            point: s.point.into(),
            eye: s.eye.into(),
            forward: s.forward.into(),
            vfov_deg: crate::bake::sampling::CAMERA_FOV_Y_DEG,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pose_round_trips_through_the_c_struct() {
        let p = UserPose::looking(Vec3::new(1.5, 1.7, -3.0), 37.0, -8.0);
        let c = DpPose::from(p);
        assert_eq!(UserPose::try_from(&c).unwrap(), p);
    }

    #[test]
    fn planner_params_round_trip_through_the_c_struct() {
        let d = PlanParams::default();
        let c = DpPlannerParams::from(&d);
        assert_eq!(PlanParams::try_from(&c).unwrap(), d);
        let p = PlanParams {
            mode: Mode::Surface,
            viewers: ViewerCombine::Mean,
            deadline_ms: Some(12.5),
            comfort_band: Some((2.0, 9.0)),
            seed: 77,
            neck_weight: 0.3,
            ..d
        };
        assert_eq!(PlanParams::try_from(&DpPlannerParams::from(&p)).unwrap(), p);
    }
}
