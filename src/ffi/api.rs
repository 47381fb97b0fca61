//! The exported functions. Each body runs inside [`boundary`]; outputs are written last.

#[cfg(feature = "bake")]
use super::bake_status;
use super::types::*;
use super::{
    DP_ABI_VERSION, boundary, fail, last_error, plan_status, quiet, scene_status, set_log,
    status_name, write_str,
};
use crate::plan::{Creature, Mode, PlanParams, StoryStep, UserPose, ViewerCombine};
use crate::runtime::{JobError, JobState, ReplanInput, ReplanService, SharedScene, TicketError};
use crate::scene::Scene;
use glam::{Quat, Vec3};
use parking_lot::Mutex;
use std::ffi::{CStr, c_char, c_void};
use std::sync::Arc;
use std::time::Duration;

/// A loaded or baked scene. Immutable and thread-safe; planners keep it alive, so it may be
/// freed before them.
pub struct DpScene {
    inner: Arc<SharedScene>,
}

/// A planner: story, parameters and a background worker thread. All functions on it are
/// thread-safe.
pub struct DpPlanner {
    service: ReplanService,
    scene: Arc<SharedScene>,
    story: Mutex<Arc<Vec<StoryStep>>>,
    params: Arc<PlanParams>,
}

/// A finished plan. Immutable and thread-safe.
pub struct DpResult {
    plan: Arc<crate::plan::Plan>,
}

/// Longest story accepted by `dp_planner_set_story`.
pub const DP_MAX_STORY: u32 = 64;
const _: () = assert!(DP_MAX_STORY as usize == crate::plan::MAX_STORY);

macro_rules! arg {
    ($p:expr, $name:literal) => {
        // SAFETY: the caller passes NULL or a valid pointer (documented per function).
        match unsafe { $p.as_ref() } {
            Some(r) => r,
            None => return fail(DpStatus::ErrNullArgument, concat!($name, " is NULL")),
        }
    };
}

macro_rules! out {
    ($p:expr, $name:literal) => {
        if $p.is_null() {
            return fail(DpStatus::ErrNullArgument, concat!($name, " is NULL"));
        }
    };
}

macro_rules! sized {
    ($s:expr, $t:ty, $name:literal) => {
        if ($s.struct_size as usize) < std::mem::size_of::<$t>() {
            return fail(
                DpStatus::ErrInvalidArgument,
                format!(
                    concat!(
                        $name,
                        ".struct_size is {}, need {} (sizeof(",
                        stringify!($t),
                        "))"
                    ),
                    $s.struct_size,
                    std::mem::size_of::<$t>()
                ),
            );
        }
    };
}

fn v3(v: DpVec3) -> Vec3 {
    Vec3::new(v.x, v.y, v.z)
}
fn dv3(v: Vec3) -> DpVec3 {
    DpVec3 {
        x: v.x,
        y: v.y,
        z: v.z,
    }
}

fn pose_from(p: &DpPose) -> Result<UserPose, DpStatus> {
    let o = Quat::from_xyzw(
        p.orientation.x,
        p.orientation.y,
        p.orientation.z,
        p.orientation.w,
    );
    let pose = UserPose {
        eye: v3(p.eye),
        orientation: o,
        vfov_deg: p.vfov_deg,
        aspect: p.aspect,
        near: p.near_m,
        far: p.far_m,
    };
    pose.validate()
        .map_err(|e| fail(DpStatus::ErrInvalidArgument, format!("pose: {e}")))?;
    Ok(pose)
}

/// # Safety
/// `path` must be NULL or a NUL-terminated string.
unsafe fn path_arg(path: *const c_char) -> Result<std::path::PathBuf, DpStatus> {
    if path.is_null() {
        return Err(fail(DpStatus::ErrNullArgument, "path is NULL"));
    }
    // SAFETY: non-NULL, NUL-terminated per the contract.
    let s = unsafe { CStr::from_ptr(path) };
    s.to_str()
        .map(std::path::PathBuf::from)
        .map_err(|_| fail(DpStatus::ErrInvalidArgument, "path is not UTF-8"))
}

/// # Safety
/// `out` valid; `count` elements fit if `cap >= count`.
unsafe fn write_items<T: Copy>(
    items: &[T],
    out: *mut T,
    cap: usize,
    out_count: *mut usize,
) -> DpStatus {
    if out_count.is_null() {
        return fail(DpStatus::ErrNullArgument, "out_count is NULL");
    }
    if out.is_null() || cap < items.len() {
        // SAFETY: non-NULL (checked).
        unsafe { *out_count = items.len() };
        return fail(
            DpStatus::ErrBufferTooSmall,
            format!("buffer holds {cap}, {} needed", items.len()),
        );
    }
    // SAFETY: out holds at least items.len() elements (checked).
    unsafe {
        std::ptr::copy_nonoverlapping(items.as_ptr(), out, items.len());
        *out_count = items.len();
    }
    DpStatus::Ok
}

/// Frees a handle this library made with `Box::into_raw` (NULL is ignored); never unwinds.
///
/// # Safety
/// `p` is NULL or such a handle, not freed before.
unsafe fn free_box<T>(p: *mut T) {
    quiet((), || {
        if !p.is_null() {
            // SAFETY: per the contract above.
            drop(unsafe { Box::from_raw(p) });
        }
    })
}

/// A new scene handle owning `s`.
fn new_scene(s: Scene) -> *mut DpScene {
    Box::into_raw(Box::new(DpScene {
        inner: SharedScene::new(s),
    }))
}

// ---------------------------------------------------------------- version and errors

/// The ABI version this library implements (`DP_ABI_VERSION` when the header was made).
/// Thread-safe.
#[unsafe(no_mangle)]
pub extern "C" fn dp_abi_version() -> u32 {
    DP_ABI_VERSION
}

/// The library version as a static NUL-terminated string ("dragonpath 0.1.0"). Never free it.
#[unsafe(no_mangle)]
pub extern "C" fn dp_version_string() -> *const c_char {
    concat!("dragonpath ", env!("CARGO_PKG_VERSION"), "\0").as_ptr() as *const c_char
}

/// A static NUL-terminated description of a status value (unknown values included).
#[unsafe(no_mangle)]
pub extern "C" fn dp_status_string(status: u32) -> *const c_char {
    quiet(c"unknown status".as_ptr(), || {
        status_name(status).as_ptr() as *const c_char
    })
}

/// Copies the calling thread's last error message (UTF-8) into `buf` with a NUL.
/// `*out_len` receives its length without the NUL; with `cap` too small it still receives the
/// length and `DP_STATUS_ERR_BUFFER_TOO_SMALL` is returned. Does not change the last error.
///
/// # Safety
/// `buf` is NULL or valid for `cap` bytes; `out_len` is valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_last_error_message(
    buf: *mut c_char,
    cap: usize,
    out_len: *mut usize,
) -> DpStatus {
    // SAFETY: forwarded contract.
    quiet(DpStatus::ErrPanic, || unsafe {
        write_str(&last_error(), buf, cap, out_len)
    })
}

/// Sets (or clears, with NULL) the log callback. It may be called on any thread, including
/// planner worker threads, so it must be thread-safe; `userdata` is passed back unchanged.
///
/// # Safety
/// `callback` must stay callable with `userdata` until replaced.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_set_log_callback(
    callback: DpLogCallback,
    userdata: *mut c_void,
) -> DpStatus {
    boundary(|| {
        set_log(callback, userdata);
        DpStatus::Ok
    })
}

// ---------------------------------------------------------------- scenes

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
        let path = match unsafe { path_arg(path) } {
            Ok(p) => p,
            Err(s) => return s,
        };
        match Scene::load(&path) {
            Ok(s) => {
                // SAFETY: out_scene checked non-NULL.
                unsafe { *out_scene = new_scene(s) };
                DpStatus::Ok
            }
            Err(e) => fail(scene_status(&e), format!("{}: {e}", path.display())),
        }
    })
}

/// Loads a scene from `.dpscene` bytes (e.g. a StreamingAssets file read as bytes). The bytes
/// are copied; the caller keeps ownership of `data`.
///
/// # Safety
/// `data` is valid for `len` bytes; `out_scene` is valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_scene_load_memory(
    data: *const u8,
    len: usize,
    out_scene: *mut *mut DpScene,
) -> DpStatus {
    boundary(|| {
        out!(out_scene, "out_scene");
        if data.is_null() {
            return fail(DpStatus::ErrNullArgument, "data is NULL");
        }
        // SAFETY: data valid for len bytes per the contract.
        let bytes = unsafe { std::slice::from_raw_parts(data, len) };
        match Scene::from_bytes(bytes) {
            Ok(s) => {
                // SAFETY: out_scene checked non-NULL.
                unsafe { *out_scene = new_scene(s) };
                DpStatus::Ok
            }
            Err(e) => fail(scene_status(&e), e.to_string()),
        }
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
        let path = match unsafe { path_arg(path) } {
            Ok(p) => p,
            Err(st) => return st,
        };
        match s.inner.scene.save(&path) {
            Ok(()) => DpStatus::Ok,
            Err(e) => fail(scene_status(&e), e.to_string()),
        }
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

/// Fills `*out_info` (whose `struct_size` the caller sets).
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
        sized!(o, DpSceneInfo, "out_info");
        let i = s.inner.scene.info();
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
            bounds_min: DpVec3 {
                x: i.bounds_min[0],
                y: i.bounds_min[1],
                z: i.bounds_min[2],
            },
            bounds_max: DpVec3 {
                x: i.bounds_max[0],
                y: i.bounds_max[1],
                z: i.bounds_max[2],
            },
            bytes_in_memory: i.bytes_in_memory as u64,
        };
        // SAFETY: checked non-NULL and large enough.
        unsafe { *out_info = info };
        DpStatus::Ok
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
        let Some(name) = s.inner.scene.actions().get(index as usize) else {
            return fail(
                DpStatus::ErrInvalidArgument,
                format!("action {index} of {}", s.inner.scene.actions().len()),
            );
        };
        // SAFETY: forwarded contract.
        unsafe { write_str(name, buf, cap, out_len) }
    })
}

/// Finds an action by name (case-insensitive).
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
        if name.is_null() {
            return fail(DpStatus::ErrNullArgument, "name is NULL");
        }
        // SAFETY: NUL-terminated per the contract.
        let n = unsafe { CStr::from_ptr(name) }.to_string_lossy();
        match s.inner.scene.action_index(&n) {
            Some(i) => {
                // SAFETY: checked non-NULL.
                unsafe { *out_index = i as u32 };
                DpStatus::Ok
            }
            None => fail(
                DpStatus::ErrInvalidArgument,
                format!(
                    "unknown action {n:?} (the scene has {})",
                    s.inner.scene.actions().join(", ")
                ),
            ),
        }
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
        if action as usize >= sc.actions().len() {
            return fail(
                DpStatus::ErrInvalidArgument,
                format!("action {action} of {}", sc.actions().len()),
            );
        }
        let p = v3(point);
        if !p.is_finite() {
            return fail(DpStatus::ErrInvalidArgument, "point is not finite");
        }
        let Some(leaf) = sc.octree().locate(p) else {
            return fail(
                DpStatus::ErrInvalidArgument,
                format!("point {p} is outside the scene"),
            );
        };
        // SAFETY: checked non-NULL.
        unsafe { *out_value = sc.compatibility(leaf, action as usize) };
        DpStatus::Ok
    })
}

/// Exports the non-solid surface leaves (centre, size, flags, label, compatibility for
/// `action`, visibility from `pose` or −1 if `pose` is NULL) for debug overlays. Call with a
/// NULL buffer to learn the count. Rendering visibility costs a depth map per call.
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
        if action as usize >= sc.actions().len() {
            return fail(
                DpStatus::ErrInvalidArgument,
                format!("action {action} of {}", sc.actions().len()),
            );
        }
        // SAFETY: NULL or valid per the contract.
        let pose = match unsafe { pose.as_ref() }.map(pose_from).transpose() {
            Ok(p) => p,
            Err(st) => return st,
        };
        let prep = s.inner.prepared();
        let map = pose.map(|p| crate::plan::visibility::DepthMap::render_tiled(sc, prep, &p, 320));
        let o = sc.octree();
        let items: Vec<DpLeafInfo> = prep
            .surface
            .iter()
            .map(|&l| DpLeafInfo {
                center: dv3(o.leaf_center(l)),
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

/// Bake defaults: 2 m voxels, 32 m largest leaf, 1 m clearance, 100 m ceiling.
///
/// # Safety
/// `out_params` is valid.
#[cfg(feature = "bake")]
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_bake_params_default(out_params: *mut DpBakeParams) -> DpStatus {
    boundary(|| {
        out!(out_params, "out_params");
        let d = crate::bake::BakeParams::default();
        // SAFETY: checked non-NULL.
        unsafe {
            *out_params = DpBakeParams {
                struct_size: std::mem::size_of::<DpBakeParams>() as u32,
                min_voxel_m: d.min_voxel,
                max_leaf_m: d.max_leaf,
                clearance_m: d.clearance,
                ceiling_m: d.ceiling,
            }
        };
        DpStatus::Ok
    })
}

/// Bakes engine meshes into a scene on the calling thread (seconds for a campus: not on the
/// render thread). `params` may be NULL for defaults. `progress` (may be NULL) is called on
/// this thread; returning 0 cancels with `DP_STATUS_ERR_CANCELLED`. Compatibility comes from
/// the semantic prior.
///
/// # Safety
/// `mesh` and its arrays are valid for their counts; `out_scene` is valid.
#[cfg(feature = "bake")]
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
        sized!(m, DpBakeMesh, "mesh");
        let mut bp = crate::bake::BakeParams::default();
        // SAFETY: NULL or valid per the contract.
        if let Some(p) = unsafe { params.as_ref() } {
            sized!(p, DpBakeParams, "params");
            bp.min_voxel = p.min_voxel_m;
            bp.max_leaf = p.max_leaf_m;
            bp.clearance = p.clearance_m;
            bp.ceiling = p.ceiling_m;
        }
        use crate::bake::soup::{MAX_TRIANGLES, MAX_VERTICES};
        if m.vertex_count as usize > MAX_VERTICES || m.triangle_count as usize > MAX_TRIANGLES {
            return fail(
                DpStatus::ErrLimit,
                format!(
                    "{} vertices / {} triangles: at most {MAX_VERTICES} / {MAX_TRIANGLES}",
                    m.vertex_count, m.triangle_count
                ),
            );
        }
        if m.positions.is_null()
            || m.indices.is_null()
            || m.triangle_labels.is_null()
            || (m.label_count > 0 && m.label_names.is_null())
        {
            return fail(
                DpStatus::ErrNullArgument,
                "mesh.positions, indices, triangle_labels or label_names is NULL",
            );
        }
        // SAFETY: arrays valid for their counts per the contract (counts bounded above).
        let (pos, idx, lab, names) = unsafe {
            (
                std::slice::from_raw_parts(m.positions, m.vertex_count as usize * 3),
                std::slice::from_raw_parts(m.indices, m.triangle_count as usize * 3),
                std::slice::from_raw_parts(m.triangle_labels, m.triangle_count as usize),
                if m.label_count == 0 {
                    &[][..]
                } else {
                    std::slice::from_raw_parts(m.label_names, m.label_count as usize)
                },
            )
        };
        let mut soup = crate::bake::TriangleSoup::new();
        let mut map = Vec::with_capacity(names.len());
        for (i, &n) in names.iter().enumerate() {
            if n.is_null() {
                return fail(
                    DpStatus::ErrNullArgument,
                    format!("mesh.label_names[{i}] is NULL"),
                );
            }
            // SAFETY: NUL-terminated per the contract.
            let name = unsafe { CStr::from_ptr(n) }.to_string_lossy();
            match soup.label(&name) {
                Ok(id) => map.push(id),
                Err(e) => return fail(bake_status(&e), format!("label {i}: {e}")),
            }
        }
        soup.vertices = pos
            .chunks_exact(3)
            .map(|c| Vec3::new(c[0], c[1], c[2]))
            .collect();
        for (t, tri) in idx.chunks_exact(3).enumerate() {
            let Some(&l) = map.get(lab[t] as usize) else {
                return fail(
                    DpStatus::ErrInvalidArgument,
                    format!("triangle {t} has label {} of {}", lab[t], map.len()),
                );
            };
            soup.tri(tri[0], tri[1], tri[2], l);
        }
        // The caller's callback with its own userdata, on this thread.
        let mut cb = |f: f32| -> bool { progress.is_none_or(|p| p(userdata, f) != 0) };
        match crate::bake::bake(&soup, &bp, Some(&mut cb)) {
            Ok(s) => {
                // SAFETY: checked non-NULL.
                unsafe { *out_scene = new_scene(s) };
                DpStatus::Ok
            }
            Err(e) => fail(bake_status(&e), e.to_string()),
        }
    })
}

// ---------------------------------------------------------------- planners

/// The paper's defaults.
///
/// # Safety
/// `out_params` is valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_planner_params_default(out_params: *mut DpPlannerParams) -> DpStatus {
    boundary(|| {
        out!(out_params, "out_params");
        let d = PlanParams::default();
        // SAFETY: checked non-NULL.
        unsafe {
            *out_params = DpPlannerParams {
                struct_size: std::mem::size_of::<DpPlannerParams>() as u32,
                lambda_way: d.lambda_way,
                lambda_path: d.lambda_path,
                lambda_l: d.lambda_l,
                lambda_vw: d.lambda_vw,
                lambda_vp: d.lambda_vp,
                lambda_d: d.lambda_d,
                lambda_s: d.lambda_s,
                lambda_g: d.lambda_g,
                lambda_h: d.lambda_h,
                d_max_m: d.d_max,
                convergence: d.convergence,
                mode: DpMode::Flying as u32,
                seed: d.seed,
                deadline_ms: 0.0,
                comfort_near_m: 0.0,
                comfort_far_m: 0.0,
                neck_weight: d.neck_weight,
                neck_free_deg: d.neck_free_deg,
                viewer_combine: 0,
            }
        };
        DpStatus::Ok
    })
}

fn params_from(p: &DpPlannerParams) -> Result<PlanParams, DpStatus> {
    let mode = match p.mode {
        0 => Mode::Flying,
        1 => Mode::Surface,
        2 => Mode::Traditional,
        m => {
            return Err(fail(
                DpStatus::ErrInvalidArgument,
                format!("params.mode {m} is not a DpMode (0..=2)"),
            ));
        }
    };
    let viewers = match p.viewer_combine {
        0 => ViewerCombine::Best,
        1 => ViewerCombine::Mean,
        v => {
            return Err(fail(
                DpStatus::ErrInvalidArgument,
                format!("params.viewer_combine {v} is not 0 or 1"),
            ));
        }
    };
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
        ..PlanParams::default()
    };
    out.validate()
        .map_err(|e| fail(DpStatus::ErrInvalidArgument, e.to_string()))?;
    Ok(out)
}

/// Creates a planner on `scene` with its own worker thread. `params` may be NULL for the
/// defaults. The planner keeps the scene alive. Free with `dp_planner_free`.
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
        // SAFETY: NULL or valid per the contract.
        let params = match unsafe { params.as_ref() } {
            None => PlanParams::default(),
            Some(p) => {
                sized!(p, DpPlannerParams, "params");
                match params_from(p) {
                    Ok(p) => p,
                    Err(st) => return st,
                }
            }
        };
        let observer: crate::runtime::Observer = Arc::new(|t, st: &JobState| match st {
            JobState::Failed(e) => super::log(1, &format!("replan {t} failed: {e}")),
            JobState::Done(p) => super::log(
                2,
                &format!("replan {t} done in {:.1} ms", p.timings.total_ms),
            ),
            _ => {}
        });
        let service = match ReplanService::new(s.inner.clone(), Some(observer)) {
            Ok(x) => x,
            Err(e) => {
                return fail(
                    DpStatus::ErrInternal,
                    format!("cannot start the planner thread: {e}"),
                );
            }
        };
        let p = DpPlanner {
            service,
            scene: s.inner.clone(),
            story: Mutex::new(Arc::new(Vec::new())),
            params: Arc::new(params),
        };
        // SAFETY: checked non-NULL.
        unsafe { *out_planner = Box::into_raw(Box::new(p)) };
        DpStatus::Ok
    })
}

/// Cancels work in flight, joins the worker and frees the planner (NULL is ignored).
/// Result handles taken from it stay valid.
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
    planner: *const DpPlanner,
    actions: *const u32,
    count: usize,
    fixed_positions: *const DpVec3,
    fixed_mask: *const u8,
) -> DpStatus {
    boundary(|| {
        let p = arg!(planner, "planner");
        if count == 0 || count > DP_MAX_STORY as usize {
            return fail(
                DpStatus::ErrLimit,
                format!("story of {count} actions: 1..={DP_MAX_STORY} allowed"),
            );
        }
        if actions.is_null() {
            return fail(DpStatus::ErrNullArgument, "actions is NULL");
        }
        if fixed_positions.is_null() != fixed_mask.is_null() {
            return fail(
                DpStatus::ErrNullArgument,
                "fixed_positions and fixed_mask must both be NULL or both be set",
            );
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
        let names = p.scene.scene.actions();
        let mut story = Vec::with_capacity(count);
        for (i, &a) in acts.iter().enumerate() {
            let Some(name) = names.get(a as usize) else {
                return fail(
                    DpStatus::ErrInvalidArgument,
                    format!("actions[{i}] = {a}: the scene has {} actions", names.len()),
                );
            };
            let mut step = StoryStep::new(name);
            if let Some((pos, mask)) = fixed
                && mask[i] != 0
            {
                let v = v3(pos[i]);
                if !v.is_finite() {
                    return fail(
                        DpStatus::ErrInvalidArgument,
                        format!("fixed_positions[{i}] is not finite"),
                    );
                }
                step.fixed = Some(v);
            }
            story.push(step);
        }
        *p.story.lock() = Arc::new(story);
        DpStatus::Ok
    })
}

/// Queues a replan and returns at once with a ticket (never 0). A newer request supersedes an
/// unfinished older one. The request is copied. Costs microseconds: call it from the main loop.
///
/// # Safety
/// `planner` is live; `request` and `out_ticket` are valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_planner_request_replan(
    planner: *const DpPlanner,
    request: *const DpReplanRequest,
    out_ticket: *mut u64,
) -> DpStatus {
    boundary(|| {
        let p = arg!(planner, "planner");
        let r = arg!(request, "request");
        out!(out_ticket, "out_ticket");
        sized!(r, DpReplanRequest, "request");
        let pose = match pose_from(&r.pose) {
            Ok(x) => x,
            Err(st) => return st,
        };
        let creature = match r.has_creature {
            0 => None,
            1 => {
                let (pos, h) = (v3(r.creature_position), v3(r.creature_heading));
                if !(pos.is_finite() && h.is_finite()) {
                    return fail(
                        DpStatus::ErrInvalidArgument,
                        "creature position or heading is not finite",
                    );
                }
                Some(Creature {
                    position: pos,
                    heading: h,
                })
            }
            v => {
                return fail(
                    DpStatus::ErrInvalidArgument,
                    format!("has_creature is {v}, expected 0 or 1"),
                );
            }
        };
        let story = p.story.lock().clone();
        if story.is_empty() {
            return fail(
                DpStatus::ErrInvalidArgument,
                "no story: call dp_planner_set_story first",
            );
        }
        let input = ReplanInput {
            viewers: vec![pose],
            creature,
            actions_done: r.actions_done as usize,
        };
        let t = p.service.request(input, story, p.params.clone());
        // SAFETY: checked non-NULL.
        unsafe { *out_ticket = t };
        DpStatus::Ok
    })
}

fn state_code(s: &JobState) -> DpJobState {
    match s {
        JobState::Pending => DpJobState::Pending,
        JobState::Running => DpJobState::Running,
        JobState::Done(_) => DpJobState::Done,
        JobState::Failed(_) => DpJobState::Failed,
        JobState::Cancelled => DpJobState::Cancelled,
    }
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
        match p.service.poll(ticket) {
            Ok(s) => {
                // SAFETY: checked non-NULL.
                unsafe { *out_state = state_code(&s) as u32 };
                DpStatus::Ok
            }
            Err(e) => ticket_error(e, ticket),
        }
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
        match p
            .service
            .wait(ticket, Duration::from_millis(u64::from(timeout_ms)))
        {
            Ok(s) => {
                // SAFETY: checked non-NULL.
                unsafe { *out_state = state_code(&s) as u32 };
                DpStatus::Ok
            }
            Err(e) => ticket_error(e, ticket),
        }
    })
}

/// Cancels a request that has not finished (finished ones are left alone). Never blocks.
///
/// # Safety
/// `planner` is live.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_planner_cancel(planner: *const DpPlanner, ticket: u64) -> DpStatus {
    boundary(|| {
        let p = arg!(planner, "planner");
        match p.service.cancel(ticket) {
            Ok(()) => DpStatus::Ok,
            Err(e) => ticket_error(e, ticket),
        }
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
        match p.service.poll(ticket) {
            Ok(JobState::Done(plan)) => {
                // SAFETY: checked non-NULL.
                unsafe { *out_result = Box::into_raw(Box::new(DpResult { plan })) };
                DpStatus::Ok
            }
            Ok(JobState::Pending | JobState::Running) => fail(
                DpStatus::ErrNotReady,
                format!("ticket {ticket} has not finished"),
            ),
            Ok(JobState::Cancelled) => fail(
                DpStatus::ErrCancelled,
                format!("ticket {ticket} was cancelled or superseded"),
            ),
            Ok(JobState::Failed(JobError::Plan(e))) => fail(plan_status(&e), e.to_string()),
            Ok(JobState::Failed(e @ JobError::Panic(_))) => fail(DpStatus::ErrPanic, e.to_string()),
            Err(e) => ticket_error(e, ticket),
        }
    })
}

// ---------------------------------------------------------------- results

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
/// NULL `out` or too small `cap`: `DP_STATUS_ERR_BUFFER_TOO_SMALL` with `*out_count` needed.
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
            .map(|&v| dv3(v))
            .collect();
        // SAFETY: forwarded contract.
        unsafe { write_items(&pts, out, cap, out_count) }
    })
}

/// The waypoints, in story order (actions already done are not included).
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
        let w: Vec<DpWaypoint> = r
            .plan
            .waypoints
            .iter()
            .map(|w| DpWaypoint {
                position: dv3(w.position),
                action: w.action_index as u32,
                fixed: u32::from(w.fixed),
                curve_t: w.curve_t,
                compatibility: w.compatibility,
                visibility: w.visibility,
            })
            .collect();
        // SAFETY: forwarded contract.
        unsafe { write_items(&w, out, cap, out_count) }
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
        let c = &r.plan.costs;
        // SAFETY: checked non-NULL.
        unsafe {
            *out_costs = DpCostBreakdown {
                compatibility: c.compatibility,
                waypoint_visibility: c.waypoint_visibility,
                path_visibility: c.path_visibility,
                distance: c.distance,
                smoothness: c.smoothness,
                neck: c.neck,
                total: c.total,
            }
        };
        DpStatus::Ok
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
        let (m, p) = (&r.plan.metrics, &r.plan);
        // SAFETY: checked non-NULL.
        unsafe {
            *out_metrics = DpPlanMetrics {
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
                },
            }
        };
        DpStatus::Ok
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
        if !t.is_finite() {
            return fail(DpStatus::ErrInvalidArgument, "t is not finite");
        }
        let (p, d) = (r.plan.curve.eval(t), r.plan.curve.tangent(t));
        // SAFETY: checked non-NULL / NULL-tested.
        unsafe {
            *out_position = dv3(p);
            if !out_tangent.is_null() {
                *out_tangent = dv3(d);
            }
        }
        DpStatus::Ok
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
        if !s.is_finite() {
            return fail(DpStatus::ErrInvalidArgument, "s is not finite");
        }
        let c = &r.plan.curve;
        let t = c.t_at_length(s);
        // SAFETY: checked non-NULL / NULL-tested.
        unsafe {
            *out_position = dv3(c.eval(t));
            if !out_tangent.is_null() {
                *out_tangent = dv3(c.tangent(t).normalize_or_zero());
            }
        }
        DpStatus::Ok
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
        if !t.is_finite() {
            return fail(DpStatus::ErrInvalidArgument, "t is not finite");
        }
        // SAFETY: checked non-NULL.
        unsafe { *out_length = r.plan.curve.length_at(t) };
        DpStatus::Ok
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
        DpStatus::Ok
    })
}

// ---------------------------------------------------------------- location compatibility

/// 1 if this library has the learned predictor (`dp_predictor_*`, built with the `onnx`
/// feature), else 0; scenes and their semantic prior work either way. Thread-safe.
#[unsafe(no_mangle)]
pub extern "C" fn dp_has_predictor() -> u32 {
    u32::from(cfg!(feature = "onnx"))
}

#[cfg(feature = "bake")]
fn sample_to_c(s: &crate::bake::sampling::LocationSample) -> DpLocationSample {
    DpLocationSample {
        leaf: s.leaf,
        point: dv3(s.point),
        eye: dv3(s.eye),
        forward: dv3(s.forward),
        vfov_deg: crate::bake::sampling::CAMERA_FOV_Y_DEG,
    }
}

/// Checks engine-given samples against `scene` and converts them.
#[cfg(feature = "bake")]
fn samples_from_c(
    scene: &Scene,
    samples: &[DpLocationSample],
) -> Result<Vec<crate::bake::sampling::LocationSample>, DpStatus> {
    let leaves = scene.octree().leaf_count();
    samples
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let ok = [s.point, s.eye, s.forward]
                .iter()
                .all(|v| v3(*v).is_finite())
                && v3(s.forward).length() > 1e-6;
            if (s.leaf as usize) >= leaves || !ok {
                return Err(fail(
                    DpStatus::ErrInvalidArgument,
                    format!(
                        "samples[{i}]: leaf {} of {leaves}, or a non-finite point / zero forward",
                        s.leaf
                    ),
                ));
            }
            Ok(crate::bake::sampling::LocationSample {
                leaf: s.leaf,
                point: v3(s.point),
                eye: v3(s.eye),
                forward: v3(s.forward).normalize(),
            })
        })
        .collect()
}

/// Writes to `out_scene` a copy of `scene` whose compatibility is the per-leaf mean (eq. 3)
/// of `values` (`actions.len()` per location, locations in leaves `leaf_of`).
///
/// # Safety
/// `out_scene` is valid.
#[cfg(feature = "bake")]
unsafe fn scene_from_location_values(
    scene: &Scene,
    leaf_of: &[u32],
    actions: Vec<String>,
    values: &[f32],
    source: String,
    out_scene: *mut *mut DpScene,
) -> DpStatus {
    let n = scene.octree().leaf_count();
    let made = crate::bake::sampling::average_per_leaf(n, actions.len(), leaf_of, values)
        .and_then(|z| Ok(scene.with_compatibility(actions, &z, source)?));
    match made {
        Ok(new) => {
            // SAFETY: valid per the contract.
            unsafe { *out_scene = new_scene(new) };
            DpStatus::Ok
        }
        Err(e) => fail(bake_status(&e), e.to_string()),
    }
}

/// Sampled locations of every open surface leaf, `images_per_voxel` (1..=64) per finest-voxel
/// footprint (several in large leaves, never a leaf's centre), each with the camera to render
/// its location image from. Deterministic. Call with a NULL buffer to learn the count.
///
/// # Safety
/// `scene` is live; `out` NULL or valid for `cap`; `out_count` valid.
#[cfg(feature = "bake")]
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
        let sc = &s.inner.scene;
        match crate::bake::sampling::sample_locations(sc, images_per_voxel) {
            Ok(v) => {
                let items: Vec<DpLocationSample> = v.iter().map(sample_to_c).collect();
                // SAFETY: forwarded contract.
                unsafe { write_items(&items, out, cap, out_count) }
            }
            Err(e) => fail(bake_status(&e), e.to_string()),
        }
    })
}

/// Renders a location image with the built-in CPU renderer (label colours, simple shading) into
/// `out_rgb`: `width × height × 3` bytes, rows top to bottom. For engines without their own
/// render of the scene; an engine's own render is closer to what a model was trained on.
///
/// # Safety
/// `scene` live; `sample` valid; `out_rgb` valid for `cap` bytes.
#[cfg(feature = "bake")]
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
        let sample = match samples_from_c(sc, std::slice::from_ref(smp)) {
            Ok(v) => v[0],
            Err(st) => return st,
        };
        let max = crate::bake::render::MAX_SIDE;
        if width == 0 || height == 0 || width > max || height > max {
            return fail(
                DpStatus::ErrInvalidArgument,
                format!("image size {width}×{height}: each side must be 1..={max}"),
            );
        }
        let need = width as usize * height as usize * 3;
        if cap < need {
            return fail(
                DpStatus::ErrBufferTooSmall,
                format!("out_rgb holds {cap} bytes, {width}×{height} RGB needs {need}"),
            );
        }
        let mut img = vec![0u8; need];
        if let Err(e) = crate::bake::render::render_location(sc, &sample, width, height, &mut img) {
            return fail(bake_status(&e), e.to_string());
        }
        // SAFETY: valid for cap ≥ need bytes per the contract.
        unsafe { std::ptr::copy_nonoverlapping(img.as_ptr(), out_rgb, need) };
        DpStatus::Ok
    })
}

/// A new scene whose compatibility is the per-leaf mean (paper eq. 3) of per-location values
/// the engine computed itself (e.g. its own model on its own renders): `values` holds
/// `action_count` values in [0, 1] per sample, named by `action_names`; `source` (UTF-8, may
/// be NULL) is recorded as the values' provenance. Leaves without samples get 0. `scene` is
/// unchanged.
///
/// # Safety
/// `scene` live; `samples` valid for `sample_count`; `values` for `sample_count ×
/// action_count`; `action_names` for `action_count` NUL-terminated strings; `out_scene` valid.
#[cfg(feature = "bake")]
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
            return fail(
                DpStatus::ErrLimit,
                format!("{action_count} actions (1..={max_a}), {sample_count} samples (≤ {max_n})"),
            );
        }
        if (sample_count > 0 && (samples.is_null() || values.is_null())) || action_names.is_null() {
            return fail(
                DpStatus::ErrNullArgument,
                "samples, values or action_names is NULL",
            );
        }
        // SAFETY: valid for their counts per the contract (counts bounded above).
        let (smp, vals, names) = unsafe {
            (
                if sample_count == 0 {
                    &[][..]
                } else {
                    std::slice::from_raw_parts(samples, sample_count)
                },
                if sample_count == 0 {
                    &[][..]
                } else {
                    std::slice::from_raw_parts(values, sample_count * action_count as usize)
                },
                std::slice::from_raw_parts(action_names, action_count as usize),
            )
        };
        let mut actions = Vec::with_capacity(names.len());
        for (i, &n) in names.iter().enumerate() {
            if n.is_null() {
                return fail(
                    DpStatus::ErrNullArgument,
                    format!("action_names[{i}] is NULL"),
                );
            }
            // SAFETY: NUL-terminated per the contract.
            match unsafe { CStr::from_ptr(n) }.to_str() {
                Ok(a) => actions.push(a.to_string()),
                Err(_) => {
                    return fail(
                        DpStatus::ErrInvalidArgument,
                        format!("action_names[{i}] is not UTF-8"),
                    );
                }
            }
        }
        let source = if source.is_null() {
            "engine".to_string()
        } else {
            // SAFETY: NUL-terminated per the contract.
            match unsafe { CStr::from_ptr(source) }.to_str() {
                Ok(t) => format!("engine:{t}"),
                Err(_) => return fail(DpStatus::ErrInvalidArgument, "source is not UTF-8"),
            }
        };
        let leaf_of: Vec<u32> = match samples_from_c(sc, smp) {
            Ok(v) => v.iter().map(|s| s.leaf).collect(),
            Err(st) => return st,
        };
        // SAFETY: out_scene checked non-NULL.
        unsafe { scene_from_location_values(sc, &leaf_of, actions, vals, source, out_scene) }
    })
}

/// A loaded location-compatibility predictor (ONNX Runtime session). Thread-safe: calls on one
/// predictor are serialised.
#[cfg(feature = "onnx")]
pub struct DpPredictor {
    inner: Mutex<crate::bake::predict::Predictor>,
}

/// Loads a predictor: `model_path` is a full predictor (contract a: `image` float32
/// [N,3,H,W] ImageNet-normalised RGB → [N,|A|] in [0,1]) or, with `head_path` (a
/// `dragonpath train-head` file), a backbone (contract b: → [N,d] features). `ort_library`
/// is the ONNX Runtime shared library to load, or NULL for `$ORT_DYLIB_PATH`; a missing or
/// incompatible one is `DP_STATUS_ERR_UNAVAILABLE`. One ONNX Runtime per process: the first
/// library loaded stays. A full model's columns are named by its `dragonpath.actions`
/// metadata, else drink, eat, sit, sleep, swim.
///
/// # Safety
/// Paths are NUL-terminated (`head_path`, `ort_library` may be NULL); `out_predictor` valid.
#[cfg(feature = "onnx")]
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
                path_arg(model_path),
                (!head_path.is_null())
                    .then(|| path_arg(head_path))
                    .transpose(),
                (!ort_library.is_null())
                    .then(|| path_arg(ort_library))
                    .transpose(),
            )
        };
        let (model, head, lib) = match (model, head, lib) {
            (Ok(m), Ok(h), Ok(l)) => (m, h, l),
            (Err(st), _, _) | (_, Err(st), _) | (_, _, Err(st)) => return st,
        };
        let defaults: Vec<String> = crate::scene::labels::DEFAULT_ACTIONS
            .iter()
            .map(|s| s.to_string())
            .collect();
        match crate::bake::predict::Predictor::load(
            &model,
            head.as_deref(),
            lib.as_deref(),
            &defaults,
        ) {
            Ok(p) => {
                let b = Box::new(DpPredictor {
                    inner: Mutex::new(p),
                });
                // SAFETY: checked non-NULL.
                unsafe { *out_predictor = Box::into_raw(b) };
                DpStatus::Ok
            }
            Err(e) => fail(bake_status(&e), e.to_string()),
        }
    })
}

/// Frees a predictor. NULL is ignored.
///
/// # Safety
/// `predictor` is NULL or from `dp_predictor_load`, not freed before.
#[cfg(feature = "onnx")]
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_predictor_free(predictor: *mut DpPredictor) {
    // SAFETY: forwarded contract.
    unsafe { free_box(predictor) }
}

/// The model's input size in pixels and its number of actions (output columns).
///
/// # Safety
/// `predictor` live; out-pointers valid.
#[cfg(feature = "onnx")]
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
        DpStatus::Ok
    })
}

/// Checks `image_count` RGB8 images of `width × height` and returns them as one slice.
#[cfg(feature = "onnx")]
unsafe fn images_arg<'a>(
    rgb: *const u8,
    width: u32,
    height: u32,
    image_count: usize,
) -> Result<&'a [u8], DpStatus> {
    let max = crate::bake::render::MAX_SIDE;
    let max_n = crate::bake::sampling::MAX_SAMPLES;
    if width == 0 || height == 0 || width > max || height > max || image_count > max_n {
        return Err(fail(
            DpStatus::ErrInvalidArgument,
            format!("{image_count} images of {width}×{height}: sides 1..={max}, at most {max_n}"),
        ));
    }
    let Some(len) = (width as usize * height as usize * 3).checked_mul(image_count) else {
        return Err(fail(DpStatus::ErrLimit, "image bytes overflow"));
    };
    if image_count > 0 && rgb.is_null() {
        return Err(fail(DpStatus::ErrNullArgument, "rgb is NULL"));
    }
    if len == 0 {
        return Ok(&[]);
    }
    // SAFETY: valid for `len` bytes per the caller's contract.
    Ok(unsafe { std::slice::from_raw_parts(rgb, len) })
}

/// Runs the predictor on `image_count` RGB8 images of `width × height` (one after another,
/// rows top to bottom; resized to the model's input in the library) and writes
/// `image_count × action_count` values in [0, 1] to `out_values`.
///
/// # Safety
/// `predictor` live; `rgb` valid for `image_count × width × height × 3` bytes; `out_values`
/// NULL or valid for `cap` floats; `out_count` valid.
#[cfg(feature = "onnx")]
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
        let px = match unsafe { images_arg(rgb, width, height, image_count) } {
            Ok(px) => px,
            Err(st) => return st,
        };
        if image_count == 0 {
            // SAFETY: checked non-NULL.
            unsafe { *out_count = 0 };
            return DpStatus::Ok;
        }
        let mut g = p.inner.lock();
        let need = image_count * g.actions().len();
        if out_values.is_null() || cap < need {
            // SAFETY: checked non-NULL.
            unsafe { *out_count = need };
            return fail(
                DpStatus::ErrBufferTooSmall,
                format!("out_values holds {cap}, needs {need}"),
            );
        }
        match g.predict_rgb8(px, image_count, width as usize, height as usize) {
            Ok(z) => {
                // SAFETY: valid for cap ≥ need floats per the contract.
                unsafe {
                    std::ptr::copy_nonoverlapping(z.as_ptr(), out_values, z.len());
                    *out_count = z.len();
                }
                DpStatus::Ok
            }
            Err(e) => fail(bake_status(&e), e.to_string()),
        }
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
#[cfg(feature = "onnx")]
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
        // SAFETY: forwarded contract.
        let px = match unsafe { images_arg(rgb, width, height, sample_count) } {
            Ok(px) => px,
            Err(st) => return st,
        };
        if sample_count > 0 && samples.is_null() {
            return fail(DpStatus::ErrNullArgument, "samples is NULL");
        }
        let smp = if sample_count == 0 {
            &[][..]
        } else {
            // SAFETY: valid for sample_count per the contract (bounded by images_arg).
            unsafe { std::slice::from_raw_parts(samples, sample_count) }
        };
        let leaf_of: Vec<u32> = match samples_from_c(sc, smp) {
            Ok(v) => v.iter().map(|s| s.leaf).collect(),
            Err(st) => return st,
        };
        let mut g = p.inner.lock();
        let img = width as usize * height as usize * 3;
        let batch = crate::bake::predict::PredictParams::default().batch;
        let mut values = Vec::with_capacity(sample_count * g.actions().len());
        for (k, chunk) in px.chunks(img * batch).enumerate() {
            let n = chunk.len() / img;
            match g.predict_rgb8(chunk, n, width as usize, height as usize) {
                Ok(z) => values.extend(z),
                Err(e) => return fail(bake_status(&e), e.to_string()),
            }
            let done = ((k * batch + n) as f32 / sample_count as f32).min(1.0);
            if progress.is_some_and(|cb| cb(userdata, done) == 0) {
                return fail(DpStatus::ErrCancelled, "cancelled by the progress callback");
            }
        }
        let actions = g.actions().to_vec();
        // SAFETY: out_scene checked non-NULL.
        unsafe {
            scene_from_location_values(sc, &leaf_of, actions, &values, g.source.clone(), out_scene)
        }
    })
}
