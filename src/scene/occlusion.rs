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
                if self.mesh.triangles.is_empty() {
                    None
                } else {
                    TriMesh::new(self.mesh.vertices.clone(), self.mesh.triangles.clone()).ok()
                }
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
