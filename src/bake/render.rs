//! The built-in location renderer: ray-casts the labelled scene from a location camera into an
//! RGB8 image (a colour per label, Lambert shading under a fixed sun, a sky gradient), for the
//! CLI and the demo where no engine renders the location images.

use super::sampling::{CAMERA_FOV_Y_DEG, LocationSample};
use crate::bake::BakeError;
use crate::scene::{LabelId, Scene};
use glam::Vec3;
use parry3d::query::{Ray, RayCast};

/// Farthest a location camera sees, metres.
pub const MAX_VIEW_DISTANCE: f32 = 500.0;
/// Largest image side the renderer accepts, pixels.
pub const MAX_SIDE: u32 = 4096;

/// Base colour of a label (sRGB, 0–255): the built-in labels look like what they name; other
/// labels get a stable colour from their name.
pub fn label_colour(name: &str) -> [u8; 3] {
    match name {
        "ground" => [150, 120, 85],
        "grass" => [80, 150, 60],
        "water" => [40, 90, 170],
        "tree" => [35, 95, 40],
        "building" => [175, 170, 160],
        "road" => [90, 90, 95],
        "rock" => [120, 115, 110],
        other => {
            let h = crc32fast::hash(other.as_bytes()).to_le_bytes();
            [64 + h[0] / 2, 64 + h[1] / 2, 64 + h[2] / 2]
        }
    }
}

/// Renders `sample`'s view into `out` (`w × h × 3` bytes, rows top to bottom, RGB).
///
/// # Errors
/// A side of 0 or over [`MAX_SIDE`], or `out` of the wrong length.
pub fn render_location(
    scene: &Scene,
    sample: &LocationSample,
    w: u32,
    h: u32,
    out: &mut [u8],
) -> Result<(), BakeError> {
    if w == 0 || h == 0 || w > MAX_SIDE || h > MAX_SIDE {
        return Err(BakeError::Invalid(format!(
            "image size {w}×{h}: each side must be 1..={MAX_SIDE}"
        )));
    }
    if out.len() != w as usize * h as usize * 3 {
        return Err(BakeError::Invalid(format!(
            "image buffer of {} bytes for {w}×{h} RGB",
            out.len()
        )));
    }
    let colours: Vec<[f32; 3]> = scene
        .labels()
        .names()
        .iter()
        .map(|n| label_colour(n).map(f32::from))
        .collect();
    let mesh = scene.exact_mesh();
    let sun = Vec3::new(0.4, 0.8, 0.3).normalize();
    let f = sample.forward.normalize_or(Vec3::NEG_Z);
    let right = f.cross(Vec3::Y).normalize_or(Vec3::X);
    let up = right.cross(f);
    let tan = (CAMERA_FOV_Y_DEG.to_radians() * 0.5).tan();
    let aspect = w as f32 / h as f32;
    for (py, row) in out.chunks_exact_mut(w as usize * 3).enumerate() {
        let sy = (1.0 - 2.0 * (py as f32 + 0.5) / h as f32) * tan;
        for (px, pixel) in row.chunks_exact_mut(3).enumerate() {
            let sx = (2.0 * (px as f32 + 0.5) / w as f32 - 1.0) * tan * aspect;
            let dir = (f + right * sx + up * sy).normalize();
            let hit = mesh.and_then(|m| {
                m.cast_local_ray_and_get_normal(&Ray::new(sample.eye, dir), MAX_VIEW_DISTANCE, true)
            });
            let rgb = match hit {
                Some(hit) => {
                    let tri = hit.subshape;
                    let label: LabelId =
                        scene.mesh().labels.get(tri as usize).copied().unwrap_or(0);
                    let base = colours.get(label as usize).copied().unwrap_or([128.0; 3]);
                    // Both sides of a triangle are lit alike: soups need not be oriented.
                    let n = if hit.normal.dot(dir) > 0.0 {
                        -hit.normal
                    } else {
                        hit.normal
                    };
                    let light = 0.4 + 0.6 * n.dot(sun).max(0.0);
                    base.map(|c| c * light)
                }
                None => {
                    let t = dir.y.clamp(0.0, 1.0);
                    [150.0 - 70.0 * t, 190.0 - 50.0 * t, 235.0 - 10.0 * t]
                }
            };
            for (p, c) in pixel.iter_mut().zip(rgb) {
                *p = c.round().clamp(0.0, 255.0) as u8;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bake::soup::TriangleSoup;
    use crate::bake::{BakeParams, bake};

    /// Half the ground is grass, half water.
    fn two_halves() -> Scene {
        let mut s = TriangleSoup::new();
        let (g, w) = (s.builtin("grass"), s.builtin("water"));
        let q = |s: &mut TriangleSoup, x0: f32, x1: f32, l| {
            s.push_quad(
                Vec3::new(x0, 0.0, -20.0),
                Vec3::new(x0, 0.0, 20.0),
                Vec3::new(x1, 0.0, 20.0),
                Vec3::new(x1, 0.0, -20.0),
                l,
            )
        };
        q(&mut s, -20.0, 0.0, g);
        q(&mut s, 0.0, 20.0, w);
        bake(&s, &BakeParams::default(), None).unwrap()
    }

    fn look_down_at(x: f32) -> LocationSample {
        LocationSample {
            leaf: 0,
            point: Vec3::new(x, 0.0, 0.0),
            eye: Vec3::new(x, 3.0, 0.0),
            forward: Vec3::NEG_Y,
        }
    }

    #[test]
    fn the_renderer_shows_the_label_under_the_camera_and_sky_above() {
        let scene = two_halves();
        let mut img = vec![0u8; 16 * 16 * 3];
        render_location(&scene, &look_down_at(-10.0), 16, 16, &mut img).unwrap();
        let green = img.chunks(3).filter(|p| p[1] > p[0] && p[1] > p[2]).count();
        assert_eq!(green, 256, "all grass below");
        render_location(&scene, &look_down_at(10.0), 16, 16, &mut img).unwrap();
        let blue = img.chunks(3).filter(|p| p[2] > p[0] && p[2] > p[1]).count();
        assert_eq!(blue, 256, "all water below");
        let up = LocationSample {
            forward: Vec3::Y,
            ..look_down_at(0.0)
        };
        render_location(&scene, &up, 16, 16, &mut img).unwrap();
        assert!(img.chunks(3).all(|p| p[2] >= 225), "sky");
    }

    #[test]
    fn bad_sizes_are_errors() {
        let scene = two_halves();
        let s = look_down_at(0.0);
        assert!(render_location(&scene, &s, 0, 4, &mut []).is_err());
        assert!(render_location(&scene, &s, 4, 4, &mut [0; 47]).is_err());
        assert!(render_location(&scene, &s, MAX_SIDE + 1, 1, &mut []).is_err());
    }
}
