//! The C ABI driven by a byte-coded sequence of calls with junk arguments: create, load,
//! request, poll, cancel, take, read, free. Only handles the sequence itself created are
//! passed (freeing one twice is the caller's bug, not ours); everything else is fair game:
//! NULLs, NaNs, bad enums, wrong struct sizes, stale tickets, tiny buffers.
#![no_main]
use dragonpath::ffi::*;
use libfuzzer_sys::fuzz_target;
use std::ptr::{null, null_mut};
use std::sync::OnceLock;

/// A tiny baked scene: a 24 m lawn with a pond.
fn scene_bytes() -> &'static [u8] {
    static B: OnceLock<Vec<u8>> = OnceLock::new();
    B.get_or_init(|| {
        use dragonpath::bake::{BakeParams, TriangleSoup, bake};
        use glam::Vec3;
        let mut soup = TriangleSoup::new();
        let g = soup.builtin("grass");
        let w = soup.builtin("water");
        soup.push_quad(
            Vec3::new(-12.0, 0.0, -12.0),
            Vec3::new(-12.0, 0.0, 12.0),
            Vec3::new(12.0, 0.0, 12.0),
            Vec3::new(12.0, 0.0, -12.0),
            g,
        );
        soup.push_quad(
            Vec3::new(2.0, 0.1, 2.0),
            Vec3::new(2.0, 0.1, 6.0),
            Vec3::new(6.0, 0.1, 6.0),
            Vec3::new(6.0, 0.1, 2.0),
            w,
        );
        bake(
            &soup,
            &BakeParams {
                min_voxel: 1.0,
                max_leaf: 8.0,
                clearance: 0.5,
                ..Default::default()
            },
            None,
        )
        .unwrap()
        .to_bytes()
    })
}

/// One of the handles (or tickets) made so far; `255` means none.
fn pick<T: Copy>(v: &[T], k: u8) -> Option<T> {
    if v.is_empty() || k == 255 {
        None
    } else {
        Some(v[k as usize % v.len()])
    }
}

struct Input<'a>(&'a [u8]);
impl Input<'_> {
    fn u8(&mut self) -> u8 {
        let (h, t) = self
            .0
            .split_first()
            .map(|(h, t)| (*h, t))
            .unwrap_or((0, &[]));
        self.0 = t;
        h
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes([self.u8(), self.u8(), self.u8(), self.u8()])
    }
    fn f32(&mut self) -> f32 {
        // Mostly sane numbers, sometimes raw bits (NaN, inf, huge).
        if self.u8() < 200 {
            (self.u8() as f32 - 128.0) * 0.25
        } else {
            f32::from_bits(self.u32())
        }
    }
    fn rest(&mut self, n: usize) -> &[u8] {
        let n = n.min(self.0.len());
        let (h, t) = self.0.split_at(n);
        self.0 = t;
        h
    }
}

fuzz_target!(|data: &[u8]| {
    let mut inp = Input(data);
    let mut scenes: Vec<*mut DpScene> = Vec::new();
    let mut planners: Vec<*mut DpPlanner> = Vec::new();
    let mut results: Vec<*mut DpResult> = Vec::new();
    let mut tickets: Vec<u64> = vec![0, 1, u64::MAX];
    for _ in 0..48 {
        if inp.0.is_empty() {
            break;
        }
        let op = inp.u8() % 14;
        // SAFETY: every pointer passed is NULL, a local, or a live handle this loop created.
        unsafe {
            match op {
                0 => {
                    let b = scene_bytes();
                    let mut s = null_mut();
                    if dp_scene_load_memory(b.as_ptr(), b.len(), &mut s) == DpStatus::Ok {
                        scenes.push(s);
                    }
                }
                1 => {
                    let n = inp.u8() as usize * 4;
                    let junk = inp.rest(n).to_vec();
                    let mut s = null_mut();
                    if dp_scene_load_memory(junk.as_ptr(), junk.len(), &mut s) == DpStatus::Ok {
                        scenes.push(s);
                    }
                }
                2 => {
                    let k = inp.u8();
                    let mut p = DpPlannerParams::default();
                    dp_planner_params_default(&mut p);
                    if inp.u8() < 64 {
                        p.mode = inp.u32();
                        p.lambda_d = inp.f32();
                        p.struct_size = inp.u8() as u32 * 4;
                    }
                    let mut pl = null_mut();
                    let sc = pick(&scenes, k).unwrap_or(null_mut());
                    if dp_planner_create(sc, &p, &mut pl) == DpStatus::Ok {
                        planners.push(pl);
                    }
                }
                3 => {
                    if let Some(pl) = pick(&planners, inp.u8()) {
                        let n = (inp.u8() % 5) as usize;
                        let acts: Vec<u32> = (0..n).map(|_| inp.u32() % 7).collect();
                        let mask: Vec<u8> = (0..n).map(|_| inp.u8() & 1).collect();
                        let pos: Vec<DpVec3> = (0..n)
                            .map(|_| DpVec3 {
                                x: inp.f32(),
                                y: inp.f32(),
                                z: inp.f32(),
                            })
                            .collect();
                        if inp.u8() & 1 == 0 {
                            dp_planner_set_story(pl, acts.as_ptr(), n, null(), null());
                        } else {
                            dp_planner_set_story(pl, acts.as_ptr(), n, pos.as_ptr(), mask.as_ptr());
                        }
                    }
                }
                4 => {
                    if let Some(pl) = pick(&planners, inp.u8()) {
                        let mut r = DpReplanRequest {
                            struct_size: std::mem::size_of::<DpReplanRequest>() as u32,
                            ..Default::default()
                        };
                        r.pose = DpPose {
                            eye: DpVec3 {
                                x: inp.f32(),
                                y: inp.f32().abs() + 1.0,
                                z: inp.f32(),
                            },
                            orientation: DpQuat {
                                x: 0.0,
                                y: inp.f32() * 0.01,
                                z: 0.0,
                                w: 1.0,
                            },
                            vfov_deg: 29.0,
                            aspect: 1.52,
                            near_m: 0.1,
                            far_m: 100.0,
                        };
                        if inp.u8() < 32 {
                            r.pose.vfov_deg = inp.f32();
                            r.has_creature = inp.u32() % 3;
                            r.actions_done = inp.u32() % 6;
                            r.struct_size = inp.u8() as u32 * 4;
                        }
                        let mut t = 0;
                        if dp_planner_request_replan(pl, &r, &mut t) == DpStatus::Ok {
                            tickets.push(t);
                        }
                    }
                }
                5 => {
                    if let (Some(pl), Some(t)) =
                        (pick(&planners, inp.u8()), pick(&tickets, inp.u8()))
                    {
                        let mut s = 0;
                        dp_planner_poll(pl, t, &mut s);
                        dp_planner_poll(pl, t, null_mut());
                    }
                }
                6 => {
                    if let (Some(pl), Some(t)) =
                        (pick(&planners, inp.u8()), pick(&tickets, inp.u8()))
                    {
                        dp_planner_cancel(pl, t);
                    }
                }
                7 => {
                    if let (Some(pl), Some(t)) =
                        (pick(&planners, inp.u8()), pick(&tickets, inp.u8()))
                    {
                        let mut s = 0;
                        dp_planner_wait(pl, t, (inp.u8() % 20) as u32, &mut s);
                        let mut r = null_mut();
                        if dp_planner_take_result(pl, t, &mut r) == DpStatus::Ok {
                            results.push(r);
                        }
                    }
                }
                8 => {
                    if let Some(r) = pick(&results, inp.u8()) {
                        let cap = (inp.u8() % 40) as usize;
                        let mut buf = vec![DpVec3::default(); cap];
                        let mut n = 0;
                        dp_result_control_points(
                            r,
                            if cap == 0 {
                                null_mut()
                            } else {
                                buf.as_mut_ptr()
                            },
                            cap,
                            &mut n,
                        );
                        let mut w = vec![DpWaypoint::default(); cap];
                        dp_result_waypoints(r, w.as_mut_ptr(), cap, &mut n);
                        let (mut p, mut d) = (DpVec3::default(), DpVec3::default());
                        dp_result_evaluate(r, inp.f32(), &mut p, &mut d);
                        dp_result_evaluate_at_length(r, inp.f32(), &mut p, null_mut());
                        let mut l = 0.0;
                        dp_result_length_at(r, inp.f32(), &mut l);
                        let mut m = DpPlanMetrics::default();
                        dp_result_metrics(r, &mut m);
                    }
                }
                9 => {
                    if let Some(s) = pick(&scenes, inp.u8()) {
                        let mut info = DpSceneInfo {
                            struct_size: inp.u8() as u32 * 4,
                            ..Default::default()
                        };
                        dp_scene_info(s, &mut info);
                        let mut z = 0.0;
                        dp_scene_compatibility_at(
                            s,
                            DpVec3 {
                                x: inp.f32(),
                                y: inp.f32(),
                                z: inp.f32(),
                            },
                            inp.u32() % 8,
                            &mut z,
                        );
                        let cap = inp.u8() as usize;
                        let mut leaves = vec![DpLeafInfo::default(); cap];
                        let mut n = 0;
                        dp_scene_export_surface_leaves(
                            s,
                            null(),
                            inp.u32() % 6,
                            leaves.as_mut_ptr(),
                            cap,
                            &mut n,
                        );
                        let mut buf = [0 as std::ffi::c_char; 8];
                        dp_scene_action_name(
                            s,
                            inp.u32() % 7,
                            buf.as_mut_ptr(),
                            (inp.u8() % 9) as usize,
                            &mut n,
                        );
                    }
                }
                10 => {
                    if !planners.is_empty() {
                        let k = inp.u8() as usize % planners.len();
                        dp_planner_free(planners.swap_remove(k));
                    }
                }
                11 => {
                    if !scenes.is_empty() {
                        let k = inp.u8() as usize % scenes.len();
                        dp_scene_free(scenes.swap_remove(k));
                    }
                }
                12 => {
                    if !results.is_empty() {
                        let k = inp.u8() as usize % results.len();
                        dp_result_free(results.swap_remove(k));
                    }
                }
                _ => {
                    let mut buf = [0 as std::ffi::c_char; 16];
                    let mut n = 0;
                    dp_last_error_message(buf.as_mut_ptr(), (inp.u8() % 17) as usize, &mut n);
                    dp_status_string(inp.u32());
                    dp_planner_poll(null(), 1, &mut 0);
                    dp_scene_info(null(), null_mut());
                }
            }
        }
    }
    // SAFETY: the live handles this run created, each freed once.
    unsafe {
        results.into_iter().for_each(|r| dp_result_free(r));
        planners.into_iter().for_each(|p| dp_planner_free(p));
        scenes.into_iter().for_each(|s| dp_scene_free(s));
    }
});
