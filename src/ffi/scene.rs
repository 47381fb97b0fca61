//! `DpScene`: loading, saving and querying a scene.

use super::boundary::{
    Fallible, arg, boundary, fail, free_box, new_box, out, path_arg, room, scene_fail,
    scene_status, sized, slice_arg, str_arg, write_items, write_str,
};
use super::types::*;
use crate::plan::UserPose;
use crate::runtime::SharedScene;
use crate::scene::Scene;
use glam::Vec3;
use std::ffi::c_char;
use std::sync::Arc;

/// A loaded or baked scene. Immutable and thread-safe; planners keep it alive, so it may be
/// freed before them.
pub struct DpScene {
    pub(crate) inner: Arc<SharedScene>,
}

/// A new scene handle owning `s`.
pub(crate) fn new_scene(s: Scene) -> *mut DpScene {
    new_box(DpScene {
        inner: SharedScene::new(s),
    })
}

/// A new scene handle sharing `s` (a world's snapshot).
#[cfg_attr(not(feature = "live"), allow(dead_code))]
pub(crate) fn new_shared(s: Arc<SharedScene>) -> *mut DpScene {
    new_box(DpScene { inner: s })
}

/// `DpPointInfo` of point `p` (obstacle distance +infinity); `ErrInvalidArgument` outside
/// the root.
pub(crate) fn point_info(sc: &Scene, p: Vec3, cap: f32) -> Fallible<DpPointInfo> {
    let q = sc.query_point(p, cap).ok_or_else(|| {
        fail(
            DpStatus::ErrInvalidArgument,
            format!("point {p} is not finite or outside the scene's root"),
        )
    })?;
    Ok(DpPointInfo {
        leaf: q.leaf,
        flags: u32::from(sc.octree().leaf_flags(q.leaf)),
        flyable: u32::from(q.flyable),
        label: q.label.map_or(255, u32::from),
        clearance_m: q.clearance,
        obstacle_distance_m: f32::INFINITY,
    })
}

/// What point `p` of the scene is (see `DpPointInfo`): its leaf, flags, label and the distance
/// to solid geometry, searched at most `clearance_cap_m` metres away (≤ 0 or NaN: none, the
/// cheapest query). `DP_STATUS_ERR_INVALID_ARGUMENT` outside the root or for a non-finite point.
///
/// # Safety
/// `scene` is live; `out_info` valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_scene_query_point(
    scene: *const DpScene,
    p: DpVec3,
    clearance_cap_m: f32,
    out_info: *mut DpPointInfo,
) -> DpStatus {
    boundary(|| {
        let s = arg!(scene, "scene");
        out!(out_info, "out_info");
        let cap = if clearance_cap_m > 0.0 {
            clearance_cap_m
        } else {
            0.0
        };
        let info = point_info(&s.inner.scene, Vec3::from(p), cap)?;
        // SAFETY: checked non-NULL.
        unsafe { *out_info = info };
        Ok(())
    })
}

/// The first solid leaf the segment `from`–`to` enters (`out_hit->hit` = 0 if none; parts
/// outside the root count as free). Walks leaf by leaf: cost grows with the leaves crossed.
///
/// # Safety
/// `scene` is live; `out_hit` valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_scene_first_hit(
    scene: *const DpScene,
    from: DpVec3,
    to: DpVec3,
    out_hit: *mut DpSegmentHit,
) -> DpStatus {
    boundary(|| {
        let s = arg!(scene, "scene");
        out!(out_hit, "out_hit");
        let (a, b) = (Vec3::from(from), Vec3::from(to));
        if !(a.is_finite() && b.is_finite()) {
            return Err(fail(
                DpStatus::ErrInvalidArgument,
                "from or to is not finite",
            ));
        }
        let hit = match s.inner.scene.first_solid_on_segment(a, b) {
            Some(h) => DpSegmentHit {
                hit: 1,
                point: h.point.into(),
                distance_m: h.distance,
                leaf: h.leaf,
                label: h.label.map_or(255, u32::from),
            },
            None => DpSegmentHit::default(),
        };
        // SAFETY: checked non-NULL.
        unsafe { *out_hit = hit };
        Ok(())
    })
}

/// `Ok` if `action` indexes one of the scene's actions.
pub(crate) fn check_action(sc: &Scene, action: u32) -> Fallible {
    if action as usize >= sc.actions().len() {
        return Err(fail(
            DpStatus::ErrInvalidArgument,
            format!("action {action} of {}", sc.actions().len()),
        ));
    }
    Ok(())
}

/// Loads a `.dpscene` file. On success `*out_scene` owns a new scene (free it with
/// `dp_scene_free`). Blocking I/O: call it off the render thread for big files.
///
/// # Safety
/// `path` is a NUL-terminated UTF-8 string; `out_scene` is valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_scene_load_file(
    path: *const c_char,
    out_scene: *mut *mut DpScene,
) -> DpStatus {
    boundary(|| {
        out!(out_scene, "out_scene");
        // SAFETY: forwarded contract.
        let path = unsafe { path_arg(path, "path") }?;
        let s = Scene::load(&path)
            .map_err(|e| fail(scene_status(&e), format!("{}: {e}", path.display())))?;
        // SAFETY: out_scene checked non-NULL.
        unsafe { *out_scene = new_scene(s) };
        Ok(())
    })
}

/// Loads a scene from `.dpscene` bytes (e.g. a StreamingAssets file read as bytes). The bytes
/// are copied; the caller keeps ownership of `data`. No bytes (`len` 0, `data` may then be
/// NULL, as an empty `std::vector`'s is) are `DP_STATUS_ERR_CORRUPT_DATA`, like any truncated file.
///
/// # Safety
/// `data` is valid for `len` bytes (or NULL with `len` 0); `out_scene` is valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_scene_load_memory(
    data: *const u8,
    len: usize,
    out_scene: *mut *mut DpScene,
) -> DpStatus {
    boundary(|| {
        out!(out_scene, "out_scene");
        // SAFETY: data valid for len bytes per the contract (NULL only with len 0).
        let bytes = unsafe { slice_arg(data, len, "data") }?;
        let s = Scene::from_bytes(bytes).map_err(|e| scene_fail(&e))?;
        // SAFETY: out_scene checked non-NULL.
        unsafe { *out_scene = new_scene(s) };
        Ok(())
    })
}

/// Saves a scene atomically (temporary file + rename: a crash never leaves half a file).
///
/// # Safety
/// `scene` is a live scene; `path` is a NUL-terminated UTF-8 string.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_scene_save(scene: *const DpScene, path: *const c_char) -> DpStatus {
    boundary(|| {
        let s = arg!(scene, "scene");
        // SAFETY: forwarded contract.
        let path = unsafe { path_arg(path, "path") }?;
        s.inner.scene.save(&path).map_err(|e| scene_fail(&e))
    })
}

/// Saves a scene stored by regions of about `region_size_m` metres (rounded up to a power of
/// two voxels; file version 3), atomically: the file `dp_stream_open` streams. Other builds of
/// this plugin load it whole with `dp_scene_load_file`.
///
/// # Safety
/// `scene` is a live scene; `path` is a NUL-terminated UTF-8 string.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_scene_save_regions(
    scene: *const DpScene,
    path: *const c_char,
    region_size_m: f32,
) -> DpStatus {
    boundary(|| {
        let s = arg!(scene, "scene");
        // SAFETY: forwarded contract.
        let path = unsafe { path_arg(path, "path") }?;
        if !(region_size_m.is_finite() && region_size_m > 0.0) {
            return Err(fail(
                DpStatus::ErrInvalidArgument,
                format!("region_size_m must be a positive number of metres, got {region_size_m}"),
            ));
        }
        let sc = &s.inner.scene;
        sc.check_savable().map_err(|e| scene_fail(&e))?;
        let o = sc.octree();
        let level = crate::scene::region::level_for_size(region_size_m, o.min_voxel(), o.depth());
        crate::scene::format::write_atomic(&path, &sc.part_bytes(level, 0, 1))
            .map_err(|e| scene_fail(&e))
    })
}

/// Frees a scene handle (NULL is ignored). Planners created from it keep the scene alive.
///
/// # Safety
/// `scene` is NULL or a handle from this library not yet freed.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_scene_free(scene: *mut DpScene) {
    // SAFETY: forwarded contract: NULL or a handle of this library, freed once.
    unsafe { free_box(scene) }
}

/// Fills `*out_info` (whose `struct_size` the caller sets). Cheap: the counts are computed
/// once per scene.
///
/// # Safety
/// `scene` is a live scene; `out_info` is valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_scene_info(
    scene: *const DpScene,
    out_info: *mut DpSceneInfo,
) -> DpStatus {
    boundary(|| {
        let s = arg!(scene, "scene");
        let o = arg!(out_info, "out_info");
        sized::<DpSceneInfo>(o.struct_size, "out_info")?;
        let i = s.inner.scene.info_ref();
        let info = DpSceneInfo {
            struct_size: std::mem::size_of::<DpSceneInfo>() as u32,
            leaf_count: i.leaves as u32,
            solid_count: i.solid as u32,
            surface_count: i.surface as u32,
            flyable_count: i.flyable as u32,
            triangle_count: i.triangles as u32,
            action_count: i.actions.len() as u32,
            label_count: s.inner.scene.labels().len() as u32,
            min_voxel_m: i.min_voxel,
            clearance_m: i.clearance,
            bounds_min: i.bounds_min.into(),
            bounds_max: i.bounds_max.into(),
            bytes_in_memory: i.bytes_in_memory as u64,
        };
        // SAFETY: checked non-NULL and large enough.
        unsafe { *out_info = info };
        Ok(())
    })
}

/// Copies the name of action `index` (see `DpSceneInfo::action_count`) like
/// `dp_last_error_message` does.
///
/// # Safety
/// `scene` is a live scene; `buf` is NULL or valid for `cap` bytes; `out_len` is valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_scene_action_name(
    scene: *const DpScene,
    index: u32,
    buf: *mut c_char,
    cap: usize,
    out_len: *mut usize,
) -> DpStatus {
    boundary(|| {
        let s = arg!(scene, "scene");
        check_action(&s.inner.scene, index)?;
        let name = &s.inner.scene.actions()[index as usize];
        // SAFETY: forwarded contract.
        unsafe { write_str(name, buf, cap, out_len) }
    })
}

/// Copies the name of label `index` (a `DpPointInfo::label`, `DpSegmentHit::label` or
/// `DpLeafInfo::label`) like `dp_last_error_message` does; `DP_STATUS_ERR_INVALID_ARGUMENT`
/// for an index the scene has no label for (255 is "no label").
///
/// # Safety
/// `scene` is a live scene; `buf` is NULL or valid for `cap` bytes; `out_len` is valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_scene_label_name(
    scene: *const DpScene,
    index: u32,
    buf: *mut c_char,
    cap: usize,
    out_len: *mut usize,
) -> DpStatus {
    boundary(|| {
        let s = arg!(scene, "scene");
        let labels = s.inner.scene.labels();
        let name = u8::try_from(index)
            .ok()
            .and_then(|i| labels.name(i))
            .ok_or_else(|| {
                fail(
                    DpStatus::ErrInvalidArgument,
                    format!("label {index} of {}", labels.len()),
                )
            })?;
        // SAFETY: forwarded contract.
        unsafe { write_str(name, buf, cap, out_len) }
    })
}

/// Finds an action by name (UTF-8; ASCII letters match in either case, others exactly).
///
/// # Safety
/// `scene` is a live scene; `name` is NUL-terminated; `out_index` is valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_scene_find_action(
    scene: *const DpScene,
    name: *const c_char,
    out_index: *mut u32,
) -> DpStatus {
    boundary(|| {
        let s = arg!(scene, "scene");
        out!(out_index, "out_index");
        // SAFETY: NUL-terminated per the contract.
        let n = unsafe { str_arg(name, "name") }?;
        let sc = &s.inner.scene;
        let i = sc.action_index(n).ok_or_else(|| {
            fail(
                DpStatus::ErrInvalidArgument,
                format!(
                    "unknown action {n:?} (the scene has {})",
                    sc.actions().join(", ")
                ),
            )
        })?;
        // SAFETY: checked non-NULL.
        unsafe { *out_index = i as u32 };
        Ok(())
    })
}

/// Compatibility in [0, 1] of the leaf containing `point` for `action`.
///
/// # Safety
/// `scene` is a live scene; `out_value` is valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_scene_compatibility_at(
    scene: *const DpScene,
    point: DpVec3,
    action: u32,
    out_value: *mut f32,
) -> DpStatus {
    boundary(|| {
        let s = arg!(scene, "scene");
        out!(out_value, "out_value");
        let sc = &s.inner.scene;
        check_action(sc, action)?;
        let p = Vec3::from(point);
        if !p.is_finite() {
            return Err(fail(DpStatus::ErrInvalidArgument, "point is not finite"));
        }
        let leaf = sc.octree().locate(p).ok_or_else(|| {
            fail(
                DpStatus::ErrInvalidArgument,
                format!("point {p} is outside the scene"),
            )
        })?;
        // SAFETY: checked non-NULL.
        unsafe { *out_value = sc.compatibility(leaf, action as usize) };
        Ok(())
    })
}

/// Exports the surface leaves the creature can land on (open to the sky, and clear or right
/// under a flyable leaf: where surface actions happen; fewer than `DpSceneInfo::surface_count`,
/// which counts every surface leaf) with centre, size, `DP_LEAF_*` flags, label,
/// compatibility for `action`, visibility from `pose` or −1 if `pose` is NULL) for debug
/// overlays. Call with a NULL buffer to learn the count (the probe leaves the last error
/// alone). Rendering visibility costs a depth map per call.
///
/// # Safety
/// `scene` is live; `pose` NULL or valid; `out` NULL or valid for `cap`; `out_count` valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_scene_export_surface_leaves(
    scene: *const DpScene,
    pose: *const DpPose,
    action: u32,
    out: *mut DpLeafInfo,
    cap: usize,
    out_count: *mut usize,
) -> DpStatus {
    boundary(|| {
        let s = arg!(scene, "scene");
        let sc = &s.inner.scene;
        check_action(sc, action)?;
        // SAFETY: NULL or valid per the contract.
        let pose = unsafe { pose.as_ref() }
            .map(UserPose::try_from)
            .transpose()?;
        let prep = s.inner.prepared();
        // The size probe (and a buffer too small) answered from the count, before the depth
        // map and the leaves are made: a binding probes, then fills.
        out!(out_count, "out_count");
        // SAFETY: out_count checked non-NULL.
        unsafe { room(out.is_null(), cap, prep.surface.len(), out_count) }?;
        let map = pose.map(|p| crate::plan::visibility::DepthMap::render_tiled(sc, prep, &p, 320));
        let o = sc.octree();
        let items: Vec<DpLeafInfo> = prep
            .surface
            .iter()
            .map(|&l| DpLeafInfo {
                center: o.leaf_center(l).into(),
                size_m: o.leaf_size(l),
                flags: u32::from(o.leaf_flags(l)),
                label: u32::from(o.leaf_label(l).unwrap_or(255)),
                compatibility: sc.compatibility(l, action as usize),
                visibility: map.as_ref().map_or(-1.0, |m| m.sigma(sc, l) as f32 / 16.0),
            })
            .collect();
        // SAFETY: forwarded contract.
        unsafe { write_items(&items, out, cap, out_count) }
    })
}
