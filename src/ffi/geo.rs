//! A `DpScene`'s geo frame: where the scene is on Earth, and conversions between WGS84
//! positions and scene coordinates in double precision (`scene::geo`).

use super::boundary::{Fallible, arg, boundary, fail, out, scene_fail};
use super::scene::{DpScene, new_scene};
use super::types::*;
use crate::scene::{GeoFrame, Scene};
use glam::DVec3;

/// The scene's geo frame, or `ErrNotFound` (with a message) for a scene without one.
fn frame_of(sc: &Scene) -> Fallible<GeoFrame> {
    sc.geo().ok_or_else(|| {
        fail(
            DpStatus::ErrNotFound,
            "the scene has no geo frame (it was not made from geographic data)",
        )
    })
}

/// A frame origin `GeoFrame::new` accepts; `ErrInvalidArgument` naming the value otherwise.
fn frame_arg(g: &DpGeoFrame) -> Fallible<GeoFrame> {
    GeoFrame::new(g.lat_deg, g.lon_deg, g.height_m).map_err(|e| scene_fail(&e))
}

/// `ErrInvalidArgument` naming the value unless latitude is in [−90, 90], longitude in
/// [−180, 180] and the height finite within ±100 km (the ranges of an origin).
fn position_arg(lat_deg: f64, lon_deg: f64, height_m: f64) -> Fallible {
    let bad = |what: String| Err(fail(DpStatus::ErrInvalidArgument, what));
    if !(lat_deg.is_finite() && (-90.0..=90.0).contains(&lat_deg)) {
        return bad(format!("latitude {lat_deg}° is not in [-90, 90]"));
    }
    if !(lon_deg.is_finite() && (-180.0..=180.0).contains(&lon_deg)) {
        return bad(format!("longitude {lon_deg}° is not in [-180, 180]"));
    }
    if !(height_m.is_finite() && height_m.abs() <= 100_000.0) {
        return bad(format!(
            "height {height_m} m is not within ±100 km of the ellipsoid"
        ));
    }
    Ok(())
}

/// The scene's geo frame: the WGS84 latitude, longitude and ellipsoidal height of scene
/// (0, 0, 0), around which the scene frame is x east, y up, z south.
/// `DP_STATUS_ERR_NOT_FOUND` for a scene not made from geographic data (`*out_frame` is then
/// untouched).
///
/// # Safety
/// `scene` is a live scene; `out_frame` is valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_scene_geo_frame(
    scene: *const DpScene,
    out_frame: *mut DpGeoFrame,
) -> DpStatus {
    boundary(|| {
        let s = arg!(scene, "scene");
        out!(out_frame, "out_frame");
        let g = frame_of(&s.inner.scene)?;
        // SAFETY: checked non-NULL.
        unsafe {
            *out_frame = DpGeoFrame {
                lat_deg: g.lat_deg,
                lon_deg: g.lon_deg,
                height_m: g.height_m,
            }
        };
        Ok(())
    })
}

/// Scene coordinates (metres; x east, y up, z south) of a WGS84 position: latitude and
/// longitude in degrees, height in metres above the ellipsoid. Horizontally the exact
/// tangent-plane east and north at the origin; `y` is the height minus the origin's.
/// `DP_STATUS_ERR_NOT_FOUND` for a scene without a geo frame; `DP_STATUS_ERR_INVALID_ARGUMENT`
/// for a latitude outside [−90, 90], a longitude outside [−180, 180] or a height that is not
/// finite or beyond ±100 km.
///
/// # Safety
/// `scene` is a live scene; `out_point` is valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_scene_geo_to_scene(
    scene: *const DpScene,
    lat_deg: f64,
    lon_deg: f64,
    height_m: f64,
    out_point: *mut DpVec3d,
) -> DpStatus {
    boundary(|| {
        let s = arg!(scene, "scene");
        out!(out_point, "out_point");
        let f = frame_of(&s.inner.scene)?;
        position_arg(lat_deg, lon_deg, height_m)?;
        let p = f.to_scene(lat_deg, lon_deg, height_m);
        // SAFETY: checked non-NULL.
        unsafe {
            *out_point = DpVec3d {
                x: p.x,
                y: p.y,
                z: p.z,
            }
        };
        Ok(())
    })
}

/// Farthest a point converted by `dp_scene_scene_to_geo` may be from the origin, metres: the
/// tangent plane is a local frame, and far beyond a scene the inversion stops meaning anything.
pub const DP_GEO_MAX_DISTANCE_M: f64 = 1_000_000.0;

/// The WGS84 position (latitude, longitude in degrees; ellipsoidal height in metres) of a scene
/// point (metres; x east, y up, z south), the inverse of `dp_scene_geo_to_scene`.
/// `DP_STATUS_ERR_NOT_FOUND` for a scene without a geo frame; `DP_STATUS_ERR_INVALID_ARGUMENT`
/// for a point that is not finite or farther than `DP_GEO_MAX_DISTANCE_M` from the origin.
///
/// # Safety
/// `scene` is a live scene; `out_geo` is valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_scene_scene_to_geo(
    scene: *const DpScene,
    point: DpVec3d,
    out_geo: *mut DpGeoFrame,
) -> DpStatus {
    boundary(|| {
        let s = arg!(scene, "scene");
        out!(out_geo, "out_geo");
        let f = frame_of(&s.inner.scene)?;
        let p = DVec3::new(point.x, point.y, point.z);
        if !(p.is_finite() && p.length() <= DP_GEO_MAX_DISTANCE_M) {
            return Err(fail(
                DpStatus::ErrInvalidArgument,
                format!(
                    "point ({}, {}, {}) is not finite or farther than {DP_GEO_MAX_DISTANCE_M} m from the origin",
                    p.x, p.y, p.z
                ),
            ));
        }
        let (lat_deg, lon_deg, height_m) = f.to_geo(p);
        // SAFETY: checked non-NULL.
        unsafe {
            *out_geo = DpGeoFrame {
                lat_deg,
                lon_deg,
                height_m,
            }
        };
        Ok(())
    })
}

/// A new scene that is `scene` with the geo frame `frame` (NULL: none), e.g. for a scene baked
/// from a mesh or a live world's snapshot whose place on Earth the app knows. `scene` itself is
/// unchanged (planners may use it); on success `*out_scene` owns the new scene (free it with
/// `dp_scene_free`), which shares the triangles. A frame outside the ranges of `DpGeoFrame` is
/// `DP_STATUS_ERR_INVALID_ARGUMENT`. Saved, a scene with a frame is format version 2.
///
/// # Safety
/// `scene` is a live scene; `frame` is NULL or valid; `out_scene` is valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_scene_with_geo_frame(
    scene: *const DpScene,
    frame: *const DpGeoFrame,
    out_scene: *mut *mut DpScene,
) -> DpStatus {
    boundary(|| {
        let s = arg!(scene, "scene");
        out!(out_scene, "out_scene");
        // SAFETY: NULL or valid per the contract.
        let geo = match unsafe { frame.as_ref() } {
            Some(g) => Some(frame_arg(g)?),
            None => None,
        };
        let new = s.inner.scene.with_geo(geo);
        // SAFETY: checked non-NULL.
        unsafe { *out_scene = new_scene(new) };
        Ok(())
    })
}
