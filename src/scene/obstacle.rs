//! Dynamic obstacles: people, cars and anything else that moves through a scene without being
//! part of its geometry. Planners treat the leaves an obstacle comes within the creature's
//! clearance of as blocked (`plan::Blocked`).

use glam::{Quat, Vec3};

/// Identifies an obstacle (the engine's own id).
pub type ObstacleId = u64;

/// A moving obstacle's shape in the scene frame, metres.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub enum Obstacle {
    /// A ball.
    Sphere {
        /// Centre.
        center: Vec3,
        /// Radius (≥ 0).
        radius: f32,
    },
    /// The points within `radius` of the segment `a`–`b` (a standing person: feet to head).
    Capsule {
        /// One end of the axis.
        a: Vec3,
        /// The other end.
        b: Vec3,
        /// Radius (≥ 0).
        radius: f32,
    },
    /// A box (a car, a cart).
    Box {
        /// Centre.
        center: Vec3,
        /// Half extents along the box's own axes (each ≥ 0).
        half: Vec3,
        /// Rotation from the box's axes to the scene frame (normalised on use).
        rotation: Quat,
    },
}

/// Squared distance from a point to an axis-aligned box (0 inside).
#[inline]
fn point_box_d2(p: Vec3, lo: Vec3, hi: Vec3) -> f32 {
    (lo - p).max(Vec3::ZERO).max(p - hi).length_squared()
}

impl Obstacle {
    /// Checks that every number is finite and every size ≥ 0; the message names the field.
    pub fn validate(&self) -> Result<(), String> {
        let ok = |v: Vec3| v.is_finite();
        match *self {
            Obstacle::Sphere { center, radius } => {
                if !ok(center) {
                    return Err(format!("sphere centre {center} is not finite"));
                }
                if !(radius.is_finite() && radius >= 0.0) {
                    return Err(format!("sphere radius {radius} must be ≥ 0 metres"));
                }
            }
            Obstacle::Capsule { a, b, radius } => {
                if !(ok(a) && ok(b)) {
                    return Err(format!("capsule ends {a}, {b} are not finite"));
                }
                if !(radius.is_finite() && radius >= 0.0) {
                    return Err(format!("capsule radius {radius} must be ≥ 0 metres"));
                }
            }
            Obstacle::Box {
                center,
                half,
                rotation,
            } => {
                if !ok(center) {
                    return Err(format!("box centre {center} is not finite"));
                }
                if !(half.is_finite() && half.cmpge(Vec3::ZERO).all()) {
                    return Err(format!("box half extents {half} must be finite and ≥ 0"));
                }
                if !(rotation.is_finite() && rotation.length_squared() > 1e-12) {
                    return Err(format!("box rotation {rotation} is not a rotation"));
                }
            }
        }
        Ok(())
    }

    /// Axis-aligned bounds (min, max), metres.
    pub fn aabb(&self) -> (Vec3, Vec3) {
        match *self {
            Obstacle::Sphere { center, radius } => (center - radius, center + radius),
            Obstacle::Capsule { a, b, radius } => (a.min(b) - radius, a.max(b) + radius),
            Obstacle::Box {
                center,
                half,
                rotation,
            } => {
                let m = glam::Mat3::from_quat(rotation.normalize());
                let e = m.x_axis.abs() * half.x + m.y_axis.abs() * half.y + m.z_axis.abs() * half.z;
                (center - e, center + e)
            }
        }
    }

    /// Distance from point `p` to the obstacle, metres (0 inside).
    pub fn distance_to_point(&self, p: Vec3) -> f32 {
        match *self {
            Obstacle::Sphere { center, radius } => (p.distance(center) - radius).max(0.0),
            Obstacle::Capsule { a, b, radius } => {
                let ab = b - a;
                let t = if ab.length_squared() > 0.0 {
                    ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                (p.distance(a + ab * t) - radius).max(0.0)
            }
            Obstacle::Box {
                center,
                half,
                rotation,
            } => {
                let q = rotation.normalize().inverse() * (p - center);
                point_box_d2(q, -half, half).sqrt()
            }
        }
    }

    /// `true` if the obstacle comes closer than `margin` metres to the axis-aligned box
    /// `lo..hi` (touching or overlapping included).
    pub fn near_box(&self, lo: Vec3, hi: Vec3, margin: f32) -> bool {
        let (a, b) = self.aabb();
        if (a - margin).cmpgt(hi).any() || (b + margin).cmplt(lo).any() {
            return false;
        }
        match *self {
            Obstacle::Sphere { center, radius } => {
                let r = radius + margin;
                point_box_d2(center, lo, hi) < r * r
            }
            Obstacle::Capsule { a, b, radius } => {
                // The distance from a point of the axis to the box is convex along the axis:
                // a ternary search finds its minimum.
                let d2 = |t: f32| point_box_d2(a + (b - a) * t, lo, hi);
                let (mut x, mut y) = (0.0f32, 1.0f32);
                for _ in 0..40 {
                    let m1 = x + (y - x) / 3.0;
                    let m2 = y - (y - x) / 3.0;
                    if d2(m1) <= d2(m2) {
                        y = m2;
                    } else {
                        x = m1;
                    }
                }
                let best = d2(0.0).min(d2(1.0)).min(d2((x + y) * 0.5));
                let r = radius + margin;
                best < r * r
            }
            Obstacle::Box {
                center,
                half,
                rotation,
            } => {
                use parry3d::math::Pose;
                use parry3d::shape::Cuboid;
                let ob = Cuboid::new(half);
                let bx = Cuboid::new((hi - lo) * 0.5);
                let p1 = Pose::from_parts(center, rotation.normalize());
                let p2 = Pose::from_translation((lo + hi) * 0.5);
                parry3d::query::distance(&p1, &ob, &p2, &bx)
                    .map(|d| d.distance < margin || d.distance <= 0.0)
                    .unwrap_or(true)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// Distance from the obstacle to a box, by dense sampling of the box (an independent,
    /// slow computation).
    fn sampled_distance(o: &Obstacle, lo: Vec3, hi: Vec3) -> f32 {
        let n = 24;
        let mut best = f32::INFINITY;
        for i in 0..=n {
            for j in 0..=n {
                for k in 0..=n {
                    let t = Vec3::new(i as f32, j as f32, k as f32) / n as f32;
                    best = best.min(o.distance_to_point(lo + (hi - lo) * t));
                }
            }
        }
        best
    }

    #[test]
    fn near_box_agrees_with_sampled_distances_for_every_shape() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut v = |s: f32| {
            Vec3::new(
                rng.random_range(-s..s),
                rng.random_range(-s..s),
                rng.random_range(-s..s),
            )
        };
        let (mut checked, mut agree) = (0, 0);
        for k in 0..600 {
            let c = v(3.0);
            let o = match k % 3 {
                0 => Obstacle::Sphere {
                    center: c,
                    radius: v(1.0).x.abs(),
                },
                1 => Obstacle::Capsule {
                    a: c,
                    b: c + v(2.0),
                    radius: v(0.6).x.abs(),
                },
                _ => Obstacle::Box {
                    center: c,
                    half: v(1.0).abs(),
                    rotation: Quat::from_euler(glam::EulerRot::XYZ, v(3.0).x, v(3.0).y, v(3.0).z),
                },
            };
            o.validate().unwrap();
            let lo = v(2.0);
            let hi = lo + v(1.0).abs() + 0.05;
            let margin = 0.3;
            let d = sampled_distance(&o, lo, hi);
            // Sampling overestimates by at most half a sample spacing times √3.
            let slack = ((hi - lo) / 24.0).length() * 0.5 + 1e-3;
            if (d - margin).abs() <= slack {
                continue;
            }
            checked += 1;
            agree += usize::from(o.near_box(lo, hi, margin) == (d < margin));
        }
        assert!(checked > 400, "{checked} cases away from the margin");
        assert_eq!(agree, checked);
    }

    #[test]
    fn bad_obstacles_are_refused_with_the_field_named() {
        let bad = [
            (
                Obstacle::Sphere {
                    center: Vec3::NAN,
                    radius: 1.0,
                },
                "centre",
            ),
            (
                Obstacle::Capsule {
                    a: Vec3::ZERO,
                    b: Vec3::ONE,
                    radius: -1.0,
                },
                "radius",
            ),
            (
                Obstacle::Box {
                    center: Vec3::ZERO,
                    half: Vec3::ONE,
                    rotation: Quat::from_xyzw(0.0, 0.0, 0.0, 0.0),
                },
                "rotation",
            ),
        ];
        for (o, field) in bad {
            let e = o.validate().unwrap_err();
            assert!(e.contains(field), "{e}");
        }
    }
}
