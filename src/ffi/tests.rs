//! The C ABI driven from Rust. Tests prefixed `miri_` are small enough for Miri, which checks
//! the unsafe boundary code for undefined behaviour (`cargo +nightly miri test -p dragonpath --lib --no-default-features miri_`).

use super::*;
use std::ffi::c_char;
use std::ptr::{null, null_mut};

/// A 16 m lawn with a small pond, 148 leaves (the fuzzers' seed scene).
const TINY: &[u8] = include_bytes!("../../fuzz/corpus/dpscene/seed-tiny.dpscene");

fn last_error_text() -> String {
    let mut buf = [0 as c_char; 256];
    let mut n = 0;
    // SAFETY: valid buffer and out-pointer.
    assert_eq!(
        unsafe { dp_last_error_message(buf.as_mut_ptr(), buf.len(), &mut n) },
        DpStatus::Ok
    );
    String::from_utf8(buf[..n].iter().map(|&c| c as u8).collect()).unwrap()
}

#[test]
fn miri_status_strings_and_last_error_buffers() {
    // SAFETY: static strings from the library, NULL-terminated.
    let s = unsafe { std::ffi::CStr::from_ptr(dp_status_string(DpStatus::ErrCorruptData as u32)) };
    assert!(
        s.to_str()
            .unwrap()
            .starts_with("DP_STATUS_ERR_CORRUPT_DATA")
    );
    // SAFETY: NULL scene on purpose; out-pointer valid.
    unsafe {
        let mut info = DpSceneInfo::default();
        assert_eq!(dp_scene_info(null(), &mut info), DpStatus::ErrNullArgument);
        let mut n = 0;
        assert_eq!(
            dp_last_error_message(null_mut(), 0, &mut n),
            DpStatus::ErrBufferTooSmall
        );
        assert_eq!(n, "scene is NULL".len());
        let mut small = [0 as c_char; 4];
        assert_eq!(
            dp_last_error_message(small.as_mut_ptr(), small.len(), &mut n),
            DpStatus::ErrBufferTooSmall
        );
    }
    assert_eq!(last_error_text(), "scene is NULL");
}

#[test]
fn miri_last_error_message_with_a_null_out_len_keeps_the_last_error() {
    // SAFETY: NULL scene and NULL out_len on purpose; the buffer is valid.
    unsafe {
        let mut info = DpSceneInfo::default();
        assert_eq!(dp_scene_info(null(), &mut info), DpStatus::ErrNullArgument);
        let mut buf = [0 as c_char; 64];
        assert_eq!(
            dp_last_error_message(buf.as_mut_ptr(), buf.len(), null_mut()),
            DpStatus::ErrNullArgument
        );
    }
    assert_eq!(last_error_text(), "scene is NULL");
}

#[test]
fn miri_corrupt_and_null_inputs_are_refused_without_touching_outputs() {
    let junk = [0x44u8, 0x50, 0x53, 0x43, 1, 0, 0, 0, 9, 9];
    let sentinel = std::ptr::NonNull::<DpScene>::dangling().as_ptr();
    let mut s = sentinel;
    // SAFETY: valid buffers; NULLs on purpose.
    unsafe {
        assert_eq!(
            dp_scene_load_memory(junk.as_ptr(), junk.len(), &mut s),
            DpStatus::ErrCorruptData
        );
        assert_eq!(
            dp_scene_load_memory(null(), 5, &mut s),
            DpStatus::ErrNullArgument
        );
        // No bytes, as an empty vector passes them: a truncated file, not a NULL argument.
        assert_eq!(
            dp_scene_load_memory(null(), 0, &mut s),
            DpStatus::ErrCorruptData
        );
        assert!(
            last_error_text().contains("truncated"),
            "{}",
            last_error_text()
        );
        assert_eq!(
            dp_scene_load_memory(junk.as_ptr(), junk.len(), null_mut()),
            DpStatus::ErrNullArgument
        );
        assert_eq!(s, sentinel);
        let mut t = 0;
        assert_eq!(
            dp_planner_request_replan(null_mut(), null(), &mut t),
            DpStatus::ErrNullArgument
        );
        assert_eq!(
            dp_planner_poll(null(), 1, null_mut()),
            DpStatus::ErrNullArgument
        );
        let mut l = 0.0;
        assert_eq!(dp_result_length(null(), &mut l), DpStatus::ErrNullArgument);
        dp_scene_free(null_mut());
        dp_planner_free(null_mut());
        dp_result_free(null_mut());
    }
}

#[test]
fn miri_scene_queries_and_caller_buffers() {
    // SAFETY: the tiny scene's bytes; every buffer sized as passed; handles freed once.
    unsafe {
        let mut s = null_mut();
        assert_eq!(
            dp_scene_load_memory(TINY.as_ptr(), TINY.len(), &mut s),
            DpStatus::Ok
        );
        let mut info = DpSceneInfo {
            struct_size: std::mem::size_of::<DpSceneInfo>() as u32,
            ..Default::default()
        };
        assert_eq!(dp_scene_info(s, &mut info), DpStatus::Ok);
        assert_eq!(info.leaf_count, 148);
        let mut name = [0 as c_char; 8];
        let mut n = 0;
        assert_eq!(
            dp_scene_action_name(s, 4, name.as_mut_ptr(), name.len(), &mut n),
            DpStatus::Ok
        );
        assert_eq!(n, 4);
        assert_eq!(
            dp_scene_action_name(s, 4, name.as_mut_ptr(), 4, &mut n),
            DpStatus::ErrBufferTooSmall
        );
        let mut need = 0;
        assert_eq!(
            dp_scene_export_surface_leaves(s, null(), 4, null_mut(), 0, &mut need),
            DpStatus::ErrBufferTooSmall
        );
        let mut leaves = vec![DpLeafInfo::default(); need];
        let mut got = 0;
        assert_eq!(
            dp_scene_export_surface_leaves(s, null(), 4, leaves.as_mut_ptr(), need - 1, &mut got),
            DpStatus::ErrBufferTooSmall
        );
        assert_eq!(got, need);
        assert_eq!(
            dp_scene_export_surface_leaves(s, null(), 4, leaves.as_mut_ptr(), need, &mut got),
            DpStatus::Ok
        );
        assert!(
            leaves.iter().any(|l| l.compatibility > 0.9),
            "the pond suits swimming"
        );
        let mut z = 0.0;
        assert_eq!(
            dp_scene_compatibility_at(
                s,
                DpVec3 {
                    x: f32::NAN,
                    y: 0.0,
                    z: 0.0
                },
                0,
                &mut z
            ),
            DpStatus::ErrInvalidArgument
        );
        dp_scene_free(s);
    }
}

#[test]
fn miri_plan_through_the_worker_and_read_the_result() {
    // SAFETY: as above; the planner's worker thread runs the plan.
    unsafe {
        let mut s = null_mut();
        assert_eq!(
            dp_scene_load_memory(TINY.as_ptr(), TINY.len(), &mut s),
            DpStatus::Ok
        );
        let mut params = DpPlannerParams::default();
        assert_eq!(dp_planner_params_default(&mut params), DpStatus::Ok);
        params.mode = 9;
        let mut p = null_mut();
        assert_eq!(
            dp_planner_create(s, &params, &mut p),
            DpStatus::ErrInvalidArgument
        );
        assert!(last_error_text().contains("mode 9"));
        params.mode = DpMode::Flying as u32;
        assert_eq!(dp_planner_create(s, &params, &mut p), DpStatus::Ok);
        // The planner keeps the scene alive.
        dp_scene_free(s);
        let story = [4u32];
        assert_eq!(
            dp_planner_set_story(p, story.as_ptr(), 1, null(), null()),
            DpStatus::Ok
        );
        let mut r = DpReplanRequest {
            struct_size: std::mem::size_of::<DpReplanRequest>() as u32,
            ..Default::default()
        };
        r.pose = DpPose {
            eye: DpVec3 {
                x: 0.0,
                y: crate::plan::pose::EYE_HEIGHT,
                z: 8.0,
            },
            orientation: DpQuat {
                x: 0.0,
                y: 0.0,
                z: 0.0,
                w: 1.0,
            },
            vfov_deg: 29.0,
            aspect: 1.52,
            near_m: 0.1,
            far_m: 100.0,
        };
        let mut t = 0;
        assert_eq!(dp_planner_request_replan(p, &r, &mut t), DpStatus::Ok);
        let mut st = 0;
        assert_eq!(dp_planner_wait(p, t, 600_000, &mut st), DpStatus::Ok);
        assert_eq!(st, DpJobState::Done as u32);
        let mut res = null_mut();
        assert_eq!(dp_planner_take_result(p, t, &mut res), DpStatus::Ok);
        // The bindings probe every result's sizes: no error recorded for it.
        let mut l = 0.0;
        assert_eq!(dp_result_length(null(), &mut l), DpStatus::ErrNullArgument);
        let mut n = 0;
        assert_eq!(
            dp_result_waypoints(res, null_mut(), 0, &mut n),
            DpStatus::ErrBufferTooSmall
        );
        assert_eq!(n, 1);
        assert_eq!(
            dp_result_control_points(res, null_mut(), 0, &mut n),
            DpStatus::ErrBufferTooSmall
        );
        assert!(n >= 4);
        assert_eq!(last_error_text(), "result is NULL");
        let mut w = [DpWaypoint::default(); 1];
        assert_eq!(
            dp_result_waypoints(res, w.as_mut_ptr(), 1, &mut n),
            DpStatus::Ok
        );
        assert!(w[0].compatibility > 0.9);
        dp_planner_free(p);
        let mut len = -1.0;
        assert_eq!(dp_result_length(res, &mut len), DpStatus::Ok);
        assert!(len >= 0.0);
        dp_result_free(res);
    }
}

/// Serialises the tests that set the process-wide log callback.
static LOG_CALLBACK: std::sync::Mutex<()> = std::sync::Mutex::new(());

thread_local! {
    static ERRORS_LOGGED_HERE: std::cell::Cell<u32> = const { std::cell::Cell::new(0) };
    static CALLS_HERE: std::cell::Cell<u32> = const { std::cell::Cell::new(0) };
    static REPLACED_INSIDE: std::cell::Cell<Option<u32>> = const { std::cell::Cell::new(None) };
}

/// A log callback that calls back into the library: a failing call, then an attempt to clear
/// itself.
extern "C" fn reentering(_: *mut std::ffi::c_void, _: u32, _: *const c_char) {
    CALLS_HERE.with(|c| c.set(c.get() + 1));
    let mut info = DpSceneInfo::default();
    // SAFETY: NULL scene on purpose; valid out-pointer.
    unsafe { dp_scene_info(null(), &mut info) };
    // SAFETY: clearing the callback takes no pointers.
    let s = unsafe { dp_set_log_callback(None, null_mut()) };
    REPLACED_INSIDE.with(|r| r.set(Some(s as u32)));
}

#[test]
fn miri_a_log_callback_that_calls_the_library_neither_recurses_nor_deadlocks() {
    let _one = LOG_CALLBACK.lock().unwrap_or_else(|e| e.into_inner());
    // SAFETY: the callback is thread-safe (thread-local state only); NULL scene on purpose.
    unsafe {
        assert_eq!(
            dp_set_log_callback(Some(reentering), null_mut()),
            DpStatus::Ok
        );
        CALLS_HERE.with(|c| c.set(0));
        let mut info = DpSceneInfo::default();
        assert_eq!(dp_scene_info(null(), &mut info), DpStatus::ErrNullArgument);
        assert_eq!(
            CALLS_HERE.with(|c| c.get()),
            1,
            "the failure inside is not logged"
        );
        assert_eq!(
            REPLACED_INSIDE.with(|r| r.get()),
            Some(DpStatus::ErrInvalidArgument as u32),
            "the callback cannot replace itself"
        );
        assert_eq!(last_error_text(), "scene is NULL", "the outer error stands");
        // Still set: the next failure reaches it again.
        assert_eq!(dp_scene_info(null(), &mut info), DpStatus::ErrNullArgument);
        assert_eq!(CALLS_HERE.with(|c| c.get()), 2);
        assert_eq!(dp_set_log_callback(None, null_mut()), DpStatus::Ok);
        assert_eq!(dp_scene_info(null(), &mut info), DpStatus::ErrNullArgument);
        assert_eq!(CALLS_HERE.with(|c| c.get()), 2, "cleared from outside");
    }
}

extern "C" fn count_errors(_: *mut std::ffi::c_void, level: u32, _: *const c_char) {
    if level == 0 {
        ERRORS_LOGGED_HERE.with(|c| c.set(c.get() + 1));
    }
}

#[test]
fn miri_size_probe_leaves_the_last_error_alone() {
    let _one = LOG_CALLBACK.lock().unwrap_or_else(|e| e.into_inner());
    // SAFETY: the tiny scene's bytes; NULL buffers on purpose; the callback is thread-safe.
    unsafe {
        let mut s = null_mut();
        assert_eq!(
            dp_scene_load_memory(TINY.as_ptr(), TINY.len(), &mut s),
            DpStatus::Ok
        );
        dp_set_log_callback(Some(count_errors), null_mut());
        let mut info = DpSceneInfo::default();
        assert_eq!(dp_scene_info(null(), &mut info), DpStatus::ErrNullArgument);
        let logged = ERRORS_LOGGED_HERE.with(|c| c.get());
        // The documented probe: NULL buffer, any capacity.
        for cap in [0, 7] {
            let mut need = 0;
            assert_eq!(
                dp_scene_export_surface_leaves(s, null(), 4, null_mut(), cap, &mut need),
                DpStatus::ErrBufferTooSmall
            );
            assert!(need > 0);
        }
        assert_eq!(
            last_error_text(),
            "scene is NULL",
            "a probe is not an error"
        );
        assert_eq!(
            ERRORS_LOGGED_HERE.with(|c| c.get()),
            logged,
            "a probe logs nothing"
        );
        // A real buffer that is too small is still an error, with its message.
        let mut one = [DpLeafInfo::default(); 1];
        let mut n = 0;
        assert_eq!(
            dp_scene_export_surface_leaves(s, null(), 4, one.as_mut_ptr(), 1, &mut n),
            DpStatus::ErrBufferTooSmall
        );
        assert!(last_error_text().contains("needed"));
        assert_eq!(ERRORS_LOGGED_HERE.with(|c| c.get()), logged + 1);
        // The probe's count (answered before the leaves are made) is the count a fill gives.
        let mut need = 0;
        let _ = dp_scene_export_surface_leaves(s, null(), 4, null_mut(), 0, &mut need);
        let mut all = vec![DpLeafInfo::default(); need];
        assert_eq!(
            dp_scene_export_surface_leaves(s, null(), 4, all.as_mut_ptr(), need, &mut n),
            DpStatus::Ok
        );
        assert_eq!(n, need);
        dp_set_log_callback(None, null_mut());
        dp_scene_free(s);
    }
}

#[test]
fn leaf_flag_constants_match_the_scene_flags() {
    use crate::scene::octree::flags;
    assert_eq!(DP_LEAF_SOLID, u32::from(flags::SOLID));
    assert_eq!(DP_LEAF_SURFACE, u32::from(flags::SURFACE));
    assert_eq!(DP_LEAF_OPEN, u32::from(flags::OPEN));
    assert_eq!(DP_LEAF_CLEAR, u32::from(flags::CLEAR));
    assert_eq!(
        DP_LEAF_SOLID | DP_LEAF_SURFACE | DP_LEAF_OPEN | DP_LEAF_CLEAR,
        u32::from(flags::ALL)
    );
    // SAFETY: the tiny scene's bytes; buffers sized as passed.
    unsafe {
        let mut s = null_mut();
        assert_eq!(
            dp_scene_load_memory(TINY.as_ptr(), TINY.len(), &mut s),
            DpStatus::Ok
        );
        let mut n = 0;
        dp_scene_export_surface_leaves(s, null(), 0, null_mut(), 0, &mut n);
        let mut leaves = vec![DpLeafInfo::default(); n];
        assert_eq!(
            dp_scene_export_surface_leaves(s, null(), 0, leaves.as_mut_ptr(), n, &mut n),
            DpStatus::Ok
        );
        assert!(
            leaves
                .iter()
                .all(|l| l.flags & DP_LEAF_SURFACE != 0 && l.flags & DP_LEAF_SOLID == 0)
        );
        dp_scene_free(s);
    }
}

#[test]
fn scene_info_is_computed_once_and_follows_set_compatibility() {
    let mut sc = crate::scene::Scene::from_bytes(TINY).unwrap();
    assert!(
        std::ptr::eq(sc.info_ref(), sc.info_ref()),
        "cached, not rescanned"
    );
    assert_eq!(sc.info_ref().actions.len(), 5);
    let n = sc.octree().leaf_count();
    sc.set_compatibility(vec!["fly".into()], &vec![0.5; n], "test".into())
        .unwrap();
    assert_eq!(sc.info().actions, ["fly"]);
    assert_eq!(sc.info().compat_source, "test");
    // Through the C ABI: the same counts on every call.
    // SAFETY: the tiny scene's bytes; out-pointers valid.
    unsafe {
        let mut s = null_mut();
        assert_eq!(
            dp_scene_load_memory(TINY.as_ptr(), TINY.len(), &mut s),
            DpStatus::Ok
        );
        let first = std::ptr::from_ref((&*s).inner.scene.info_ref());
        let mut info = DpSceneInfo {
            struct_size: std::mem::size_of::<DpSceneInfo>() as u32,
            ..Default::default()
        };
        for _ in 0..3 {
            assert_eq!(dp_scene_info(s, &mut info), DpStatus::Ok);
            assert_eq!(info.leaf_count, 148);
        }
        assert!(std::ptr::eq(first, (&*s).inner.scene.info_ref()));
        dp_scene_free(s);
    }
}

#[test]
fn miri_string_arguments_are_strict_utf8() {
    // SAFETY: the tiny scene's bytes; NUL-terminated byte strings.
    unsafe {
        let mut s = null_mut();
        assert_eq!(
            dp_scene_load_memory(TINY.as_ptr(), TINY.len(), &mut s),
            DpStatus::Ok
        );
        let mut a = 99;
        let bad = b"sw\xffim\0";
        assert_eq!(
            dp_scene_find_action(s, bad.as_ptr() as *const c_char, &mut a),
            DpStatus::ErrInvalidArgument
        );
        assert_eq!(last_error_text(), "name is not UTF-8");
        assert_eq!(a, 99);
        assert_eq!(
            dp_scene_find_action(s, c"SWIM".as_ptr(), &mut a),
            DpStatus::Ok
        );
        assert_eq!(a, 4);
        assert_eq!(
            dp_scene_find_action(s, null(), &mut a),
            DpStatus::ErrNullArgument
        );
        assert_eq!(last_error_text(), "name is NULL");
        assert_eq!(
            dp_scene_save(s, bad.as_ptr() as *const c_char),
            DpStatus::ErrInvalidArgument
        );
        assert_eq!(last_error_text(), "path is not UTF-8");
        dp_scene_free(s);
    }
}

#[test]
fn planner_mutators_take_a_mutable_handle() {
    // The signatures the header declares (`DpPlanner *` for calls that change the planner).
    let _: unsafe extern "C" fn(
        *mut DpPlanner,
        *const u32,
        usize,
        *const DpVec3,
        *const u8,
    ) -> DpStatus = dp_planner_set_story;
    let _: unsafe extern "C" fn(*mut DpPlanner, *const DpReplanRequest, *mut u64) -> DpStatus =
        dp_planner_request_replan;
    let _: unsafe extern "C" fn(*mut DpPlanner, u64) -> DpStatus = dp_planner_cancel;
    let _: unsafe extern "C" fn(*const DpPlanner, u64, *mut u32) -> DpStatus = dp_planner_poll;
}

#[test]
fn planner_params_default_is_plan_params_default() {
    let mut p = DpPlannerParams::default();
    // SAFETY: valid out-pointer.
    assert_eq!(unsafe { dp_planner_params_default(&mut p) }, DpStatus::Ok);
    assert_eq!(
        p.struct_size as usize,
        std::mem::size_of::<DpPlannerParams>()
    );
    assert_eq!((p.lambda_way, p.d_max_m, p.seed), (50.0, 250.0, 1));
    assert_eq!((p.mode, p.viewer_combine), (DpMode::Flying as u32, 0));
    assert_eq!(
        (p.deadline_ms, p.comfort_near_m, p.comfort_far_m),
        (0.0, 0.0, 0.0)
    );
    assert_eq!(
        crate::plan::PlanParams::try_from(&p).unwrap(),
        crate::plan::PlanParams::default()
    );
}

#[test]
fn replan_with_every_action_done_is_accepted_then_fails_as_invalid() {
    // SAFETY: the tiny scene's bytes; out-pointers valid; handles freed once.
    unsafe {
        let mut s = null_mut();
        assert_eq!(
            dp_scene_load_memory(TINY.as_ptr(), TINY.len(), &mut s),
            DpStatus::Ok
        );
        let mut p = null_mut();
        assert_eq!(dp_planner_create(s, null(), &mut p), DpStatus::Ok);
        dp_scene_free(s);
        let story = [4u32];
        assert_eq!(
            dp_planner_set_story(p, story.as_ptr(), 1, null(), null()),
            DpStatus::Ok
        );
        let mut r = DpReplanRequest {
            struct_size: std::mem::size_of::<DpReplanRequest>() as u32,
            actions_done: 1,
            ..Default::default()
        };
        r.pose.eye.y = crate::plan::pose::EYE_HEIGHT;
        r.pose.eye.z = 8.0;
        r.pose.orientation.w = 1.0;
        (r.pose.vfov_deg, r.pose.aspect, r.pose.near_m, r.pose.far_m) = (29.0, 1.52, 0.1, 100.0);
        let mut t = 0;
        assert_eq!(dp_planner_request_replan(p, &r, &mut t), DpStatus::Ok);
        let mut st = 0;
        assert_eq!(dp_planner_wait(p, t, 600_000, &mut st), DpStatus::Ok);
        assert_eq!(st, DpJobState::Failed as u32);
        let mut res = null_mut();
        assert_eq!(
            dp_planner_take_result(p, t, &mut res),
            DpStatus::ErrInvalidArgument
        );
        assert!(last_error_text().contains("nothing to plan"));
        assert!(res.is_null());
        dp_planner_free(p);
    }
}

/// `dp_result_length_nearest` on a straight 3 m curve: the arc length of a point beside it, the
/// optional distance, and NULL / non-finite arguments refused with the outputs untouched.
#[test]
fn miri_length_nearest_checks_its_arguments() {
    use crate::plan::bezier::Bezier;
    use glam::Vec3;
    let plan = crate::plan::Plan {
        story: Vec::new(),
        waypoints: Vec::new(),
        dropped: Vec::new(),
        curve: Bezier::new(vec![[Vec3::ZERO, Vec3::X, Vec3::X * 2.0, Vec3::X * 3.0]]),
        path: Vec::new(),
        costs: Default::default(),
        metrics: Default::default(),
        timings: Default::default(),
        deadline_hit: false,
        iterations: 0,
        pruned: 0,
        expansions: 0,
        unknown_nearby: 0,
    };
    let r = super::boundary::new_box(DpResult {
        plan: std::sync::Arc::new(plan),
    });
    let beside = DpVec3 {
        x: 1.25,
        y: 0.5,
        z: 0.0,
    };
    // SAFETY: a live result from this library; valid out-pointers; NULLs on purpose.
    unsafe {
        let (mut s, mut d) = (-1.0f32, -1.0f32);
        assert_eq!(
            dp_result_length_nearest(r, beside, &mut s, &mut d),
            DpStatus::Ok
        );
        assert!((s - 1.25).abs() < 1e-3 && (d - 0.5).abs() < 1e-3, "{s} {d}");
        assert_eq!(
            dp_result_length_nearest(r, beside, &mut s, null_mut()),
            DpStatus::Ok
        );
        let (mut s0, mut d0) = (7.0f32, 8.0f32);
        assert_eq!(
            dp_result_length_nearest(null(), beside, &mut s0, &mut d0),
            DpStatus::ErrNullArgument
        );
        assert_eq!(
            dp_result_length_nearest(r, beside, null_mut(), &mut d0),
            DpStatus::ErrNullArgument
        );
        let nan = DpVec3 {
            x: f32::NAN,
            ..beside
        };
        assert_eq!(
            dp_result_length_nearest(r, nan, &mut s0, &mut d0),
            DpStatus::ErrInvalidArgument
        );
        assert_eq!((s0, d0), (7.0, 8.0));
        dp_result_free(r);
    }
}

/// The geo calls: a scene without a frame says so and leaves outputs alone; a frame set
/// through `dp_scene_with_geo_frame` round-trips points, survives the memory format, and
/// leaves the original scene without one; every pointer and value is checked.
#[test]
fn miri_geo_frame_calls_round_trip_and_check_their_arguments() {
    const UNTOUCHED: DpGeoFrame = DpGeoFrame {
        lat_deg: -1.0,
        lon_deg: -2.0,
        height_m: -3.0,
    };
    // SAFETY: the tiny scene's bytes; every out-pointer valid or NULL on purpose; handles
    // freed once.
    unsafe {
        let mut s = null_mut();
        assert_eq!(
            dp_scene_load_memory(TINY.as_ptr(), TINY.len(), &mut s),
            DpStatus::Ok
        );
        let mut g = UNTOUCHED;
        assert_eq!(dp_scene_geo_frame(s, &mut g), DpStatus::ErrNotFound);
        assert_eq!(g, UNTOUCHED);
        assert!(last_error_text().contains("no geo frame"));
        let mut p = DpVec3d::default();
        assert_eq!(
            dp_scene_geo_to_scene(s, 60.0, 25.0, 0.0, &mut p),
            DpStatus::ErrNotFound
        );
        assert_eq!(
            dp_scene_scene_to_geo(s, DpVec3d::default(), &mut g),
            DpStatus::ErrNotFound
        );
        assert_eq!(
            dp_scene_geo_frame(null(), &mut g),
            DpStatus::ErrNullArgument
        );
        assert_eq!(dp_scene_geo_frame(s, null_mut()), DpStatus::ErrNullArgument);

        let origin = DpGeoFrame {
            lat_deg: 60.1716,
            lon_deg: 24.9441,
            height_m: 12.5,
        };
        let mut bad = origin;
        bad.lat_deg = 91.0;
        let mut geo = null_mut();
        assert_eq!(
            dp_scene_with_geo_frame(s, &bad, &mut geo),
            DpStatus::ErrInvalidArgument
        );
        assert!(last_error_text().contains("latitude 91"));
        assert!(geo.is_null());
        assert_eq!(
            dp_scene_with_geo_frame(s, &origin, null_mut()),
            DpStatus::ErrNullArgument
        );
        assert_eq!(
            dp_scene_with_geo_frame(null(), &origin, &mut geo),
            DpStatus::ErrNullArgument
        );
        assert_eq!(dp_scene_with_geo_frame(s, &origin, &mut geo), DpStatus::Ok);
        assert_eq!(dp_scene_geo_frame(s, &mut g), DpStatus::ErrNotFound);
        assert_eq!(dp_scene_geo_frame(geo, &mut g), DpStatus::Ok);
        assert_eq!(g, origin);

        // 0.001° north and east of the origin, 3 m up: about 111 m north, 55 m east.
        assert_eq!(
            dp_scene_geo_to_scene(geo, 60.1726, 24.9451, 15.5, &mut p),
            DpStatus::Ok
        );
        assert!(
            (p.y - 3.0).abs() < 1e-9 && p.x > 50.0 && p.z < -100.0,
            "{p:?}"
        );
        assert_eq!(dp_scene_scene_to_geo(geo, p, &mut g), DpStatus::Ok);
        assert!((g.lat_deg - 60.1726).abs() < 1e-9 && (g.lon_deg - 24.9451).abs() < 1e-9);
        assert!((g.height_m - 15.5).abs() < 1e-6);

        let mut q = DpVec3d {
            x: 7.0,
            y: 7.0,
            z: 7.0,
        };
        for (lat, lon, h) in [
            (f64::NAN, 0.0, 0.0),
            (0.0, 180.5, 0.0),
            (0.0, 0.0, f64::INFINITY),
        ] {
            assert_eq!(
                dp_scene_geo_to_scene(geo, lat, lon, h, &mut q),
                DpStatus::ErrInvalidArgument
            );
        }
        assert_eq!(q.x, 7.0);
        let far = DpVec3d {
            x: 2e6,
            y: 0.0,
            z: 0.0,
        };
        g = UNTOUCHED;
        assert_eq!(
            dp_scene_scene_to_geo(geo, far, &mut g),
            DpStatus::ErrInvalidArgument
        );
        let nan = DpVec3d { x: f64::NAN, ..far };
        assert_eq!(
            dp_scene_scene_to_geo(geo, nan, &mut g),
            DpStatus::ErrInvalidArgument
        );
        assert_eq!(g, UNTOUCHED);
        assert_eq!(
            dp_scene_geo_to_scene(geo, 0.0, 0.0, 0.0, null_mut()),
            DpStatus::ErrNullArgument
        );
        assert_eq!(
            dp_scene_scene_to_geo(geo, far, null_mut()),
            DpStatus::ErrNullArgument
        );

        // NULL clears the frame.
        let mut cleared = null_mut();
        assert_eq!(
            dp_scene_with_geo_frame(geo, null(), &mut cleared),
            DpStatus::Ok
        );
        assert_eq!(dp_scene_geo_frame(cleared, &mut g), DpStatus::ErrNotFound);
        dp_scene_free(cleared);
        dp_scene_free(geo);
        dp_scene_free(s);
    }
}
