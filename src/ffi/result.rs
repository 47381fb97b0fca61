//! `DpResult`: a finished plan, its curve and what it cost.

use super::boundary::{Fallible, arg, boundary, fail, free_box, out, write_items};
use super::types::*;
use std::sync::Arc;

/// A finished plan. Immutable and thread-safe.
pub struct DpResult {
    pub(crate) plan: Arc<crate::plan::Plan>,
}

fn finite(v: f32, name: &str) -> Fallible {
    if !v.is_finite() {
        return Err(fail(
            DpStatus::ErrInvalidArgument,
            format!("{name} is not finite"),
        ));
    }
    Ok(())
}

/// Frees a result (NULL is ignored).
///
/// # Safety
/// `result` is NULL or a live result handle, freed once.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_result_free(result: *mut DpResult) {
    // SAFETY: forwarded contract: NULL or a handle of this library, freed once.
    unsafe { free_box(result) }
}

/// Bézier control points, 4 per cubic piece (piece i spans curve parameter [i, i+1]).
/// NULL `out` or too small `cap`: `DP_STATUS_ERR_BUFFER_TOO_SMALL` with `*out_count` needed
/// (a NULL `out` is the size probe and leaves the last error alone).
///
/// # Safety
/// `result` is live; `out` NULL or valid for `cap`; `out_count` valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_result_control_points(
    result: *const DpResult,
    out: *mut DpVec3,
    cap: usize,
    out_count: *mut usize,
) -> DpStatus {
    boundary(|| {
        let r = arg!(result, "result");
        let pts: Vec<DpVec3> = r
            .plan
            .curve
            .pieces()
            .iter()
            .flatten()
            .map(|&v| v.into())
            .collect();
        // SAFETY: forwarded contract.
        unsafe { write_items(&pts, out, cap, out_count) }
    })
}

/// The waypoints, in story order (actions already done are not included). Buffers as
/// `dp_result_control_points`.
///
/// # Safety
/// `result` is live; `out` NULL or valid for `cap`; `out_count` valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_result_waypoints(
    result: *const DpResult,
    out: *mut DpWaypoint,
    cap: usize,
    out_count: *mut usize,
) -> DpStatus {
    boundary(|| {
        let r = arg!(result, "result");
        let w: Vec<DpWaypoint> = r.plan.waypoints.iter().map(DpWaypoint::from).collect();
        // SAFETY: forwarded contract.
        unsafe { write_items(&w, out, cap, out_count) }
    })
}

/// The story steps this plan left out because no place reached their compatibility floor
/// (`DP_BELOW_FLOOR_DROP`), as indices into the story the request planned — the steps from
/// `actions_done` on, so step k is story action `actions_done + k` — in increasing order.
/// An engine that counts `actions_done` counts a dropped step as done once the creature has
/// passed the steps before it. `out_steps` NULL asks for the count only.
///
/// # Safety
/// `result` is live; `out_steps` is NULL or holds `cap` values; `out_count` is valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_result_dropped_steps(
    result: *const DpResult,
    out_steps: *mut u32,
    cap: usize,
    out_count: *mut usize,
) -> DpStatus {
    boundary(|| {
        let r = arg!(result, "result");
        let s: Vec<u32> = r.plan.dropped.iter().map(|d| d.step as u32).collect();
        // SAFETY: forwarded contract.
        unsafe { write_items(&s, out_steps, cap, out_count) }
    })
}

/// The cost breakdown.
///
/// # Safety
/// `result` is live; `out_costs` is valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_result_costs(
    result: *const DpResult,
    out_costs: *mut DpCostBreakdown,
) -> DpStatus {
    boundary(|| {
        let r = arg!(result, "result");
        out!(out_costs, "out_costs");
        // SAFETY: checked non-NULL.
        unsafe { *out_costs = DpCostBreakdown::from(&r.plan.costs) };
        Ok(())
    })
}

/// Curve metrics, planning time and flags.
///
/// # Safety
/// `result` is live; `out_metrics` is valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_result_metrics(
    result: *const DpResult,
    out_metrics: *mut DpPlanMetrics,
) -> DpStatus {
    boundary(|| {
        let r = arg!(result, "result");
        out!(out_metrics, "out_metrics");
        // SAFETY: checked non-NULL.
        unsafe { *out_metrics = DpPlanMetrics::from(&*r.plan) };
        Ok(())
    })
}

/// Position (and tangent, if `out_tangent` is non-NULL) at curve parameter `t` in
/// [0, pieces]; values outside are clamped.
///
/// # Safety
/// `result` is live; `out_position` valid; `out_tangent` NULL or valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_result_evaluate(
    result: *const DpResult,
    t: f32,
    out_position: *mut DpVec3,
    out_tangent: *mut DpVec3,
) -> DpStatus {
    boundary(|| {
        let r = arg!(result, "result");
        out!(out_position, "out_position");
        finite(t, "t")?;
        let (p, d) = (r.plan.curve.eval(t), r.plan.curve.tangent(t));
        // SAFETY: checked non-NULL / NULL-tested.
        unsafe {
            *out_position = p.into();
            if !out_tangent.is_null() {
                *out_tangent = d.into();
            }
        }
        Ok(())
    })
}

/// Position (and unit tangent) at arc length `s` metres from the start (constant-speed
/// playback through the arc-length table); `s` is clamped to [0, length].
///
/// # Safety
/// `result` is live; `out_position` valid; `out_tangent` NULL or valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_result_evaluate_at_length(
    result: *const DpResult,
    s: f32,
    out_position: *mut DpVec3,
    out_tangent: *mut DpVec3,
) -> DpStatus {
    boundary(|| {
        let r = arg!(result, "result");
        out!(out_position, "out_position");
        finite(s, "s")?;
        let c = &r.plan.curve;
        let t = c.t_at_length(s);
        // SAFETY: checked non-NULL / NULL-tested.
        unsafe {
            *out_position = c.eval(t).into();
            if !out_tangent.is_null() {
                *out_tangent = c.tangent(t).normalize_or_zero().into();
            }
        }
        Ok(())
    })
}

/// Arc length from the start of the curve to curve parameter `t` (e.g. a waypoint's
/// `curve_t`), metres; `t` is clamped to the curve.
///
/// # Safety
/// `result` is live; `out_length` valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_result_length_at(
    result: *const DpResult,
    t: f32,
    out_length: *mut f32,
) -> DpStatus {
    boundary(|| {
        let r = arg!(result, "result");
        out!(out_length, "out_length");
        finite(t, "t")?;
        // SAFETY: checked non-NULL.
        unsafe { *out_length = r.plan.curve.length_at(t) };
        Ok(())
    })
}

/// Arc length of the curve, metres.
///
/// # Safety
/// `result` is live; `out_length` valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_result_length(
    result: *const DpResult,
    out_length: *mut f32,
) -> DpStatus {
    boundary(|| {
        let r = arg!(result, "result");
        out!(out_length, "out_length");
        // SAFETY: checked non-NULL.
        unsafe { *out_length = r.plan.curve.length() };
        Ok(())
    })
}

/// The point of the curve nearest to `point` (metres, scene frame): its arc length from the
/// start in `*out_length_m` (so `dp_result_evaluate_at_length` returns that point) and, if
/// `out_distance_m` is non-NULL, its distance to `point` in metres. Of equally near points the
/// first wins. The handover call: after taking a replan's result, resume the creature at the
/// arc length nearest to where it is (docs in `DpReplanRequest`). Outputs are written only
/// on success; a non-finite `point` is `DP_STATUS_ERR_INVALID_ARGUMENT`.
///
/// # Safety
/// `result` is live; `out_length_m` valid; `out_distance_m` NULL or valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_result_length_nearest(
    result: *const DpResult,
    point: DpVec3,
    out_length_m: *mut f32,
    out_distance_m: *mut f32,
) -> DpStatus {
    boundary(|| {
        let r = arg!(result, "result");
        out!(out_length_m, "out_length_m");
        let p = glam::Vec3::from(point);
        if !p.is_finite() {
            return Err(fail(DpStatus::ErrInvalidArgument, "point is not finite"));
        }
        let (s, d) = r.plan.curve.nearest_length(p);
        // SAFETY: checked non-NULL / NULL-tested.
        unsafe {
            *out_length_m = s;
            if !out_distance_m.is_null() {
                *out_distance_m = d;
            }
        }
        Ok(())
    })
}
