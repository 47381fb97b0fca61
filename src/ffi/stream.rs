//! `DpStream`: a scene stored by region (`dragonpath bake --region-size`, file version 3)
//! streamed around the user: only the regions within a radius of the focus the engine sets
//! are in memory, loaded on a background thread. Planners made with
//! `dp_planner_create_streaming` plan each request on the regions loaded when it starts; a
//! region not loaded is unknown space they keep out of (`DP_RESULT_UNKNOWN_NEARBY`).

use super::boundary::{arg, boundary, fail, free_box, new_box, out, path_arg, scene_status, sized};
use super::scene::{DpScene, new_shared};
use super::types::*;
use crate::runtime::SceneSource;
use crate::runtime::stream::{StreamParams, StreamingScene};
use glam::Vec3;
use std::ffi::c_char;
use std::sync::Arc;

/// A streaming scene. Thread-safe; planners keep it alive.
pub struct DpStream {
    pub(crate) inner: Arc<StreamingScene>,
}

impl From<StreamParams> for DpStreamParams {
    fn from(p: StreamParams) -> DpStreamParams {
        DpStreamParams {
            struct_size: std::mem::size_of::<DpStreamParams>() as u32,
            radius_m: p.radius_m,
            unload_margin_m: p.unload_margin_m,
            budget_bytes: p.budget_bytes,
        }
    }
}

/// Stream defaults: regions within 314 m of the focus (the planner's default D_max, 250 m, plus
/// 64 m), dropped beyond 346 m, at most 256 MiB of region data.
///
/// # Safety
/// `out_params` is valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_stream_params_default(out_params: *mut DpStreamParams) -> DpStatus {
    boundary(|| {
        out!(out_params, "out_params");
        // SAFETY: checked non-NULL.
        unsafe { *out_params = StreamParams::default().into() };
        Ok(())
    })
}

/// Opens `path` (a scene stored by region) for streaming with `params` (NULL: the defaults)
/// and starts its loading thread. The region index is read and checked now; regions load
/// after the first `dp_stream_set_focus`. A scene file without regions is
/// `DP_STATUS_ERR_INVALID_ARGUMENT` (bake it with `--region-size`); a corrupt index
/// `DP_STATUS_ERR_CORRUPT_DATA`.
///
/// # Safety
/// `path` is a NUL-terminated string; `params` NULL or valid; `out_stream` valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_stream_open(
    path: *const c_char,
    params: *const DpStreamParams,
    out_stream: *mut *mut DpStream,
) -> DpStatus {
    boundary(|| {
        out!(out_stream, "out_stream");
        // SAFETY: forwarded contract.
        let path = unsafe { path_arg(path, "path") }?;
        // SAFETY: NULL or valid per the contract.
        let p = match unsafe { params.as_ref() } {
            None => StreamParams::default(),
            Some(p) => {
                sized::<DpStreamParams>(p.struct_size, "params")?;
                StreamParams {
                    radius_m: p.radius_m,
                    unload_margin_m: p.unload_margin_m,
                    budget_bytes: p.budget_bytes,
                }
            }
        };
        let s = StreamingScene::open(&path, p)
            .map_err(|e| fail(scene_status(&e), format!("{}: {e}", path.display())))?;
        // SAFETY: checked non-NULL.
        unsafe { *out_stream = new_box(DpStream { inner: Arc::new(s) }) };
        Ok(())
    })
}

/// Frees a stream (NULL is fine). Its loading thread stops once no planner holds it; the last
/// release joins it, which waits for the pass under way (at most one snapshot build: about
/// 0.1 s on a 4-million-leaf city).
///
/// # Safety
/// `stream` is NULL or live, and not used after.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_stream_free(stream: *mut DpStream) {
    // SAFETY: forwarded contract.
    unsafe { free_box(stream) }
}

/// Moves the focus: the user's position, metres, scene frame. Cheap and non-blocking (a
/// short uncontended lock): call it every frame.
///
/// # Safety
/// `stream` is live.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_stream_set_focus(
    stream: *const DpStream,
    position: DpVec3,
) -> DpStatus {
    boundary(|| {
        let s = arg!(stream, "stream");
        let p = Vec3::from(position);
        if !p.is_finite() {
            return Err(fail(
                DpStatus::ErrInvalidArgument,
                format!("position {p} is not finite"),
            ));
        }
        s.inner.set_focus(p);
        Ok(())
    })
}

/// What the stream holds now (see `DpStreamStats`); the caller sets `out_stats->struct_size`.
///
/// # Safety
/// `stream` is live; `out_stats` valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_stream_stats(
    stream: *const DpStream,
    out_stats: *mut DpStreamStats,
) -> DpStatus {
    boundary(|| {
        let s = arg!(stream, "stream");
        let o = arg!(out_stats, "out_stats");
        sized::<DpStreamStats>(o.struct_size, "out_stats")?;
        let st = s.inner.stats();
        let mut t = st.load_ms.clone();
        t.sort_by(f32::total_cmp);
        let q = |f: f64| {
            t.get(((t.len() as f64 - 1.0) * f).round() as usize)
                .copied()
                .unwrap_or(0.0)
        };
        let stats = DpStreamStats {
            struct_size: std::mem::size_of::<DpStreamStats>() as u32,
            regions: st.regions as u32,
            resident: st.resident as u32,
            over_budget: st.over_budget as u32,
            pending: st.pending as u32,
            resident_bytes: st.resident_bytes,
            loaded_total: st.loaded_total,
            dropped_total: st.dropped_total,
            version: st.version,
            load_ms_p50: q(0.5),
            load_ms_p95: q(0.95),
            load_ms_max: q(1.0),
            load_errors: st.load_errors as u32,
        };
        // SAFETY: checked non-NULL and large enough.
        unsafe { *out_stats = stats };
        Ok(())
    })
}

/// Waits up to `timeout_ms` until every region within the radius of the last focus is
/// loaded (or left out for the budget) and published; `*out_settled` is 1 if it got there,
/// else 0. For tests and tools: blocks the calling thread, which an engine never needs.
///
/// # Safety
/// `stream` is live; `out_settled` valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_stream_wait_settled(
    stream: *const DpStream,
    timeout_ms: u32,
    out_settled: *mut u32,
) -> DpStatus {
    boundary(|| {
        let s = arg!(stream, "stream");
        out!(out_settled, "out_settled");
        let done = s
            .inner
            .wait_settled(std::time::Duration::from_millis(u64::from(timeout_ms)));
        // SAFETY: checked non-NULL.
        unsafe { *out_settled = u32::from(done) };
        Ok(())
    })
}

/// The loaded part of the scene now, as a scene handle (an immutable snapshot: regions not
/// loaded are solid leaves). Free it with `dp_scene_free`.
///
/// # Safety
/// `stream` is live; `out_scene` valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_stream_scene(
    stream: *const DpStream,
    out_scene: *mut *mut DpScene,
) -> DpStatus {
    boundary(|| {
        let s = arg!(stream, "stream");
        out!(out_scene, "out_scene");
        // SAFETY: checked non-NULL.
        unsafe { *out_scene = new_shared(s.inner.snapshot().scene) };
        Ok(())
    })
}
