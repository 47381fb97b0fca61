//! Conservative triangle voxelization onto the finest grid.

use glam::Vec3;

/// Triangle–box overlap by the separating axis theorem (Akenine-Möller 2001).
///
/// `half` may be enlarged by the caller to make the test conservative against rounding.
pub fn tri_box_overlap(center: Vec3, half: Vec3, tri: [Vec3; 3]) -> bool {
    let v = tri.map(|p| p - center);
    // Box face normals: the triangle's bounds against the box.
    for i in 0..3 {
        let lo = v[0][i].min(v[1][i]).min(v[2][i]);
        let hi = v[0][i].max(v[1][i]).max(v[2][i]);
        if lo > half[i] || hi < -half[i] {
            return false;
        }
    }
    let e = [v[1] - v[0], v[2] - v[1], v[0] - v[2]];
    // Triangle plane.
    let n = e[0].cross(e[1]);
    let d = n.dot(v[0]);
    if d.abs() > half.dot(n.abs()) {
        return false;
    }
    // Nine edge × axis directions.
    for edge in e {
        for axis in [Vec3::X, Vec3::Y, Vec3::Z] {
            let a = axis.cross(edge);
            if a == Vec3::ZERO {
                continue;
            }
            let p = [a.dot(v[0]), a.dot(v[1]), a.dot(v[2])];
            let r = half.dot(a.abs());
            let lo = p[0].min(p[1]).min(p[2]);
            let hi = p[0].max(p[1]).max(p[2]);
            if lo > r || hi < -r {
                return false;
            }
        }
    }
    true
}

/// Grid description for voxelizing: origin (metres), cell size (metres), cells per side.
#[derive(Clone, Copy, Debug)]
pub struct Grid {
    /// Minimum corner of cell (0, 0, 0).
    pub origin: Vec3,
    /// Cell edge, metres.
    pub cell: f32,
    /// Root level: `2^depth` cells per side.
    pub depth: u32,
}

/// Relative enlargement of the cell box in the overlap test so that geometry lying exactly on
/// a cell face marks the cell (the voxelization stays conservative under f32 rounding).
const OVERLAP_SLACK: f32 = 1e-4;

impl Grid {
    /// Calls `emit(x, y, z)` for every finest cell that `tri` overlaps.
    ///
    /// Descends from the smallest aligned node holding the triangle's bounds, testing
    /// node boxes first, so big triangles cost in proportion to the cells they touch.
    pub fn voxelize_triangle(&self, tri: [Vec3; 3], emit: &mut impl FnMut([u32; 3])) {
        let n = 1u32 << self.depth;
        let lo = tri[0].min(tri[1]).min(tri[2]);
        let hi = tri[0].max(tri[1]).max(tri[2]);
        let slack = self.cell * OVERLAP_SLACK;
        let to_cell = |p: Vec3| (p - self.origin) / self.cell;
        let (cl, ch) = (to_cell(lo - slack), to_cell(hi + slack));
        if ch.x < 0.0
            || ch.y < 0.0
            || ch.z < 0.0
            || cl.x >= n as f32
            || cl.y >= n as f32
            || cl.z >= n as f32
        {
            return;
        }
        let clamp = |v: f32| (v.max(0.0) as u32).min(n - 1);
        let cmin = [clamp(cl.x), clamp(cl.y), clamp(cl.z)];
        let cmax = [clamp(ch.x), clamp(ch.y), clamp(ch.z)];
        let diff = (cmin[0] ^ cmax[0]) | (cmin[1] ^ cmax[1]) | (cmin[2] ^ cmax[2]);
        let level = 32 - diff.leading_zeros();
        let node = cmin.map(|c| (c >> level) << level);
        self.descend(node, level, &tri, cmin, cmax, emit);
    }

    fn descend(
        &self,
        node: [u32; 3],
        level: u32,
        tri: &[Vec3; 3],
        cmin: [u32; 3],
        cmax: [u32; 3],
        emit: &mut impl FnMut([u32; 3]),
    ) {
        let size = 1u32 << level;
        for i in 0..3 {
            if node[i] > cmax[i] || node[i] + size - 1 < cmin[i] {
                return;
            }
        }
        let s = size as f32 * self.cell;
        let min =
            self.origin + Vec3::new(node[0] as f32, node[1] as f32, node[2] as f32) * self.cell;
        let half = Vec3::splat(s * 0.5 * (1.0 + OVERLAP_SLACK));
        if !tri_box_overlap(min + Vec3::splat(s * 0.5), half, *tri) {
            return;
        }
        if level == 0 {
            emit(node);
            return;
        }
        let h = size / 2;
        for c in 0..8u32 {
            let child = [
                node[0] + (c & 1) * h,
                node[1] + ((c >> 1) & 1) * h,
                node[2] + ((c >> 2) & 1) * h,
            ];
            self.descend(child, level - 1, tri, cmin, cmax, emit);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overlap_agrees_with_obvious_cases() {
        let t = [
            Vec3::new(-1.0, 0.0, -1.0),
            Vec3::new(1.0, 0.0, -1.0),
            Vec3::new(0.0, 0.0, 1.0),
        ];
        assert!(tri_box_overlap(Vec3::ZERO, Vec3::splat(0.5), t));
        assert!(!tri_box_overlap(
            Vec3::new(0.0, 0.6, 0.0),
            Vec3::splat(0.5),
            t
        ));
        // Near the hypotenuse corner but outside the triangle.
        assert!(!tri_box_overlap(
            Vec3::new(1.2, 0.0, 0.9),
            Vec3::splat(0.2),
            t
        ));
    }

    #[test]
    fn big_triangle_marks_exactly_its_plane_layer() {
        let g = Grid {
            origin: Vec3::ZERO,
            cell: 1.0,
            depth: 4,
        };
        let t = [
            Vec3::new(0.0, 2.5, 0.0),
            Vec3::new(40.0, 2.5, 0.0),
            Vec3::new(0.0, 2.5, 40.0),
        ];
        let mut cells = Vec::new();
        g.voxelize_triangle(t, &mut |c| cells.push(c));
        assert!(cells.iter().all(|c| c[1] == 2));
        // The triangle covers the whole 16×16 layer (its hypotenuse is far outside).
        assert_eq!(cells.len(), 256);
    }
}
