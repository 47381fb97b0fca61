//! Leaves the moving obstacles of a request block: those an obstacle comes within the
//! creature's clearance of. The search does not enter them, no place is chosen in them and
//! the curve is repaired until it leaves them (`curve::build_curve`).

use crate::scene::obstacle::Obstacle;
use crate::scene::{LeafId, Scene};
use glam::Vec3;

/// A set of blocked leaves (a bit per leaf; empty without obstacles).
#[derive(Clone, Debug, Default)]
pub struct Blocked {
    bits: Vec<u64>,
    count: usize,
}

impl Blocked {
    /// The leaves of `scene` within `margin` metres of any obstacle.
    pub fn new(scene: &Scene, obstacles: &[Obstacle], margin: f32) -> Blocked {
        if obstacles.is_empty() {
            return Blocked::default();
        }
        let o = scene.octree();
        let mut bits = vec![0u64; o.leaf_count().div_ceil(64)];
        let mut count = 0;
        for ob in obstacles {
            let (lo, hi) = ob.aabb();
            let m = Vec3::splat(margin);
            o.for_each_leaf_in_box(lo - m, hi + m, &mut |l| {
                let (a, b) = o.leaf_bounds(l);
                let (w, bit) = (l as usize / 64, 1u64 << (l % 64));
                if bits[w] & bit == 0 && ob.near_box(a, b, margin) {
                    bits[w] |= bit;
                    count += 1;
                }
            });
        }
        Blocked { bits, count }
    }

    /// `true` if leaf `l` is blocked.
    #[inline]
    pub fn has(&self, l: LeafId) -> bool {
        self.bits
            .get(l as usize / 64)
            .is_some_and(|w| w & (1u64 << (l % 64)) != 0)
    }

    /// How many leaves are blocked.
    pub fn count(&self) -> usize {
        self.count
    }
}

/// The arc length (metres from the curve's start) of the first point at or after `from` where
/// the creature, following `curve` in `scene` among `obstacles`, would be inside solid
/// geometry or closer than the scene's clearance to an obstacle; `None` if there is none.
/// Points are checked every `step` metres (at most 100,000 of them) and at the end.
///
/// An obstacle already within the clearance at `from` (a pedestrian walking past the resting
/// creature) blocks only where the curve comes nearer to it than it is there, or where it
/// enters its clearance again after leaving it: flying away from it is the remedy, not a block.
pub fn first_blocked(
    scene: &Scene,
    obstacles: &[Obstacle],
    curve: &crate::plan::bezier::Bezier,
    from: f32,
    step: f32,
) -> Option<f32> {
    let o = scene.octree();
    let len = curve.length();
    let from = if from.is_finite() {
        from.clamp(0.0, len)
    } else {
        0.0
    };
    let step = if step.is_finite() && step > 0.0 {
        step.max((len - from) / 100_000.0)
    } else {
        0.25
    };
    let n = ((len - from) / step).ceil() as usize;
    let c = scene.clearance();
    let start = curve.point_at_length(from);
    // Per obstacle: the distance it is already within at the start (leaving: tolerated while it
    // does not get nearer), or `None` once the curve is out of its clearance.
    let mut inside: Vec<Option<f32>> = obstacles
        .iter()
        .map(|ob| {
            let d = ob.distance_to_point(start);
            (d < c).then_some(d)
        })
        .collect();
    (0..=n)
        .map(|k| (from + k as f32 * step).min(len))
        .find(|&s| {
            let p = curve.point_at_length(s);
            if o.locate(p).is_some_and(|l| o.is_solid(l)) {
                return true;
            }
            obstacles.iter().zip(&mut inside).any(|(ob, was)| {
                let d = ob.distance_to_point(p);
                match *was {
                    Some(_) if d >= c => {
                        *was = None;
                        false
                    }
                    // A little slack for sampling: nearer by more than a millimetre blocks.
                    Some(d0) => d < d0 - 1e-3,
                    None => d < c,
                }
            })
        })
}

#[cfg(all(test, feature = "bake"))]
mod tests {
    use super::*;
    use crate::plan::bezier::Bezier;

    fn line(a: Vec3, b: Vec3) -> Bezier {
        Bezier::new(vec![[a, a + (b - a) / 3.0, a + (b - a) * 2.0 / 3.0, b]])
    }

    #[test]
    fn a_pedestrian_at_the_creature_blocks_only_if_the_curve_comes_nearer() {
        let s = &crate::testutil::small(3).scene;
        let (lo, hi) = s.octree().root_bounds();
        let y = hi.y - 5.0; // high sky: no geometry
        let a = Vec3::new((lo.x + hi.x) * 0.5, y, (lo.z + hi.z) * 0.5);
        let c = s.clearance();
        let person = |at: Vec3| Obstacle::Sphere {
            center: at,
            radius: 0.3,
        };
        // Moving straight away from a person 0.5 m off: never blocked.
        let away = line(a, a + Vec3::X * 20.0);
        let ob = [person(a - Vec3::X * (0.3 + 0.5 * c))];
        assert_eq!(first_blocked(s, &ob, &away, 0.0, 0.25), None);
        // Flying through them: blocked before reaching them.
        let through = line(a, a - Vec3::X * 20.0);
        let at = first_blocked(s, &ob, &through, 0.0, 0.25).unwrap();
        assert!(at > 0.0 && at <= 0.5 * c + 0.26, "{at}");
        // Away, then back into their clearance: blocked where it comes back.
        let back = Bezier::new(vec![
            [a, a + Vec3::X * 4.0, a + Vec3::X * 8.0, a + Vec3::X * 12.0],
            [
                a + Vec3::X * 12.0,
                a + Vec3::X * 8.0,
                a + Vec3::X * 4.0,
                a - Vec3::X * 0.2,
            ],
        ]);
        let at = first_blocked(s, &ob, &back, 0.0, 0.25).unwrap();
        assert!(at > 20.0, "{at}");
        // No obstacle near the start: the plain rule.
        let far = [person(a + Vec3::X * 10.0)];
        let at = first_blocked(s, &far, &away, 0.0, 0.25).unwrap();
        assert!((at - (10.0 - 0.3 - c)).abs() <= 0.26, "{at}");
    }
}
