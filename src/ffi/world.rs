//! `DpWorld`: a live scene the engine updates with spatial-mapping mesh chunks and moving
//! obstacles while planners run (cargo feature `live`, declared under `DRAGONPATH_LIVE`).
//!
//! A world is thread-safe: chunk updates from one thread (they take turns on an internal lock),
//! obstacle changes and queries from any. Planners made with `dp_planner_create_live` plan
//! each request on the world as it is when the request starts.

use super::boundary::{
    Fallible, arg, bake_fail, boundary, fail, free_box, new_box, out, sized, slice_arg,
};
use super::scene::{DpScene, new_shared};
use super::types::*;
use crate::live::{World, WorldParams};
use crate::scene::obstacle::Obstacle;
use crate::scene::{LabelId, SceneMesh};
use glam::{Quat, Vec3};
use std::sync::Arc;

/// A live world. Thread-safe; planners keep it alive.
pub struct DpWorld {
    pub(crate) inner: Arc<World>,
}

/// World defaults: a 64 × 32 × 64 m region around the origin (−32..32, −4..28, −32..32), 0.25 m
/// voxels, leaves up to 4 m, 0.5 m clearance, ceiling at 48 m, unlabelled geometry is ground.
///
/// # Safety
/// `out_params` is valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_world_params_default(out_params: *mut DpWorldParams) -> DpStatus {
    boundary(|| {
        out!(out_params, "out_params");
        let p = WorldParams::new((Vec3::new(-32.0, -4.0, -32.0), Vec3::new(32.0, 28.0, 32.0)));
        // SAFETY: checked non-NULL.
        unsafe {
            *out_params = DpWorldParams {
                struct_size: std::mem::size_of::<DpWorldParams>() as u32,
                bounds_min: p.bounds.0.into(),
                bounds_max: p.bounds.1.into(),
                min_voxel_m: p.min_voxel,
                max_leaf_m: p.max_leaf,
                clearance_m: p.clearance,
                ceiling_y_m: p.ceiling_y,
                default_label: u32::from(p.default_label),
            }
        };
        Ok(())
    })
}

/// Creates an empty world (all sky until chunks arrive). `params` may be NULL for the
/// defaults. Free with `dp_world_free`.
///
/// # Safety
/// `params` NULL or valid; `out_world` valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_world_create(
    params: *const DpWorldParams,
    out_world: *mut *mut DpWorld,
) -> DpStatus {
    boundary(|| {
        out!(out_world, "out_world");
        let mut wp = WorldParams::new((Vec3::new(-32.0, -4.0, -32.0), Vec3::new(32.0, 28.0, 32.0)));
        // SAFETY: NULL or valid per the contract.
        if let Some(p) = unsafe { params.as_ref() } {
            sized::<DpWorldParams>(p.struct_size, "params")?;
            if p.default_label > u32::from(u8::MAX) {
                return Err(fail(
                    DpStatus::ErrInvalidArgument,
                    format!("params.default_label {} is not a label", p.default_label),
                ));
            }
            wp.bounds = (Vec3::from(p.bounds_min), Vec3::from(p.bounds_max));
            wp.min_voxel = p.min_voxel_m;
            wp.max_leaf = p.max_leaf_m;
            wp.clearance = p.clearance_m;
            wp.ceiling_y = p.ceiling_y_m;
            wp.default_label = p.default_label as LabelId;
        }
        let w = World::new(wp).map_err(|e| bake_fail(&e))?;
        // SAFETY: checked non-NULL.
        unsafe { *out_world = new_box(DpWorld { inner: Arc::new(w) }) };
        Ok(())
    })
}

/// Frees a world (NULL is ignored). Planners and scene snapshots taken from it stay valid.
///
/// # Safety
/// `world` is NULL or a live world, not used by other threads during or after the call.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_world_free(world: *mut DpWorld) {
    // SAFETY: forwarded contract.
    unsafe { free_box(world) }
}

fn report(info: *mut DpUpdateInfo, r: &crate::live::UpdateReport) {
    if !info.is_null() {
        // SAFETY: non-NULL and valid per the callers' contracts.
        unsafe {
            *info = DpUpdateInfo {
                scene_version: r.version,
                nodes_rebuilt: u32::try_from(r.splice.nodes).unwrap_or(u32::MAX),
                leaves_removed: u32::try_from(r.splice.removed).unwrap_or(u32::MAX),
                leaves_inserted: u32::try_from(r.splice.inserted).unwrap_or(u32::MAX),
                update_ms: r.ms as f32,
            }
        };
    }
}

/// Adds or replaces mesh chunk `chunk_id` (the engine's id, e.g. a spatial surface's):
/// `vertex_count` positions (3 floats each, metres, scene frame), `triangle_count` triangles
/// (3 indices each), `labels` one label index per triangle or NULL for the default (255 also
/// means the default). Only the octree nodes holding a voxel the update changed are rebuilt,
/// but part of the cost follows the whole scene (`dragonpath bench --live`: 2–10 ms p50 for 8 m
/// chunks on 236,000–304,000 leaves, README); it runs on the calling thread, so call it from a worker
/// thread, not the render thread. Planners keep planning on the scene they started
/// with. `out_info` may be NULL.
///
/// # Safety
/// The arrays are valid for their counts; `out_info` NULL or valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_world_update_chunk(
    world: *mut DpWorld,
    chunk_id: u64,
    positions: *const f32,
    vertex_count: u32,
    indices: *const u32,
    triangle_count: u32,
    labels: *const u8,
    out_info: *mut DpUpdateInfo,
) -> DpStatus {
    boundary(|| {
        let w = arg!(world, "world");
        use crate::live::{MAX_CHUNK_TRIANGLES, MAX_CHUNK_VERTICES};
        if vertex_count as usize > MAX_CHUNK_VERTICES
            || triangle_count as usize > MAX_CHUNK_TRIANGLES
        {
            return Err(fail(
                DpStatus::ErrLimit,
                format!(
                    "{vertex_count} vertices / {triangle_count} triangles: a chunk has at most \
                     {MAX_CHUNK_VERTICES} / {MAX_CHUNK_TRIANGLES}"
                ),
            ));
        }
        // SAFETY: valid for their counts per the contract (counts bounded above).
        let (pos, idx) = unsafe {
            (
                slice_arg(positions, vertex_count as usize * 3, "positions")?,
                slice_arg(indices, triangle_count as usize * 3, "indices")?,
            )
        };
        let lab = if labels.is_null() {
            &[][..]
        } else {
            // SAFETY: as above.
            unsafe { slice_arg(labels, triangle_count as usize, "labels")? }
        };
        let mesh = SceneMesh {
            vertices: pos
                .chunks_exact(3)
                .map(|c| Vec3::new(c[0], c[1], c[2]))
                .collect(),
            triangles: idx.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
            labels: lab.to_vec(),
        };
        let r = w.inner.update_chunk(chunk_id, mesh).map_err(|e| {
            fail(
                super::boundary::bake_status(&e),
                format!("chunk {chunk_id}: {e}"),
            )
        })?;
        report(out_info, &r);
        Ok(())
    })
}

/// Removes mesh chunk `chunk_id`; `DP_STATUS_ERR_INVALID_ARGUMENT` if the world has none.
/// `out_info` may be NULL.
///
/// # Safety
/// `world` is live; `out_info` NULL or valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_world_remove_chunk(
    world: *mut DpWorld,
    chunk_id: u64,
    out_info: *mut DpUpdateInfo,
) -> DpStatus {
    boundary(|| {
        let w = arg!(world, "world");
        let r = w.inner.remove_chunk(chunk_id).ok_or_else(|| {
            fail(
                DpStatus::ErrInvalidArgument,
                format!("the world has no chunk {chunk_id}"),
            )
        })?;
        report(out_info, &r);
        Ok(())
    })
}

fn obstacle_from(o: &DpObstacle) -> Fallible<Obstacle> {
    sized::<DpObstacle>(o.struct_size, "obstacle")?;
    let (a, b) = (Vec3::from(o.a), Vec3::from(o.b));
    let ob = match o.kind {
        k if k == DpObstacleKind::Sphere as u32 => Obstacle::Sphere {
            center: a,
            radius: o.radius_m,
        },
        k if k == DpObstacleKind::Capsule as u32 => Obstacle::Capsule {
            a,
            b,
            radius: o.radius_m,
        },
        k if k == DpObstacleKind::Box as u32 => Obstacle::Box {
            center: a,
            half: b,
            rotation: Quat::from_xyzw(o.rotation.x, o.rotation.y, o.rotation.z, o.rotation.w),
        },
        k => {
            return Err(fail(
                DpStatus::ErrInvalidArgument,
                format!("obstacle.kind {k} is not a DpObstacleKind"),
            ));
        }
    };
    ob.validate()
        .map_err(|e| fail(DpStatus::ErrInvalidArgument, format!("obstacle: {e}")))?;
    Ok(ob)
}

/// Adds obstacle `obstacle_id` or moves it to `obstacle` (microseconds: call it every frame
/// for each pedestrian). Planners see obstacles at their next request; the leaves an obstacle
/// comes within the clearance of are neither flown through nor chosen as places. Setting an
/// obstacle to what it already is leaves the obstacle version (`dp_world_versions`) as it is.
///
/// # Safety
/// `world` is live; `obstacle` valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_world_set_obstacle(
    world: *mut DpWorld,
    obstacle_id: u64,
    obstacle: *const DpObstacle,
) -> DpStatus {
    boundary(|| {
        let w = arg!(world, "world");
        let o = arg!(obstacle, "obstacle");
        let ob = obstacle_from(o)?;
        w.inner
            .set_obstacle(obstacle_id, ob)
            .map_err(|e| bake_fail(&e))
    })
}

/// Removes obstacle `obstacle_id`; `DP_STATUS_ERR_INVALID_ARGUMENT` if there is none.
///
/// # Safety
/// `world` is live.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_world_remove_obstacle(
    world: *mut DpWorld,
    obstacle_id: u64,
) -> DpStatus {
    boundary(|| {
        let w = arg!(world, "world");
        if w.inner.remove_obstacle(obstacle_id) {
            Ok(())
        } else {
            Err(fail(
                DpStatus::ErrInvalidArgument,
                format!("the world has no obstacle {obstacle_id}"),
            ))
        }
    })
}

/// The world's scene now, as a scene handle (an immutable snapshot: later updates do not
/// change it). Free it with `dp_scene_free`; save it with `dp_scene_save`.
///
/// # Safety
/// `world` is live; `out_scene` valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_world_scene(
    world: *const DpWorld,
    out_scene: *mut *mut DpScene,
) -> DpStatus {
    boundary(|| {
        let w = arg!(world, "world");
        out!(out_scene, "out_scene");
        // SAFETY: checked non-NULL.
        unsafe { *out_scene = new_shared(w.inner.scene()) };
        Ok(())
    })
}

/// The scene version (1 for a new world, +1 per chunk update or removal) and the obstacle
/// version (1 for a new world, +1 per obstacle change): two counters, cheap to poll every
/// frame. Either out-parameter may be NULL.
///
/// # Safety
/// `world` is live; the out-parameters NULL or valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_world_versions(
    world: *const DpWorld,
    out_scene_version: *mut u64,
    out_obstacle_version: *mut u64,
) -> DpStatus {
    boundary(|| {
        let w = arg!(world, "world");
        let (sv, ov) = w.inner.versions();
        // SAFETY: NULL or valid per the contract.
        unsafe {
            if let Some(s) = out_scene_version.as_mut() {
                *s = sv;
            }
            if let Some(o) = out_obstacle_version.as_mut() {
                *o = ov;
            }
        }
        Ok(())
    })
}

/// What point `p` of the world is now, obstacles included (see `DpPointInfo`); the clearance
/// search looks at most `clearance_cap_m` metres away (≤ 0 or NaN: no search, clearance 0,
/// the cheapest query; as `dp_scene_query_point`). Scene and obstacles are read together.
/// `DP_STATUS_ERR_INVALID_ARGUMENT` for a point outside the world's root or not finite.
///
/// # Safety
/// `world` is live; `out_info` valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_world_query_point(
    world: *const DpWorld,
    p: DpVec3,
    clearance_cap_m: f32,
    out_info: *mut DpPointInfo,
) -> DpStatus {
    boundary(|| {
        let w = arg!(world, "world");
        out!(out_info, "out_info");
        let cap = if clearance_cap_m > 0.0 {
            clearance_cap_m
        } else {
            0.0
        };
        let snap = crate::runtime::SceneSource::snapshot(&*w.inner);
        let scene = &snap.scene;
        let mut info = super::scene::point_info(&scene.scene, Vec3::from(p), cap)?;
        let q = Vec3::from(p);
        let d = snap
            .obstacles
            .iter()
            .map(|o| o.distance_to_point(q))
            .fold(f32::INFINITY, f32::min);
        info.obstacle_distance_m = d;
        if d < scene.scene.clearance() {
            info.flyable = 0;
        }
        // SAFETY: checked non-NULL.
        unsafe { *out_info = info };
        Ok(())
    })
}
