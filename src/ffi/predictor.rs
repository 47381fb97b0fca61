//! `DpPredictor`: the learned location-compatibility predictor on ONNX Runtime (cargo feature
//! `onnx`, declared under `DRAGONPATH_ONNX`), and scenes made from its predictions.

use super::bake::{samples_from_c, scene_from_location_values};
use super::boundary::{
    Fallible, arg, bake_fail, boundary, fail, free_box, new_box, opt_str_arg, out, path_arg, room,
    slice_arg, write_str,
};
use super::scene::DpScene;
use super::types::*;
use parking_lot::Mutex;
use std::ffi::{c_char, c_void};

/// A loaded location-compatibility predictor (ONNX Runtime session). Thread-safe: calls on one
/// predictor are serialised.
pub struct DpPredictor {
    inner: Mutex<crate::bake::predict::Predictor>,
}

/// Loads a predictor: `model_path` is a full predictor (contract a: `image` float32
/// [N,3,H,W] ImageNet-normalised RGB → [N,|A|] in [0,1]) or, with `head_path` (a
/// `dragonpath train-head` file), a backbone (contract b: → [N,d] features). `ort_library`
/// is the ONNX Runtime shared library to load, or NULL for `$ORT_DYLIB_PATH`; a missing or
/// incompatible one is `DP_STATUS_ERR_UNAVAILABLE`. One ONNX Runtime per process: the first
/// library loaded stays. A full model's columns are named by its `dragonpath.actions`
/// metadata, else drink, eat, sit, sleep, swim. Paths are UTF-8.
///
/// # Safety
/// Paths are NUL-terminated (`head_path`, `ort_library` may be NULL); `out_predictor` valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_predictor_load(
    model_path: *const c_char,
    head_path: *const c_char,
    ort_library: *const c_char,
    out_predictor: *mut *mut DpPredictor,
) -> DpStatus {
    boundary(|| {
        out!(out_predictor, "out_predictor");
        // SAFETY: NUL-terminated or NULL per the contract.
        let (model, head, lib) = unsafe {
            (
                path_arg(model_path, "model_path")?,
                opt_str_arg(head_path, "head_path")?.map(std::path::Path::new),
                opt_str_arg(ort_library, "ort_library")?.map(std::path::Path::new),
            )
        };
        let defaults: Vec<String> = crate::scene::labels::DEFAULT_ACTIONS
            .iter()
            .map(|s| s.to_string())
            .collect();
        let p = crate::bake::predict::Predictor::load(&model, head, lib, &defaults)
            .map_err(|e| bake_fail(&e))?;
        // SAFETY: checked non-NULL.
        unsafe {
            *out_predictor = new_box(DpPredictor {
                inner: Mutex::new(p),
            })
        };
        Ok(())
    })
}

/// Frees a predictor. NULL is ignored.
///
/// # Safety
/// `predictor` is NULL or from `dp_predictor_load`, not freed before.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_predictor_free(predictor: *mut DpPredictor) {
    // SAFETY: forwarded contract.
    unsafe { free_box(predictor) }
}

/// The model's input size in pixels and its number of actions (output columns).
///
/// # Safety
/// `predictor` live; out-pointers valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_predictor_info(
    predictor: *const DpPredictor,
    out_width: *mut u32,
    out_height: *mut u32,
    out_action_count: *mut u32,
) -> DpStatus {
    boundary(|| {
        let p = arg!(predictor, "predictor");
        out!(out_width, "out_width");
        out!(out_height, "out_height");
        out!(out_action_count, "out_action_count");
        let g = p.inner.lock();
        let (w, h) = g.input_size();
        // SAFETY: checked non-NULL.
        unsafe {
            *out_width = w as u32;
            *out_height = h as u32;
            *out_action_count = g.actions().len() as u32;
        }
        Ok(())
    })
}

/// Copies the name of output column `index` (below `dp_predictor_info`'s action count) like
/// `dp_last_error_message` does: the names `dp_scene_predict` gives the scene's actions, for
/// an engine that predicts in batches itself and applies the values with
/// `dp_scene_apply_location_values`.
///
/// # Safety
/// `predictor` live; `buf` NULL or valid for `cap` bytes; `out_len` valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_predictor_action_name(
    predictor: *const DpPredictor,
    index: u32,
    buf: *mut c_char,
    cap: usize,
    out_len: *mut usize,
) -> DpStatus {
    boundary(|| {
        let p = arg!(predictor, "predictor");
        let g = p.inner.lock();
        let n = g.actions().len();
        let name = g.actions().get(index as usize).ok_or_else(|| {
            fail(
                DpStatus::ErrInvalidArgument,
                format!("action {index}: the predictor has {n}"),
            )
        })?;
        // SAFETY: forwarded contract.
        unsafe { write_str(name, buf, cap, out_len) }
    })
}

/// Copies the predictor's provenance (model file name and checksum, and the head's) like
/// `dp_last_error_message` does: what `dp_scene_predict` records in the scene. Pass it as
/// `source` to `dp_scene_apply_location_values` when the engine ran this predictor in batches
/// itself; the scene then records it behind `engine:`.
///
/// # Safety
/// `predictor` live; `buf` NULL or valid for `cap` bytes; `out_len` valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_predictor_source(
    predictor: *const DpPredictor,
    buf: *mut c_char,
    cap: usize,
    out_len: *mut usize,
) -> DpStatus {
    boundary(|| {
        let p = arg!(predictor, "predictor");
        let g = p.inner.lock();
        // SAFETY: forwarded contract.
        unsafe { write_str(&g.source, buf, cap, out_len) }
    })
}

/// Checks `image_count` RGB8 images of `width × height` and returns them as one slice.
///
/// # Safety
/// `rgb` is NULL or valid for `image_count × width × height × 3` bytes.
unsafe fn images_arg<'a>(
    rgb: *const u8,
    width: u32,
    height: u32,
    image_count: usize,
) -> Fallible<&'a [u8]> {
    let max = crate::bake::render::MAX_SIDE;
    let max_n = crate::bake::sampling::MAX_SAMPLES;
    if width == 0 || height == 0 || width > max || height > max || image_count > max_n {
        return Err(fail(
            DpStatus::ErrInvalidArgument,
            format!("{image_count} images of {width}×{height}: sides 1..={max}, at most {max_n}"),
        ));
    }
    let len = (width as usize * height as usize * 3)
        .checked_mul(image_count)
        .ok_or_else(|| fail(DpStatus::ErrLimit, "image bytes overflow"))?;
    // SAFETY: valid for `len` bytes per the contract.
    unsafe { slice_arg(rgb, len, "rgb") }
}

/// Runs the predictor on `image_count` RGB8 images of `width × height` (one after another,
/// rows top to bottom; resized to the model's input in the library) and writes
/// `image_count × action_count` values in [0, 1] to `out_values`. A NULL `out_values` is the
/// size probe (`*out_count` = values needed, the last error left alone); zero images is OK
/// with count 0.
///
/// # Safety
/// `predictor` live; `rgb` valid for `image_count × width × height × 3` bytes; `out_values`
/// NULL or valid for `cap` floats; `out_count` valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_predictor_predict(
    predictor: *const DpPredictor,
    rgb: *const u8,
    width: u32,
    height: u32,
    image_count: usize,
    out_values: *mut f32,
    cap: usize,
    out_count: *mut usize,
) -> DpStatus {
    boundary(|| {
        let p = arg!(predictor, "predictor");
        out!(out_count, "out_count");
        // SAFETY: forwarded contract.
        let px = unsafe { images_arg(rgb, width, height, image_count) }?;
        if image_count == 0 {
            // SAFETY: checked non-NULL.
            unsafe { *out_count = 0 };
            return Ok(());
        }
        let mut g = p.inner.lock();
        let need = image_count * g.actions().len();
        // SAFETY: out_count checked non-NULL.
        unsafe { room(out_values.is_null(), cap, need, out_count) }?;
        let z = g
            .predict_rgb8(px, image_count, width as usize, height as usize)
            .map_err(|e| bake_fail(&e))?;
        // SAFETY: valid for cap ≥ need floats per the contract.
        unsafe {
            std::ptr::copy_nonoverlapping(z.as_ptr(), out_values, z.len());
            *out_count = z.len();
        }
        Ok(())
    })
}

/// A new scene whose compatibility comes from the predictor (paper section 4): the engine
/// rendered one RGB8 image of `width × height` per sample (from `dp_scene_sample_locations`,
/// in that order); they run in batches and each leaf gets the mean over its samples (eq. 3).
/// The new scene records the model's name and hash. Runs on the calling thread; `progress`
/// (may be NULL) is called after each batch, returning 0 cancels. `scene` is unchanged.
///
/// # Safety
/// `scene`, `predictor` live; `samples` valid for `sample_count`; `rgb` for `sample_count ×
/// width × height × 3` bytes; `out_scene` valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_scene_predict(
    scene: *const DpScene,
    predictor: *const DpPredictor,
    samples: *const DpLocationSample,
    sample_count: usize,
    rgb: *const u8,
    width: u32,
    height: u32,
    progress: DpProgressCallback,
    userdata: *mut c_void,
    out_scene: *mut *mut DpScene,
) -> DpStatus {
    boundary(|| {
        let s = arg!(scene, "scene");
        let p = arg!(predictor, "predictor");
        out!(out_scene, "out_scene");
        let sc = &s.inner.scene;
        // SAFETY: forwarded contract (sample_count bounded by images_arg).
        let (px, smp) = unsafe {
            (
                images_arg(rgb, width, height, sample_count)?,
                slice_arg(samples, sample_count, "samples")?,
            )
        };
        let leaf_of: Vec<u32> = samples_from_c(sc, smp)?.iter().map(|s| s.leaf).collect();
        let mut g = p.inner.lock();
        let img = width as usize * height as usize * 3;
        let batch = crate::bake::predict::PredictParams::default().batch;
        let mut values = Vec::with_capacity(sample_count * g.actions().len());
        for (k, chunk) in px.chunks(img * batch).enumerate() {
            let n = chunk.len() / img;
            let z = g
                .predict_rgb8(chunk, n, width as usize, height as usize)
                .map_err(|e| bake_fail(&e))?;
            values.extend(z);
            let done = ((k * batch + n) as f32 / sample_count as f32).min(1.0);
            if progress.is_some_and(|cb| cb(userdata, done) == 0) {
                return Err(fail(
                    DpStatus::ErrCancelled,
                    "cancelled by the progress callback",
                ));
            }
        }
        let actions = g.actions().to_vec();
        let new = scene_from_location_values(sc, &leaf_of, actions, &values, g.source.clone())?;
        // SAFETY: out_scene checked non-NULL.
        unsafe { *out_scene = new };
        Ok(())
    })
}
