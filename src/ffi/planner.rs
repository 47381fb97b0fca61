//! `DpPlanner`: a story, parameters and a background worker answering replan requests.
//!
//! Functions that change a planner take `DpPlanner *`, the others `const DpPlanner *`. Both
//! are shared by every thread using the planner, so the bodies only ever take `&DpPlanner`
//! (never `&mut`): the planner's state is behind its own locks.

use super::boundary::{Fallible, arg, boundary, fail, free_box, new_box, out, plan_status, sized};
use super::result::DpResult;
use super::scene::DpScene;
use super::types::*;
use crate::plan::{Creature, PlanParams, StoryStep, UserPose};
use crate::runtime::{
    Handover, JobError, JobState, ReplanInput, ReplanService, SceneSource, TicketError,
};
use glam::Vec3;
use parking_lot::Mutex;
use std::sync::Arc;
use std::time::Duration;

/// A planner: story, parameters and a background worker thread. All functions on it are
/// thread-safe.
pub struct DpPlanner {
    service: ReplanService,
    source: Arc<dyn SceneSource>,
    story: Mutex<Arc<Vec<StoryStep>>>,
    params: Arc<PlanParams>,
}

/// Longest story accepted by `dp_planner_set_story`.
pub const DP_MAX_STORY: u32 = 64;
const _: () = assert!(DP_MAX_STORY as usize == crate::plan::MAX_STORY);

/// The paper's defaults.
///
/// # Safety
/// `out_params` is valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_planner_params_default(out_params: *mut DpPlannerParams) -> DpStatus {
    boundary(|| {
        out!(out_params, "out_params");
        // SAFETY: checked non-NULL.
        unsafe { *out_params = DpPlannerParams::from(&PlanParams::default()) };
        Ok(())
    })
}

/// A planner on `source` with `params` (NULL for the defaults).
///
/// # Safety
/// `params` NULL or valid.
unsafe fn planner_on(
    source: Arc<dyn SceneSource>,
    params: *const DpPlannerParams,
) -> Fallible<DpPlanner> {
    // SAFETY: NULL or valid per the contract.
    let params = match unsafe { params.as_ref() } {
        None => PlanParams::default(),
        Some(p) => {
            sized::<DpPlannerParams>(p.struct_size, "params")?;
            PlanParams::try_from(p)?
        }
    };
    let observer: crate::runtime::Observer = Arc::new(|t, st: &JobState| match st {
        JobState::Failed(e) => super::boundary::log(1, &format!("replan {t} failed: {e}")),
        JobState::Done(p) => super::boundary::log(
            2,
            &format!("replan {t} done in {:.1} ms", p.timings.total_ms),
        ),
        _ => {}
    });
    let service = ReplanService::with_source(source.clone(), Some(observer)).map_err(|e| {
        fail(
            DpStatus::ErrInternal,
            format!("cannot start the planner thread: {e}"),
        )
    })?;
    Ok(DpPlanner {
        service,
        source,
        story: Mutex::new(Arc::new(Vec::new())),
        params: Arc::new(params),
    })
}

/// Creates a planner on `scene` with its own worker thread. `params` may be NULL for the
/// defaults. The planner keeps the scene alive. Free with `dp_planner_free`.
///
/// The worker starts building the scene's per-scene setup (candidate lists, occlusion mesh;
/// once per scene, shared by its planners) at once, so create planners early: a request made
/// later does not wait for it. The worker runs as background work (Linux `SCHED_BATCH`,
/// Windows below-normal priority) and keeps its per-leaf plan buffers (24 bytes per leaf)
/// between plans.
///
/// # Safety
/// `scene` is live; `params` NULL or valid; `out_planner` valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_planner_create(
    scene: *const DpScene,
    params: *const DpPlannerParams,
    out_planner: *mut *mut DpPlanner,
) -> DpStatus {
    boundary(|| {
        let s = arg!(scene, "scene");
        out!(out_planner, "out_planner");
        // SAFETY: forwarded contract.
        let p = unsafe { planner_on(Arc::new(s.inner.clone()), params) }?;
        // SAFETY: checked non-NULL.
        unsafe { *out_planner = new_box(p) };
        Ok(())
    })
}

/// Creates a planner on a live world: each request plans on the world (scene and obstacles)
/// as it is when the worker starts it. `params` may be NULL for the defaults. The planner
/// keeps the world alive. Free with `dp_planner_free`.
///
/// # Safety
/// `world` is live; `params` NULL or valid; `out_planner` valid.
#[cfg(feature = "live")]
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_planner_create_live(
    world: *const super::world::DpWorld,
    params: *const DpPlannerParams,
    out_planner: *mut *mut DpPlanner,
) -> DpStatus {
    boundary(|| {
        let w = arg!(world, "world");
        out!(out_planner, "out_planner");
        let source: Arc<dyn SceneSource> = w.inner.clone();
        // SAFETY: forwarded contract.
        let p = unsafe { planner_on(source, params) }?;
        // SAFETY: checked non-NULL.
        unsafe { *out_planner = new_box(p) };
        Ok(())
    })
}

/// A planner on a streaming scene (`dp_stream_open`): each request is planned on the regions
/// loaded when it starts; regions not loaded are unknown space it keeps out of, and results
/// planned with such regions within D_max carry `DP_RESULT_UNKNOWN_NEARBY`. The planner keeps
/// the stream alive.
///
/// # Safety
/// `stream` is live; `params` NULL or valid; `out_planner` valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_planner_create_streaming(
    stream: *const super::stream::DpStream,
    params: *const DpPlannerParams,
    out_planner: *mut *mut DpPlanner,
) -> DpStatus {
    boundary(|| {
        let s = arg!(stream, "stream");
        out!(out_planner, "out_planner");
        let source: Arc<dyn SceneSource> = s.inner.clone();
        // SAFETY: forwarded contract.
        let p = unsafe { planner_on(source, params) }?;
        // SAFETY: checked non-NULL.
        unsafe { *out_planner = new_box(p) };
        Ok(())
    })
}

/// Checks a result's curve against the planner's scene now (for a live planner, the world's
/// current geometry and obstacles): from arc length `from_length_m` on (clamped to the
/// curve), every 0.25 m, is a point inside solid geometry or closer than the clearance to an
/// obstacle? An obstacle already that close at `from_length_m` (a pedestrian passing the
/// creature) blocks only where the curve comes nearer to it or comes back. Call it when
/// `dp_world_versions` changes; replan when `blocked`.
///
/// # Safety
/// `planner` and `result` are live; `out_check` valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_planner_check_result(
    planner: *const DpPlanner,
    result: *const DpResult,
    from_length_m: f32,
    out_check: *mut DpBlockCheck,
) -> DpStatus {
    boundary(|| {
        let p = arg!(planner, "planner");
        let r = arg!(result, "result");
        out!(out_check, "out_check");
        if !from_length_m.is_finite() {
            return Err(fail(
                DpStatus::ErrInvalidArgument,
                "from_length_m is not finite",
            ));
        }
        let snap = p.source.snapshot();
        let at = crate::plan::blocked::first_blocked(
            &snap.scene.scene,
            &snap.obstacles,
            &r.plan.curve,
            from_length_m,
            0.25,
        );
        // SAFETY: checked non-NULL.
        unsafe {
            *out_check = DpBlockCheck {
                blocked: u32::from(at.is_some()),
                at_length_m: at.unwrap_or(0.0),
            }
        };
        Ok(())
    })
}

/// Cancels work in flight, joins the worker and frees the planner (NULL is ignored).
/// Result handles taken from it stay valid. A planner freed while its worker is still building
/// the per-scene setup waits for that to finish (campus: tens of milliseconds).
///
/// # Safety
/// `planner` is NULL or a live planner, not used by other threads during or after the call.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_planner_free(planner: *mut DpPlanner) {
    // SAFETY: forwarded contract: NULL or a handle of this library, freed once.
    unsafe { free_box(planner) }
}

/// Sets the story: `count` action indices (`dp_scene_find_action`); `fixed_positions` and
/// `fixed_mask` (both NULL or both `count` long) fix some actions in place (paper 6.3).
/// The next request uses it; requests already made keep theirs.
///
/// # Safety
/// `planner` is live; the arrays are valid for `count` elements when non-NULL.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_planner_set_story(
    planner: *mut DpPlanner,
    actions: *const u32,
    count: usize,
    fixed_positions: *const DpVec3,
    fixed_mask: *const u8,
) -> DpStatus {
    boundary(|| {
        let p = arg!(planner, "planner");
        if count == 0 || count > DP_MAX_STORY as usize {
            return Err(fail(
                DpStatus::ErrLimit,
                format!("story of {count} actions: 1..={DP_MAX_STORY} allowed"),
            ));
        }
        out!(actions, "actions");
        if fixed_positions.is_null() != fixed_mask.is_null() {
            return Err(fail(
                DpStatus::ErrNullArgument,
                "fixed_positions and fixed_mask must both be NULL or both be set",
            ));
        }
        // SAFETY: valid for count elements per the contract (count bounded above).
        let acts = unsafe { std::slice::from_raw_parts(actions, count) };
        let fixed = if fixed_mask.is_null() {
            None
        } else {
            // SAFETY: as above.
            Some(unsafe {
                (
                    std::slice::from_raw_parts(fixed_positions, count),
                    std::slice::from_raw_parts(fixed_mask, count),
                )
            })
        };
        let snap = p.source.snapshot();
        let names = snap.scene.scene.actions();
        let mut story = Vec::with_capacity(count);
        for (i, &a) in acts.iter().enumerate() {
            let Some(name) = names.get(a as usize) else {
                return Err(fail(
                    DpStatus::ErrInvalidArgument,
                    format!("actions[{i}] = {a}: the scene has {} actions", names.len()),
                ));
            };
            let mut step = StoryStep::new(name);
            if let Some((pos, mask)) = fixed
                && mask[i] != 0
            {
                let v = Vec3::from(pos[i]);
                if !v.is_finite() {
                    return Err(fail(
                        DpStatus::ErrInvalidArgument,
                        format!("fixed_positions[{i}] is not finite"),
                    ));
                }
                step.fixed = Some(v);
            }
            story.push(step);
        }
        *p.story.lock() = Arc::new(story);
        Ok(())
    })
}

/// Queues a replan and returns at once with a ticket (never 0). A newer request supersedes an
/// unfinished older one. The request is copied. Costs microseconds: call it from the main loop.
///
/// The plan is for the story set last by `dp_planner_set_story`:
/// * `request.actions_done` counts the story actions already performed, from the start of the
///   story in story order (0 = none). The plan covers the rest: `story[actions_done..]`, so the
///   result's first waypoint is story action `actions_done` and `dp_result_waypoints` lists
///   only the remaining ones. Where the previous finished plan placed the same story steps, its
///   waypoints are the annealer's starting positions (warm start).
/// * `actions_done >= count` (nothing left) is an error, reported by the job, not by this
///   call: the request gets a ticket, the job ends `DP_JOB_STATE_FAILED` and
///   `dp_planner_take_result` returns `DP_STATUS_ERR_INVALID_ARGUMENT`.
/// * With `has_creature = 1` the curve starts at `creature_position`, leaving along
///   `creature_heading`; a position outside the scene or inside geometry fails the job the
///   same way. With `has_creature = 0` there is no start: the curve starts at the first
///   remaining waypoint.
/// * With `has_creature = 1` and `creature_curve` set (latency-aware handover), the creature is
///   at `creature_curve_length_m` on that result's curve, flying at `creature_speed_mps`: the
///   plan starts where it will be `handover_lead_ms` (0: automatic) after this call, and the
///   result's curve begins with the flown curve from the creature to there. Resume the
///   creature at `dp_result_length_nearest` of where it is when the result is taken.
///
/// Returns `DP_STATUS_ERR_INVALID_ARGUMENT` at once for a bad pose, `has_creature` not 0 or 1,
/// a non-finite creature position or heading, a `creature_curve` without `has_creature`, a
/// non-finite arc length, a negative or non-finite speed or lead, or no story set yet.
///
/// # Safety
/// `planner` is live; `request` and `out_ticket` are valid; `request->creature_curve` is NULL
/// or a live result.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_planner_request_replan(
    planner: *mut DpPlanner,
    request: *const DpReplanRequest,
    out_ticket: *mut u64,
) -> DpStatus {
    boundary(|| {
        let p = arg!(planner, "planner");
        let r = arg!(request, "request");
        out!(out_ticket, "out_ticket");
        sized::<DpReplanRequest>(r.struct_size, "request")?;
        let pose = UserPose::try_from(&r.pose)?;
        let creature = match r.has_creature {
            0 => None,
            1 => {
                let (pos, h) = (
                    Vec3::from(r.creature_position),
                    Vec3::from(r.creature_heading),
                );
                if !(pos.is_finite() && h.is_finite()) {
                    return Err(fail(
                        DpStatus::ErrInvalidArgument,
                        "creature position or heading is not finite",
                    ));
                }
                Some(Creature {
                    position: pos,
                    heading: h,
                })
            }
            v => {
                return Err(fail(
                    DpStatus::ErrInvalidArgument,
                    format!("has_creature is {v}, expected 0 or 1"),
                ));
            }
        };
        // SAFETY: NULL or a live result per the contract; only read during this call.
        let flying = unsafe { r.creature_curve.as_ref() };
        let handover = match (flying, r.has_creature) {
            (None, _) => None,
            (Some(_), 0) => {
                return Err(fail(
                    DpStatus::ErrInvalidArgument,
                    "creature_curve is set but has_creature is 0",
                ));
            }
            (Some(f), _) => {
                let (s, v, lead) = (
                    r.creature_curve_length_m,
                    r.creature_speed_mps,
                    r.handover_lead_ms,
                );
                if !s.is_finite() {
                    return Err(fail(
                        DpStatus::ErrInvalidArgument,
                        "creature_curve_length_m is not finite",
                    ));
                }
                if !(v.is_finite() && v >= 0.0) {
                    return Err(fail(
                        DpStatus::ErrInvalidArgument,
                        format!("creature_speed_mps is {v}: a finite speed ≥ 0 is needed"),
                    ));
                }
                if !(lead.is_finite() && lead >= 0.0) {
                    return Err(fail(
                        DpStatus::ErrInvalidArgument,
                        format!("handover_lead_ms is {lead}: a finite lead ≥ 0 is needed"),
                    ));
                }
                Some(Handover {
                    flying: f.plan.clone(),
                    at_length: s,
                    speed: v,
                    lead_ms: (lead > 0.0).then_some(lead),
                })
            }
        };
        let story = p.story.lock().clone();
        if story.is_empty() {
            return Err(fail(
                DpStatus::ErrInvalidArgument,
                "no story: call dp_planner_set_story first",
            ));
        }
        let input = ReplanInput {
            viewers: vec![pose],
            creature,
            actions_done: r.actions_done as usize,
            handover,
        };
        let t = p.service.request(input, story, p.params.clone());
        // SAFETY: checked non-NULL.
        unsafe { *out_ticket = t };
        Ok(())
    })
}

fn ticket_error(e: TicketError, t: u64) -> DpStatus {
    match e {
        TicketError::Invalid => fail(
            DpStatus::ErrUnknownTicket,
            format!("ticket {t} was never issued by this planner"),
        ),
        TicketError::Expired => fail(
            DpStatus::ErrUnknownTicket,
            format!("ticket {t} is too old: its result is no longer kept"),
        ),
    }
}

/// The state of a request (`DpJobState` as `uint32_t`). Never blocks.
///
/// # Safety
/// `planner` is live; `out_state` is valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_planner_poll(
    planner: *const DpPlanner,
    ticket: u64,
    out_state: *mut u32,
) -> DpStatus {
    boundary(|| {
        let p = arg!(planner, "planner");
        out!(out_state, "out_state");
        let s = p
            .service
            .poll(ticket)
            .map_err(|e| ticket_error(e, ticket))?;
        // SAFETY: checked non-NULL.
        unsafe { *out_state = DpJobState::from(&s) as u32 };
        Ok(())
    })
}

/// Blocks up to `timeout_ms` for the request to finish; `*out_state` is its state then
/// (possibly still pending or running). Not for the render thread.
///
/// # Safety
/// `planner` is live; `out_state` is valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_planner_wait(
    planner: *const DpPlanner,
    ticket: u64,
    timeout_ms: u32,
    out_state: *mut u32,
) -> DpStatus {
    boundary(|| {
        let p = arg!(planner, "planner");
        out!(out_state, "out_state");
        let s = p
            .service
            .wait(ticket, Duration::from_millis(u64::from(timeout_ms)))
            .map_err(|e| ticket_error(e, ticket))?;
        // SAFETY: checked non-NULL.
        unsafe { *out_state = DpJobState::from(&s) as u32 };
        Ok(())
    })
}

/// Cancels a request that has not finished (finished ones are left alone). Never blocks.
///
/// # Safety
/// `planner` is live.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_planner_cancel(planner: *mut DpPlanner, ticket: u64) -> DpStatus {
    boundary(|| {
        let p = arg!(planner, "planner");
        p.service
            .cancel(ticket)
            .map_err(|e| ticket_error(e, ticket))
    })
}

/// A finished request's result as a new handle (free with `dp_result_free`). Returns
/// `DP_STATUS_ERR_NOT_READY` while pending or running, `DP_STATUS_ERR_CANCELLED` if cancelled,
/// and the planner's error (with its message) if it failed.
///
/// # Safety
/// `planner` is live; `out_result` is valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_planner_take_result(
    planner: *const DpPlanner,
    ticket: u64,
    out_result: *mut *mut DpResult,
) -> DpStatus {
    boundary(|| {
        let p = arg!(planner, "planner");
        out!(out_result, "out_result");
        let plan = done_plan(p.service.poll(ticket), ticket)?;
        // SAFETY: checked non-NULL.
        unsafe { *out_result = new_box(DpResult { plan }) };
        Ok(())
    })
}

/// The plan of a finished job, or the status (and message) of why there is none.
fn done_plan(
    state: Result<JobState, TicketError>,
    ticket: u64,
) -> Fallible<Arc<crate::plan::Plan>> {
    match state {
        Ok(JobState::Done(plan)) => Ok(plan),
        Ok(JobState::Pending | JobState::Running) => Err(fail(
            DpStatus::ErrNotReady,
            format!("ticket {ticket} has not finished"),
        )),
        Ok(JobState::Cancelled) => Err(fail(
            DpStatus::ErrCancelled,
            format!("ticket {ticket} was cancelled or superseded"),
        )),
        Ok(JobState::Failed(JobError::Plan(e))) => Err(fail(plan_status(&e), e.to_string())),
        Ok(JobState::Failed(e @ JobError::Panic(_))) => {
            Err(fail(DpStatus::ErrPanic, e.to_string()))
        }
        Err(e) => Err(ticket_error(e, ticket)),
    }
}
