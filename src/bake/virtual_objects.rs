//! Virtual environmental objects (paper 6.1): labelled geometry added to a real scene before
//! baking, such as a pond where the real place has no water.

use super::TriangleSoup;
use crate::bake::BakeError;
use glam::{Mat4, Vec3};

/// A flat disc of `label` geometry `lift` metres above `center`, radius `radius` metres.
pub fn disc(
    center: Vec3,
    radius: f32,
    lift: f32,
    label: &str,
    segments: u32,
) -> Result<TriangleSoup, BakeError> {
    if !(center.is_finite() && radius.is_finite() && radius > 0.0 && lift.is_finite()) {
        return Err(BakeError::Invalid(format!(
            "disc at {center} radius {radius}: need finite values, radius > 0"
        )));
    }
    let mut s = TriangleSoup::new();
    let l = s.label(label)?;
    let seg = segments.clamp(6, 256);
    let c = s.vertex(center + Vec3::Y * lift);
    for k in 0..seg {
        let a = std::f32::consts::TAU * k as f32 / seg as f32;
        s.vertex(center + Vec3::new(a.cos() * radius, lift, a.sin() * radius));
    }
    for k in 0..seg {
        s.tri(c, c + 1 + (k + 1) % seg, c + 1 + k, l);
    }
    Ok(s)
}

/// A virtual pond: a water disc just above the ground at `center` (its y is the ground height)
/// ringed by a few rocks, so *swim* and *drink* have a place.
pub fn pond(center: Vec3, radius: f32) -> Result<TriangleSoup, BakeError> {
    let mut s = disc(center, radius, 0.05, "water", 32)?;
    let rock = s.label("rock")?;
    for k in 0..6 {
        let a = std::f32::consts::TAU * (k as f32 + 0.3) / 6.0;
        let p = center + Vec3::new(a.cos(), 0.0, a.sin()) * (radius + 1.5);
        s.push_ellipsoid(p + Vec3::Y * 0.3, Vec3::new(0.9, 0.6, 0.9), 6, rock);
    }
    Ok(s)
}

/// Merges `object`, transformed by `transform`, into `base` (labels are matched by name).
pub fn add_virtual(
    base: &mut TriangleSoup,
    object: &TriangleSoup,
    transform: Mat4,
) -> Result<(), BakeError> {
    let mut o = object.clone();
    o.transform(transform);
    o.validate()?;
    base.merge(&o)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bake::{BakeParams, bake};

    #[test]
    fn virtual_pond_becomes_a_water_surface() {
        let mut ground = TriangleSoup::new();
        let g = ground.builtin("ground");
        ground.push_quad(
            Vec3::new(-32.0, 0.0, -32.0),
            Vec3::new(-32.0, 0.0, 32.0),
            Vec3::new(32.0, 0.0, 32.0),
            Vec3::new(32.0, 0.0, -32.0),
            g,
        );
        add_virtual(&mut ground, &pond(Vec3::ZERO, 6.0).unwrap(), Mat4::IDENTITY).unwrap();
        let scene = bake(
            &ground,
            &BakeParams {
                min_voxel: 1.0,
                ..Default::default()
            },
            None,
        )
        .unwrap();
        let o = scene.octree();
        let water = scene.labels().id("water").unwrap();
        let above_pond = o.locate(Vec3::new(1.0, 1.2, 1.0)).unwrap();
        assert_eq!(o.leaf_kind(above_pond), crate::scene::LeafKind::Surface);
        assert_eq!(o.leaf_label(above_pond), Some(water));
        let swim = scene.action_index("swim").unwrap();
        assert!(scene.compatibility(above_pond, swim) > 0.9);
        let away = o.locate(Vec3::new(20.0, 1.2, 20.0)).unwrap();
        assert_eq!(o.leaf_label(away), scene.labels().id("ground"));
        assert_eq!(scene.compatibility(away, swim), 0.0);
    }
}
