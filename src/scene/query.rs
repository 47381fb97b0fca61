//! Point and segment queries on a scene's octree: what an engine asks before placing an
//! object or spawning the creature (is this point free? where does this ray first hit?).

use super::octree::{LeafKind, NO_LABEL};
use super::{LabelId, LeafId, Scene, point_box_dist2};
use glam::Vec3;

/// What a point of the scene is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointInfo {
    /// The leaf holding the point.
    pub leaf: LeafId,
    /// Solid, surface (free, resting on geometry) or free.
    pub kind: LeafKind,
    /// The creature may be here: free, open to the sky and clear of geometry.
    pub flyable: bool,
    /// Open to the sky (not sealed inside a building or under the terrain).
    pub open: bool,
    /// The leaf's label: its geometry's if solid, what it rests on if a surface.
    pub label: Option<LabelId>,
    /// Distance from the point to the nearest solid leaf, metres, capped at the `cap` asked
    /// for (0 inside a solid leaf).
    pub clearance: f32,
}

/// The first solid leaf along a segment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SegmentHit {
    /// Where the segment enters the solid leaf, metres (scene frame).
    pub point: Vec3,
    /// Distance from the segment's start to `point`, metres.
    pub distance: f32,
    /// The solid leaf.
    pub leaf: LeafId,
    /// Its label.
    pub label: Option<LabelId>,
}

impl Scene {
    /// What the point `p` (metres) is, with its clearance up to `cap` metres; `None` outside
    /// the root or for a non-finite point.
    pub fn query_point(&self, p: Vec3, cap: f32) -> Option<PointInfo> {
        let o = self.octree();
        let leaf = o.locate(p)?;
        let f = o.leaf_flags(leaf);
        let clearance = if o.is_solid(leaf) {
            0.0
        } else {
            self.distance_to_solid(p, cap)
        };
        Some(PointInfo {
            leaf,
            kind: o.leaf_kind(leaf),
            flyable: o.is_flyable(leaf),
            open: f & super::octree::flags::OPEN != 0,
            label: o.leaf_label(leaf),
            clearance,
        })
    }

    /// Distance from `p` (metres) to the nearest solid leaf, capped at `cap` metres (a search
    /// that never looks farther than the cap).
    pub fn distance_to_solid(&self, p: Vec3, cap: f32) -> f32 {
        let o = self.octree();
        let cap = if cap.is_finite() { cap.max(0.0) } else { 0.0 };
        let mut best2 = cap * cap;
        let m = Vec3::splat(cap);
        o.for_each_leaf_in_box(p - m, p + m, &mut |l| {
            if o.is_solid(l) {
                let (a, b) = o.leaf_bounds(l);
                best2 = best2.min(point_box_dist2(p, a, b));
            }
        });
        best2.sqrt()
    }

    /// The first solid leaf the segment `from`–`to` (metres) enters, walking leaf by leaf;
    /// `None` if it stays free (parts outside the root count as free).
    pub fn first_solid_on_segment(&self, from: Vec3, to: Vec3) -> Option<SegmentHit> {
        let o = self.octree();
        if !(from.is_finite() && to.is_finite()) {
            return None;
        }
        let d = to - from;
        let len = d.length();
        let (lo, hi) = o.root_bounds();
        // Clip to the root (slabs).
        let (mut t0, mut t1) = (0.0f32, 1.0f32);
        for a in 0..3 {
            if d[a].abs() < 1e-12 {
                if from[a] < lo[a] || from[a] >= hi[a] {
                    return None;
                }
            } else {
                let (u, v) = ((lo[a] - from[a]) / d[a], (hi[a] - from[a]) / d[a]);
                t0 = t0.max(u.min(v));
                t1 = t1.min(u.max(v));
            }
        }
        if t0 > t1 {
            return None;
        }
        // A nudge past each leaf's exit face: a thousandth of the finest voxel.
        let nudge = if len > 0.0 {
            o.min_voxel() * 1e-3 / len
        } else {
            1.0
        };
        let mut t = t0;
        // Where the current leaf was entered (t before the nudge).
        let mut entered = t0;
        for _ in 0..(4 * o.leaf_count() + 8) {
            if t > t1 {
                return None;
            }
            let p = from + d * t;
            let Some(l) = o.locate(p) else {
                t += nudge;
                continue;
            };
            if o.is_solid(l) {
                let lab = o.leaf_label(l);
                return Some(SegmentHit {
                    point: from + d * entered,
                    distance: len * entered,
                    leaf: l,
                    label: lab.filter(|&x| x != NO_LABEL),
                });
            }
            if len == 0.0 {
                return None;
            }
            let (a, b) = o.leaf_bounds(l);
            let mut exit = f32::INFINITY;
            for k in 0..3 {
                if d[k] > 0.0 {
                    exit = exit.min((b[k] - from[k]) / d[k]);
                } else if d[k] < 0.0 {
                    exit = exit.min((a[k] - from[k]) / d[k]);
                }
            }
            entered = exit.max(t);
            t = entered + nudge;
        }
        None
    }
}

#[cfg(all(test, feature = "bake"))]
mod tests {
    use crate::scene::LeafKind;
    use glam::Vec3;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn point_queries_agree_with_a_scan_of_every_leaf() {
        let s = &crate::testutil::small(3).scene;
        let o = s.octree();
        let (lo, hi) = o.root_bounds();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let solids: Vec<u32> = (0..o.leaf_count() as u32)
            .filter(|&l| o.is_solid(l))
            .collect();
        let mut kinds = [0usize; 3];
        for _ in 0..400 {
            let p = Vec3::new(
                rng.random_range(lo.x..hi.x),
                rng.random_range(lo.y..lo.y + 40.0),
                rng.random_range(lo.z..hi.z),
            );
            let q = s.query_point(p, 6.0).unwrap();
            let (a, b) = o.leaf_bounds(q.leaf);
            assert!(p.cmpge(a).all() && p.cmplt(b).all());
            let scan = solids
                .iter()
                .map(|&l| {
                    let (a, b) = o.leaf_bounds(l);
                    super::point_box_dist2(p, a, b).sqrt()
                })
                .fold(6.0f32, f32::min);
            assert!(
                (q.clearance - scan).abs() < 1e-4,
                "{p}: {} vs {scan}",
                q.clearance
            );
            assert_eq!(q.flyable, o.is_flyable(q.leaf));
            kinds[match q.kind {
                LeafKind::Solid => 0,
                LeafKind::Surface => 1,
                LeafKind::Free => 2,
            }] += 1;
        }
        assert!(kinds.iter().all(|&k| k > 0), "{kinds:?}");
        assert!(s.query_point(hi + Vec3::ONE, 1.0).is_none());
        assert!(s.query_point(Vec3::NAN, 1.0).is_none());
    }

    #[test]
    fn the_first_solid_on_a_segment_is_the_first_solid_sample_along_it() {
        let s = &crate::testutil::small(3).scene;
        let o = s.octree();
        let (lo, hi) = o.root_bounds();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(6);
        let (mut hits, mut misses) = (0, 0);
        for _ in 0..300 {
            let mut p = || {
                Vec3::new(
                    rng.random_range(lo.x..hi.x),
                    rng.random_range(lo.y..lo.y + 30.0),
                    rng.random_range(lo.z..hi.z),
                )
            };
            let (a, b) = (p(), p());
            let h = s.first_solid_on_segment(a, b);
            // Independent: dense samples along the segment.
            let n = ((b - a).length() / (o.min_voxel() * 0.05)).ceil() as usize + 1;
            let first = (0..=n)
                .map(|k| k as f32 / n as f32)
                .find(|&t| o.locate(a + (b - a) * t).is_some_and(|l| o.is_solid(l)));
            match (h, first) {
                (Some(h), Some(t)) => {
                    hits += 1;
                    let d = (b - a).length() * t;
                    assert!(
                        h.distance <= d + 1e-3 && h.distance >= d - o.min_voxel() * 0.05 - 1e-3,
                        "{} vs {d}",
                        h.distance
                    );
                    assert!(o.is_solid(h.leaf));
                }
                (None, None) => misses += 1,
                // A sliver of a solid leaf thinner than the sampling step.
                (Some(h), None) => {
                    hits += 1;
                    assert!(o.is_solid(h.leaf));
                }
                (None, Some(t)) => panic!("missed a solid sample at t = {t} on {a} → {b}"),
            }
        }
        assert!(hits > 50 && misses > 20, "{hits} hits, {misses} misses");
    }
}
