//! Occlusion queries: exact against the triangles (parry3d's BVH), and a conservative walk
//! through the octree's leaves.

use super::{LeafId, Scene};
use glam::Vec3;
use parry3d::query::{Ray, RayCast};
use parry3d::shape::TriMesh;

/// Segment ends closer than this to a hit do not count as occluded, metres: a point lying on a
/// surface (a leaf corner on the ground) is seen, not hidden by the surface it lies on.
pub const END_TOLERANCE: f32 = 1e-3;

impl Scene {
    /// parry3d BVH over the triangles, built once on first use.
    pub fn exact_mesh(&self) -> Option<&TriMesh> {
        self.bvh
            .get_or_init(|| {
                if self.mesh.triangle_count() == 0 {
                    return None;
                }
                // Joined straight into the BVH's own arrays, so a live snapshot's mesh is not
                // also kept joined.
                let m = self.mesh.join(false);
                TriMesh::new(m.vertices, m.triangles).ok()
            })
            .as_ref()
    }

    /// Distance along `dir` (unit) from `origin` to the first triangle, up to `max_dist` metres.
    pub fn ray_hit_exact(&self, origin: Vec3, dir: Vec3, max_dist: f32) -> Option<f32> {
        let mesh = self.exact_mesh()?;
        mesh.cast_local_ray(&Ray::new(origin, dir), max_dist, true)
    }

    /// `true` if a triangle crosses the segment `a → b`, ignoring [`END_TOLERANCE`] at both ends.
    /// Exact (up to f32 rounding) against the scene's triangles.
    pub fn segment_occluded_exact(&self, a: Vec3, b: Vec3) -> bool {
        let d = b - a;
        let len = d.length();
        if len <= 2.0 * END_TOLERANCE || !len.is_finite() {
            return false;
        }
        let dir = d / len;
        self.ray_hit_exact(a + dir * END_TOLERANCE, dir, len - 2.0 * END_TOLERANCE)
            .is_some()
    }

    /// `true` if the segment `a → b` passes through a solid leaf other than the leaves holding
    /// `a` and `b`.
    ///
    /// Conservative at voxel resolution: solid leaves contain every triangle, so whatever
    /// [`Scene::segment_occluded_exact`] finds occluded (away from the end leaves) this finds
    /// occluded too; it may also report segments that pass within one voxel diagonal of geometry.
    pub fn segment_occluded_voxel(&self, a: Vec3, b: Vec3) -> bool {
        let o = &self.octree;
        let n = o.cells_per_side() as f32;
        let pa = (a - o.origin) / o.cell;
        let pb = (b - o.origin) / o.cell;
        let d = pb - pa;
        if !(pa.is_finite() && pb.is_finite()) {
            return false;
        }
        // Clip to the root cube [0, n]^3 in cell units.
        let (mut t0, mut t1) = (0.0f32, 1.0f32);
        for i in 0..3 {
            if d[i] == 0.0 {
                if pa[i] < 0.0 || pa[i] >= n {
                    return false;
                }
            } else {
                let (ta, tb) = ((0.0 - pa[i]) / d[i], (n - pa[i]) / d[i]);
                t0 = t0.max(ta.min(tb));
                t1 = t1.min(ta.max(tb));
            }
        }
        if t0 >= t1 {
            return false;
        }
        let start: Option<LeafId> = o.locate(a);
        let end: Option<LeafId> = o.locate(b);
        let last = o.cells_per_side() - 1;
        let p = pa + d * t0;
        let cell = [0, 1, 2].map(|i| (p[i].max(0.0) as u32).min(last));
        let mut cur = o.locate_cell(cell);
        // Each step leaves the current leaf through a face; bound the walk anyway.
        let max_steps = 6 * o.cells_per_side() as usize + 16;
        for _ in 0..max_steps {
            if Some(cur) == end {
                return false;
            }
            if o.is_solid(cur) && Some(cur) != start {
                return true;
            }
            let (m, s) = o.leaf_cells(cur);
            let mut tx = [f32::INFINITY; 3];
            for i in 0..3 {
                if d[i] > 0.0 {
                    tx[i] = ((m[i] + s) as f32 - pa[i]) / d[i];
                } else if d[i] < 0.0 {
                    tx[i] = (m[i] as f32 - pa[i]) / d[i];
                }
            }
            let t_exit = tx[0].min(tx[1]).min(tx[2]);
            if t_exit >= t1 {
                return false;
            }
            let mut next = [0u32; 3];
            for i in 0..3 {
                if tx[i] == t_exit {
                    if d[i] > 0.0 {
                        if m[i] + s > last {
                            return false;
                        }
                        next[i] = m[i] + s;
                    } else {
                        if m[i] == 0 {
                            return false;
                        }
                        next[i] = m[i] - 1;
                    }
                } else {
                    let v = (pa[i] + d[i] * t_exit).max(0.0) as u32;
                    next[i] = v.clamp(m[i], m[i] + s - 1);
                }
            }
            cur = o.locate_cell(next);
        }
        true
    }
}

#[cfg(all(test, feature = "bake"))]
mod tests {
    use super::*;
    use crate::bake::BakeParams;
    use crate::bake::procedural::Preset;
    use rand::{RngExt, SeedableRng};

    fn small() -> (&'static Scene, &'static crate::bake::procedural::Layout) {
        let f = crate::testutil::fixture(Preset::Small, 11, 1.0, BakeParams::default().max_leaf);
        (&f.scene, &f.layout)
    }

    /// Möller–Trumbore over every triangle: the brute-force reference.
    fn brute_force_hit(s: &Scene, a: Vec3, b: Vec3) -> Option<f32> {
        let d = b - a;
        let mut best: Option<f32> = None;
        for t in &s.mesh().triangles {
            let [p0, p1, p2] = t.map(|i| s.mesh().vertices[i as usize]);
            let (e1, e2) = (p1 - p0, p2 - p0);
            let h = d.cross(e2);
            let det = e1.dot(h);
            if det.abs() < 1e-12 {
                continue;
            }
            let f = 1.0 / det;
            let sv = a - p0;
            let u = f * sv.dot(h);
            let q = sv.cross(e1);
            let v = f * d.dot(q);
            let tt = f * e2.dot(q);
            if (0.0..=1.0).contains(&u) && v >= 0.0 && u + v <= 1.0 && (0.0..=1.0).contains(&tt) {
                best = Some(best.map_or(tt, |b: f32| b.min(tt)));
            }
        }
        best.map(|t| t * d.length())
    }

    /// Segments from eye height to random points of the scene, as visibility tests make.
    fn segments(n: usize, seed: u64) -> Vec<(Vec3, Vec3)> {
        let (s, layout) = small();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let (lo, hi) = s.octree().root_bounds();
        (0..n)
            .map(|_| {
                let ex = rng.random_range(-50.0..50.0);
                let ez = rng.random_range(-50.0..50.0);
                let eye = layout.eye_at(ex, ez, crate::plan::pose::EYE_HEIGHT);
                let tx = rng.random_range(-64.0..64.0f32);
                let tz = rng.random_range(-64.0..64.0f32);
                let ty = layout.ground_height(tx, tz) + rng.random_range(-1.0..25.0);
                (eye, Vec3::new(tx, ty, tz).clamp(lo, hi - 0.01))
            })
            .collect()
    }

    #[test]
    fn exact_occlusion_agrees_with_brute_force_ray_triangle_tests() {
        let (s, _) = small();
        let mut occluded = 0;
        for (a, b) in segments(400, 1) {
            let len = a.distance(b);
            let reference = brute_force_hit(s, a, b)
                .is_some_and(|t| t > END_TOLERANCE * 1.01 && t < len - END_TOLERANCE * 1.01);
            let near_end = brute_force_hit(s, a, b).is_some_and(|t| {
                (t - END_TOLERANCE).abs() < 1e-3 || (t - (len - END_TOLERANCE)).abs() < 1e-3
            });
            if near_end {
                continue;
            }
            assert_eq!(s.segment_occluded_exact(a, b), reference, "{a} → {b}");
            occluded += usize::from(reference);
        }
        // The sample holds both outcomes in earnest.
        assert!(
            occluded > 40 && occluded < 360,
            "{occluded} of 400 occluded"
        );
    }

    #[test]
    fn voxel_walk_is_conservative_and_agrees_away_from_geometry() {
        use parry3d::query::PointQuery;
        let (s, _) = small();
        let o = s.octree();
        let mesh = s.exact_mesh().unwrap();
        let (mut agree, mut total) = (0, 0);
        for (a, b) in segments(2000, 2) {
            let exact = s.segment_occluded_exact(a, b);
            let voxel = s.segment_occluded_voxel(a, b);
            total += 1;
            if exact == voxel {
                agree += 1;
                continue;
            }
            if exact {
                // The walk may only miss a hit that lies inside an end leaf.
                let d = (b - a).normalize();
                let t = s
                    .ray_hit_exact(a + d * END_TOLERANCE, d, a.distance(b))
                    .unwrap()
                    + END_TOLERANCE;
                let hit = a + d * t;
                let leaf = o.locate(hit);
                assert!(
                    leaf == o.locate(a) || leaf == o.locate(b),
                    "walk missed a hit at {hit} on {a} → {b}"
                );
            } else {
                // A false hit passes within a voxel diagonal of geometry: sample the segment.
                let diag = o.min_voxel() * 3f32.sqrt();
                let closest = (0..=200)
                    .map(|k| a.lerp(b, k as f32 / 200.0))
                    .map(|p| mesh.distance_to_local_point(p, true))
                    .fold(f32::INFINITY, f32::min);
                let step = a.distance(b) / 200.0;
                assert!(
                    closest <= diag + step,
                    "{a} → {b} blocked {closest} m from geometry"
                );
            }
        }
        // Grazing eye-height rays make this the hard case (86 % measured at 1 m voxels).
        assert!(agree as f64 / total as f64 > 0.8, "{agree}/{total} agree");
    }

    #[test]
    fn segments_outside_or_degenerate_are_unoccluded() {
        let (s, _) = small();
        let far = Vec3::new(1e4, 1e4, 1e4);
        assert!(!s.segment_occluded_voxel(far, far + Vec3::X));
        assert!(!s.segment_occluded_exact(far, far));
        assert!(!s.segment_occluded_voxel(Vec3::NAN, Vec3::ZERO));
        // Straight down through the terrain from high above to far below is blocked.
        assert!(s.segment_occluded_exact(Vec3::new(3.0, 100.0, 3.0), Vec3::new(3.0, -20.0, 3.0)));
        assert!(s.segment_occluded_voxel(Vec3::new(3.0, 100.0, 3.0), Vec3::new(3.0, -20.0, 3.0)));
    }
}
