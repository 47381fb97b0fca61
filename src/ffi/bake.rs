//! The bake half on `DpScene` (cargo feature `bake`, declared under `DRAGONPATH_BAKE`):
//! baking engine meshes, sampling locations, the CPU location renderer and engine-computed
//! location values.

use super::boundary::{
    Fallible, arg, bake_fail, boundary, fail, opt_str_arg, out, room, sized, slice_arg, str_arg,
    write_items,
};
use super::scene::{DpScene, new_scene};
use super::types::*;
use crate::bake::sampling::LocationSample;
use crate::scene::Scene;
use glam::Vec3;
use std::ffi::{c_char, c_void};

/// Bake defaults: 2 m voxels, 32 m largest leaf, 1 m clearance, 100 m ceiling.
///
/// # Safety
/// `out_params` is valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_bake_params_default(out_params: *mut DpBakeParams) -> DpStatus {
    boundary(|| {
        out!(out_params, "out_params");
        // SAFETY: checked non-NULL.
        unsafe { *out_params = DpBakeParams::from(&crate::bake::BakeParams::default()) };
        Ok(())
    })
}

/// Bakes engine meshes into a scene on the calling thread (seconds for a campus: not on the
/// render thread). `params` may be NULL for defaults. `progress` (may be NULL) is called on
/// this thread; returning 0 cancels with `DP_STATUS_ERR_CANCELLED`. Compatibility comes from
/// the semantic prior. Label names are UTF-8.
///
/// # Safety
/// `mesh` and its arrays are valid for their counts; `out_scene` is valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_scene_bake(
    mesh: *const DpBakeMesh,
    params: *const DpBakeParams,
    progress: DpProgressCallback,
    userdata: *mut c_void,
    out_scene: *mut *mut DpScene,
) -> DpStatus {
    boundary(|| {
        let m = arg!(mesh, "mesh");
        out!(out_scene, "out_scene");
        sized::<DpBakeMesh>(m.struct_size, "mesh")?;
        // SAFETY: NULL or valid per the contract.
        let bp = match unsafe { params.as_ref() } {
            None => crate::bake::BakeParams::default(),
            Some(p) => {
                sized::<DpBakeParams>(p.struct_size, "params")?;
                crate::bake::BakeParams::from(p)
            }
        };
        use crate::bake::soup::{MAX_TRIANGLES, MAX_VERTICES};
        if m.vertex_count as usize > MAX_VERTICES || m.triangle_count as usize > MAX_TRIANGLES {
            return Err(fail(
                DpStatus::ErrLimit,
                format!(
                    "{} vertices / {} triangles: at most {MAX_VERTICES} / {MAX_TRIANGLES}",
                    m.vertex_count, m.triangle_count
                ),
            ));
        }
        if m.positions.is_null()
            || m.indices.is_null()
            || m.triangle_labels.is_null()
            || (m.label_count > 0 && m.label_names.is_null())
        {
            return Err(fail(
                DpStatus::ErrNullArgument,
                "mesh.positions, indices, triangle_labels or label_names is NULL",
            ));
        }
        // SAFETY: arrays valid for their counts per the contract (counts bounded above).
        let (pos, idx, lab, names) = unsafe {
            (
                std::slice::from_raw_parts(m.positions, m.vertex_count as usize * 3),
                std::slice::from_raw_parts(m.indices, m.triangle_count as usize * 3),
                std::slice::from_raw_parts(m.triangle_labels, m.triangle_count as usize),
                slice_arg(m.label_names, m.label_count as usize, "mesh.label_names")?,
            )
        };
        let mut soup = crate::bake::TriangleSoup::new();
        let mut map = Vec::with_capacity(names.len());
        for (i, &n) in names.iter().enumerate() {
            // SAFETY: NULL or NUL-terminated per the contract.
            let name = unsafe { str_arg(n, format_args!("mesh.label_names[{i}]")) }?;
            let id = soup
                .label(name)
                .map_err(|e| fail(super::boundary::bake_status(&e), format!("label {i}: {e}")))?;
            map.push(id);
        }
        soup.vertices = pos
            .chunks_exact(3)
            .map(|c| Vec3::new(c[0], c[1], c[2]))
            .collect();
        for (t, tri) in idx.chunks_exact(3).enumerate() {
            let Some(&l) = map.get(lab[t] as usize) else {
                return Err(fail(
                    DpStatus::ErrInvalidArgument,
                    format!("triangle {t} has label {} of {}", lab[t], map.len()),
                ));
            };
            soup.tri(tri[0], tri[1], tri[2], l);
        }
        // The caller's callback with its own userdata, on this thread.
        let mut cb = |f: f32| -> bool { progress.is_none_or(|p| p(userdata, f) != 0) };
        let s = crate::bake::bake(&soup, &bp, Some(&mut cb)).map_err(|e| bake_fail(&e))?;
        // SAFETY: checked non-NULL.
        unsafe { *out_scene = new_scene(s) };
        Ok(())
    })
}

/// Checks engine-given samples against `scene` and converts them.
pub(crate) fn samples_from_c(
    scene: &Scene,
    samples: &[DpLocationSample],
) -> Fallible<Vec<LocationSample>> {
    let leaves = scene.octree().leaf_count();
    samples
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let (point, eye, forward) = (
                Vec3::from(s.point),
                Vec3::from(s.eye),
                Vec3::from(s.forward),
            );
            let ok = point.is_finite()
                && eye.is_finite()
                && forward.is_finite()
                && forward.length() > 1e-6;
            if (s.leaf as usize) >= leaves || !ok {
                return Err(fail(
                    DpStatus::ErrInvalidArgument,
                    format!(
                        "samples[{i}]: leaf {} of {leaves}, or a non-finite point / zero forward",
                        s.leaf
                    ),
                ));
            }
            Ok(LocationSample {
                leaf: s.leaf,
                point,
                eye,
                forward: forward.normalize(),
            })
        })
        .collect()
}

/// A copy of `scene` whose compatibility is the per-leaf mean (eq. 3) of `values`
/// (`actions.len()` per location, locations in leaves `leaf_of`), as a new handle.
pub(crate) fn scene_from_location_values(
    scene: &Scene,
    leaf_of: &[u32],
    actions: Vec<String>,
    values: &[f32],
    source: String,
) -> Fallible<*mut DpScene> {
    let n = scene.octree().leaf_count();
    crate::bake::sampling::average_per_leaf(n, actions.len(), leaf_of, values)
        .and_then(|z| Ok(scene.with_compatibility(actions, &z, source)?))
        .map(new_scene)
        .map_err(|e| bake_fail(&e))
}

/// Sampled locations of every open surface leaf, `images_per_voxel` (1..=64) per finest-voxel
/// footprint (several in large leaves, never a leaf's centre), each with the camera to render
/// its location image from. Deterministic. Call with a NULL buffer to learn the count (the
/// probe leaves the last error alone).
///
/// # Safety
/// `scene` is live; `out` NULL or valid for `cap`; `out_count` valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_scene_sample_locations(
    scene: *const DpScene,
    images_per_voxel: u32,
    out: *mut DpLocationSample,
    cap: usize,
    out_count: *mut usize,
) -> DpStatus {
    boundary(|| {
        let s = arg!(scene, "scene");
        out!(out_count, "out_count");
        use crate::bake::sampling::{MAX_PER_VOXEL, MAX_SAMPLES, sample_count};
        if (1..=MAX_PER_VOXEL).contains(&images_per_voxel) {
            let n = sample_count(&s.inner.scene, images_per_voxel);
            if n <= MAX_SAMPLES {
                // A probe (or too small a buffer) is answered from the count, without placing
                // every location and its camera (ray casts) only to throw them away.
                // SAFETY: out_count checked non-NULL.
                unsafe { room(out.is_null(), cap, n, out_count) }?;
            }
        }
        let v = crate::bake::sampling::sample_locations(&s.inner.scene, images_per_voxel)
            .map_err(|e| bake_fail(&e))?;
        let items: Vec<DpLocationSample> = v.iter().map(DpLocationSample::from).collect();
        // SAFETY: forwarded contract.
        unsafe { write_items(&items, out, cap, out_count) }
    })
}

/// Renders a location image with the built-in CPU renderer (label colours, simple shading) into
/// `out_rgb`: `width × height × 3` bytes, rows top to bottom. For engines without their own
/// render of the scene; an engine's own render is closer to what a model was trained on.
///
/// # Safety
/// `scene` live; `sample` valid; `out_rgb` valid for `cap` bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_scene_render_location(
    scene: *const DpScene,
    sample: *const DpLocationSample,
    width: u32,
    height: u32,
    out_rgb: *mut u8,
    cap: usize,
) -> DpStatus {
    boundary(|| {
        let s = arg!(scene, "scene");
        let smp = arg!(sample, "sample");
        out!(out_rgb, "out_rgb");
        let sc = &s.inner.scene;
        let sample = samples_from_c(sc, std::slice::from_ref(smp))?[0];
        let max = crate::bake::render::MAX_SIDE;
        if width == 0 || height == 0 || width > max || height > max {
            return Err(fail(
                DpStatus::ErrInvalidArgument,
                format!("image size {width}×{height}: each side must be 1..={max}"),
            ));
        }
        let need = width as usize * height as usize * 3;
        if cap < need {
            return Err(fail(
                DpStatus::ErrBufferTooSmall,
                format!("out_rgb holds {cap} bytes, {width}×{height} RGB needs {need}"),
            ));
        }
        let mut img = vec![0u8; need];
        crate::bake::render::render_location(sc, &sample, width, height, &mut img)
            .map_err(|e| bake_fail(&e))?;
        // SAFETY: valid for cap ≥ need bytes per the contract.
        unsafe { std::ptr::copy_nonoverlapping(img.as_ptr(), out_rgb, need) };
        Ok(())
    })
}

/// A new scene whose compatibility is the per-leaf mean (paper eq. 3) of per-location values
/// the engine computed itself (e.g. its own model on its own renders): `values` holds
/// `action_count` values in [0, 1] per sample, named by `action_names` (UTF-8); `source`
/// (UTF-8, may be NULL) is recorded as the values' provenance. Leaves without samples get 0.
/// `scene` is unchanged.
///
/// # Safety
/// `scene` live; `samples` valid for `sample_count`; `values` for `sample_count ×
/// action_count`; `action_names` for `action_count` NUL-terminated strings; `out_scene` valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_scene_apply_location_values(
    scene: *const DpScene,
    samples: *const DpLocationSample,
    sample_count: usize,
    values: *const f32,
    action_count: u32,
    action_names: *const *const c_char,
    source: *const c_char,
    out_scene: *mut *mut DpScene,
) -> DpStatus {
    boundary(|| {
        let s = arg!(scene, "scene");
        out!(out_scene, "out_scene");
        let sc = &s.inner.scene;
        let max_a = crate::scene::labels::MAX_ACTIONS as u32;
        let max_n = crate::bake::sampling::MAX_SAMPLES;
        if action_count == 0 || action_count > max_a || sample_count > max_n {
            return Err(fail(
                DpStatus::ErrLimit,
                format!("{action_count} actions (1..={max_a}), {sample_count} samples (≤ {max_n})"),
            ));
        }
        if (sample_count > 0 && (samples.is_null() || values.is_null())) || action_names.is_null() {
            return Err(fail(
                DpStatus::ErrNullArgument,
                "samples, values or action_names is NULL",
            ));
        }
        // SAFETY: valid for their counts per the contract (counts bounded above).
        let (smp, vals, names) = unsafe {
            (
                slice_arg(samples, sample_count, "samples")?,
                slice_arg(values, sample_count * action_count as usize, "values")?,
                slice_arg(action_names, action_count as usize, "action_names")?,
            )
        };
        let actions = names
            .iter()
            .enumerate()
            // SAFETY: NULL or NUL-terminated per the contract.
            .map(|(i, &n)| {
                unsafe { str_arg(n, format_args!("action_names[{i}]")) }.map(String::from)
            })
            .collect::<Fallible<Vec<String>>>()?;
        // SAFETY: NULL or NUL-terminated per the contract.
        let source = match unsafe { opt_str_arg(source, "source") }? {
            None => "engine".to_string(),
            Some(t) => format!("engine:{t}"),
        };
        let leaf_of: Vec<u32> = samples_from_c(sc, smp)?.iter().map(|s| s.leaf).collect();
        let new = scene_from_location_values(sc, &leaf_of, actions, vals, source)?;
        // SAFETY: out_scene checked non-NULL.
        unsafe { *out_scene = new };
        Ok(())
    })
}
