//! The adaptive octree: leaves sorted in Morton order, flags, labels and flat face adjacency.

use super::morton;
use glam::Vec3;
use std::ops::Range;

/// Index of a leaf in [`Octree`] (dense, `0..leaf_count`).
pub type LeafId = u32;

/// Bit flags of a leaf (one `u8` per leaf).
pub mod flags {
    /// The leaf is a finest cell that intersects scene geometry.
    pub const SOLID: u8 = 1;
    /// A free leaf with solid geometry directly below (−Y face): ground, roof, water surface.
    pub const SURFACE: u8 = 2;
    /// A free leaf connected to the sky through free leaves (not inside a closed building,
    /// not under the terrain).
    pub const OPEN: u8 = 4;
    /// The leaf centre is at least the creature clearance radius away from all solid leaves.
    pub const CLEAR: u8 = 8;
    /// All flag bits that a valid leaf may carry.
    pub const ALL: u8 = SOLID | SURFACE | OPEN | CLEAR;
}

/// Label id stored for leaves that have no label (free leaves in the air).
pub const NO_LABEL: u8 = u8::MAX;

/// Kind of a leaf, derived from its flags.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum LeafKind {
    /// Contains geometry.
    Solid,
    /// Free, resting on geometry.
    Surface,
    /// Free, not resting on geometry.
    Free,
}

/// One of the six faces of an axis-aligned box.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Face {
    /// 0 = x, 1 = y, 2 = z.
    pub axis: usize,
    /// `true` for the +axis face.
    pub positive: bool,
}

impl Face {
    /// All six faces, −x, +x, −y, +y, −z, +z.
    pub const ALL: [Face; 6] = [
        Face {
            axis: 0,
            positive: false,
        },
        Face {
            axis: 0,
            positive: true,
        },
        Face {
            axis: 1,
            positive: false,
        },
        Face {
            axis: 1,
            positive: true,
        },
        Face {
            axis: 2,
            positive: false,
        },
        Face {
            axis: 2,
            positive: true,
        },
    ];
}

/// Number of key bits that hold the level.
const LEVEL_BITS: u32 = 5;

/// Packs a Morton code and a level into a sortable leaf key.
#[inline]
#[cfg_attr(not(feature = "bake"), allow(dead_code))]
pub(crate) fn make_key(code: u64, level: u32) -> u64 {
    (code << LEVEL_BITS) | u64::from(level)
}

/// The arrays an [`Octree`] is made of, before [`Octree::from_parts`] checks them.
pub(crate) struct OctreeParts {
    pub origin: Vec3,
    pub cell: f32,
    pub depth: u32,
    pub keys: Vec<u64>,
    pub flags: Vec<u8>,
    pub labels: Vec<u8>,
    pub adj_offsets: Vec<u32>,
    pub adj: Vec<LeafId>,
}

/// Morton code of a leaf key.
#[inline]
pub(crate) fn key_code(key: u64) -> u64 {
    key >> LEVEL_BITS
}

/// Level of a leaf key.
#[inline]
pub(crate) fn key_level(key: u64) -> u32 {
    (key & ((1 << LEVEL_BITS) - 1)) as u32
}

/// The adaptive octree over a cubic root.
///
/// Level 0 leaves are `cell` metres wide; a level-`k` leaf is `cell · 2^k` wide; the root is
/// level `depth`. Leaves tile the root exactly and are stored in Morton order of their minimum
/// corner. Adjacency is by shared faces, across levels, symmetric, in CSR form.
#[derive(Clone, Debug, PartialEq)]
pub struct Octree {
    pub(crate) origin: Vec3,
    pub(crate) cell: f32,
    pub(crate) depth: u32,
    pub(crate) keys: Vec<u64>,
    pub(crate) flags: Vec<u8>,
    pub(crate) labels: Vec<u8>,
    pub(crate) adj_offsets: Vec<u32>,
    pub(crate) adj: Vec<LeafId>,
}

impl Octree {
    /// The one way to make an octree, used by the bake and the file loader alike: checks every
    /// invariant the run half relies on, so no query can index out of bounds on either path.
    /// `label_count` is the size of the scene's label set. The error says which invariant broke.
    pub(crate) fn from_parts(p: OctreeParts, label_count: usize) -> Result<Octree, String> {
        if !(p.origin.is_finite() && p.cell.is_finite() && p.cell > 0.0) {
            return Err("origin or voxel size is not a finite positive number".into());
        }
        if p.depth > morton::MAX_DEPTH {
            return Err(format!(
                "octree depth {}, at most {}",
                p.depth,
                morton::MAX_DEPTH
            ));
        }
        let n = p.keys.len();
        if n == 0 || n > u32::MAX as usize / 2 {
            return Err(format!("{n} leaves, need 1 to {}", u32::MAX / 2));
        }
        if p.flags.len() != n || p.labels.len() != n || p.adj_offsets.len() != n + 1 {
            return Err("flag, label and adjacency-offset arrays do not match the leaves".into());
        }
        // Leaves tile the root in Morton order, each aligned to its own size.
        let mut next_code = 0u64;
        for (i, &k) in p.keys.iter().enumerate() {
            let (code, level) = (key_code(k), key_level(k));
            if level > p.depth || code != next_code || code % morton::span(level) != 0 {
                return Err(format!("leaf {i} breaks the Morton tiling of the root"));
            }
            next_code = code + morton::span(level);
        }
        if next_code != morton::span(p.depth) {
            return Err("leaves do not cover the root".into());
        }
        if let Some(i) = p.flags.iter().position(|f| f & !flags::ALL != 0) {
            return Err(format!("leaf {i} has unknown flag bits"));
        }
        if let Some(i) = p
            .labels
            .iter()
            .position(|&l| l != NO_LABEL && usize::from(l) >= label_count)
        {
            return Err(format!(
                "leaf {i} has label id {} of {label_count}",
                p.labels[i]
            ));
        }
        if p.adj_offsets[0] != 0
            || p.adj_offsets[n] as usize != p.adj.len()
            || p.adj_offsets.windows(2).any(|w| w[0] > w[1])
        {
            return Err(
                "adjacency offsets are not a monotone run from 0 to the adjacency length".into(),
            );
        }
        if p.adj.iter().any(|&a| a as usize >= n) {
            return Err("adjacency refers to a leaf that does not exist".into());
        }
        Ok(Octree {
            origin: p.origin,
            cell: p.cell,
            depth: p.depth,
            keys: p.keys,
            flags: p.flags,
            labels: p.labels,
            adj_offsets: p.adj_offsets,
            adj: p.adj,
        })
    }

    /// Gives the arrays back (the bake builds adjacency and flags in place, then re-checks).
    #[cfg_attr(not(feature = "bake"), allow(dead_code))]
    pub(crate) fn into_parts(self) -> OctreeParts {
        OctreeParts {
            origin: self.origin,
            cell: self.cell,
            depth: self.depth,
            keys: self.keys,
            flags: self.flags,
            labels: self.labels,
            adj_offsets: self.adj_offsets,
            adj: self.adj,
        }
    }

    /// Minimum corner of the root cube, metres, scene frame.
    pub fn origin(&self) -> Vec3 {
        self.origin
    }
    /// Edge length of a finest (level 0) voxel, metres.
    pub fn min_voxel(&self) -> f32 {
        self.cell
    }
    /// Level of the root; the root is `2^depth` finest cells wide.
    pub fn depth(&self) -> u32 {
        self.depth
    }
    /// Edge length of the root cube, metres.
    pub fn root_size(&self) -> f32 {
        self.cell * (1u32 << self.depth) as f32
    }
    /// Root cube as (min, max) corners, metres.
    pub fn root_bounds(&self) -> (Vec3, Vec3) {
        (self.origin, self.origin + Vec3::splat(self.root_size()))
    }
    /// Number of leaves.
    pub fn leaf_count(&self) -> usize {
        self.keys.len()
    }
    /// Number of directed adjacency entries (twice the number of shared faces).
    pub fn adjacency_len(&self) -> usize {
        self.adj.len()
    }
    /// Morton code of the leaf's minimum finest cell.
    #[inline]
    pub fn leaf_code(&self, id: LeafId) -> u64 {
        key_code(self.keys[id as usize])
    }
    /// Level of the leaf (0 = finest).
    #[inline]
    pub fn leaf_level(&self, id: LeafId) -> u32 {
        key_level(self.keys[id as usize])
    }
    /// Minimum corner in finest-cell coordinates and edge length in cells.
    #[inline]
    pub fn leaf_cells(&self, id: LeafId) -> ([u32; 3], u32) {
        (morton::decode(self.leaf_code(id)), 1 << self.leaf_level(id))
    }
    /// Edge length of the leaf, metres.
    #[inline]
    pub fn leaf_size(&self, id: LeafId) -> f32 {
        self.cell * (1u32 << self.leaf_level(id)) as f32
    }
    /// Leaf box as (min, max) corners, metres.
    #[inline]
    pub fn leaf_bounds(&self, id: LeafId) -> (Vec3, Vec3) {
        let (c, s) = self.leaf_cells(id);
        let min = self.origin + Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32) * self.cell;
        (min, min + Vec3::splat(s as f32 * self.cell))
    }
    /// Leaf centre, metres.
    #[inline]
    pub fn leaf_center(&self, id: LeafId) -> Vec3 {
        let (min, max) = self.leaf_bounds(id);
        (min + max) * 0.5
    }
    /// Flag bits ([`flags`]).
    #[inline]
    pub fn leaf_flags(&self, id: LeafId) -> u8 {
        self.flags[id as usize]
    }
    /// Kind of the leaf.
    #[inline]
    pub fn leaf_kind(&self, id: LeafId) -> LeafKind {
        let f = self.flags[id as usize];
        if f & flags::SOLID != 0 {
            LeafKind::Solid
        } else if f & flags::SURFACE != 0 {
            LeafKind::Surface
        } else {
            LeafKind::Free
        }
    }
    /// `true` for solid leaves.
    #[inline]
    pub fn is_solid(&self, id: LeafId) -> bool {
        self.flags[id as usize] & flags::SOLID != 0
    }
    /// `true` if the creature may occupy the leaf centre: free, connected to the sky and
    /// clear of geometry by the clearance radius.
    #[inline]
    pub fn is_flyable(&self, id: LeafId) -> bool {
        let f = self.flags[id as usize];
        f & (flags::SOLID | flags::OPEN | flags::CLEAR) == flags::OPEN | flags::CLEAR
    }
    /// Label id of the leaf: its own geometry's for solid leaves, the geometry it rests on
    /// for surface leaves; `None` for free leaves in the air.
    #[inline]
    pub fn leaf_label(&self, id: LeafId) -> Option<u8> {
        let l = self.labels[id as usize];
        (l != NO_LABEL).then_some(l)
    }
    /// Face neighbours of a leaf (any level), in no particular order.
    #[inline]
    pub fn neighbours(&self, id: LeafId) -> &[LeafId] {
        let a = self.adj_offsets[id as usize] as usize;
        let b = self.adj_offsets[id as usize + 1] as usize;
        &self.adj[a..b]
    }
    /// Number of finest cells along each root edge.
    #[inline]
    pub fn cells_per_side(&self) -> u32 {
        1 << self.depth
    }

    /// Finest-cell coordinates of a point, or `None` outside the root (max faces excluded).
    #[inline]
    pub fn cell_of(&self, p: Vec3) -> Option<[u32; 3]> {
        let c = (p - self.origin) / self.cell;
        let n = self.cells_per_side() as f32;
        if !(c.x >= 0.0 && c.y >= 0.0 && c.z >= 0.0 && c.x < n && c.y < n && c.z < n) {
            return None;
        }
        let side = self.cells_per_side() - 1;
        Some([
            (c.x as u32).min(side),
            (c.y as u32).min(side),
            (c.z as u32).min(side),
        ])
    }

    /// The leaf containing a point (metres), or `None` outside the root.
    ///
    /// Points on a shared face belong to the leaf on the +axis side.
    #[inline]
    pub fn locate(&self, p: Vec3) -> Option<LeafId> {
        self.cell_of(p).map(|c| self.locate_cell(c))
    }

    /// The leaf containing finest cell `c` (which must be inside the root).
    #[inline]
    pub fn locate_cell(&self, c: [u32; 3]) -> LeafId {
        self.locate_code(morton::encode(c[0], c[1], c[2]))
    }

    /// The leaf containing the finest cell with Morton code `code`.
    #[inline]
    pub fn locate_code(&self, code: u64) -> LeafId {
        // Largest key whose code is <= code; keys are unique by code.
        let bound = (code << LEVEL_BITS) | ((1 << LEVEL_BITS) - 1);
        (self.keys.partition_point(|&k| k <= bound) - 1) as LeafId
    }

    /// Leaves inside the node with minimum Morton code `code` at `level` (a contiguous run).
    pub fn leaves_in_node(&self, code: u64, level: u32) -> Range<usize> {
        let lo = self.keys.partition_point(|&k| k >> LEVEL_BITS < code);
        let end = code + morton::span(level);
        let hi = lo + self.keys[lo..].partition_point(|&k| k >> LEVEL_BITS < end);
        lo..hi
    }

    /// Calls `f` once for every leaf overlapping the finest-cell box `lo..=hi` (inclusive
    /// cell coordinates, clamped to the root), in Morton order. Descends from the root, so the
    /// cost grows with the leaves found, not with the scene.
    pub fn for_each_leaf_in_cells(&self, lo: [u32; 3], hi: [u32; 3], f: &mut impl FnMut(LeafId)) {
        let side = self.cells_per_side() - 1;
        let hi = hi.map(|v| v.min(side));
        if (0..3).any(|a| lo[a] > hi[a]) {
            return;
        }
        self.visit_cells(0, self.depth, 0..self.keys.len(), lo, hi, f);
    }

    /// [`Octree::for_each_leaf_in_cells`] within the subdivided node `code`/`level` (whose
    /// leaves are one run): the descent starts at the node.
    pub(crate) fn for_each_leaf_in_node_cells(
        &self,
        code: u64,
        level: u32,
        lo: [u32; 3],
        hi: [u32; 3],
        f: &mut impl FnMut(LeafId),
    ) {
        let range = self.leaves_in_node(code, level);
        if !range.is_empty() {
            self.visit_cells(code, level, range, lo, hi, f);
        }
    }

    /// Visits node `code`/`level`, whose leaves (or the one leaf holding it) are among
    /// `keys[range]`: each level narrows the range, so no lookup searches the whole array.
    fn visit_cells(
        &self,
        code: u64,
        level: u32,
        range: Range<usize>,
        lo: [u32; 3],
        hi: [u32; 3],
        f: &mut impl FnMut(LeafId),
    ) {
        let m = morton::decode(code);
        let s = 1u32 << level;
        if (0..3).any(|a| m[a] > hi[a] || m[a] + s <= lo[a]) {
            return;
        }
        let keys = &self.keys[range.clone()];
        // The last leaf starting at or before the node's code holds its first cell.
        let bound = (code << LEVEL_BITS) | ((1 << LEVEL_BITS) - 1);
        let first = range.start + keys.partition_point(|&k| k <= bound).max(1) - 1;
        if key_level(self.keys[first]) >= level {
            f(first as LeafId);
            return;
        }
        let span = morton::span(level - 1);
        let mut start = first;
        for c in 0..8u64 {
            let child = code + c * span;
            let end_code = child + span;
            let end =
                start + self.keys[start..range.end].partition_point(|&k| key_code(k) < end_code);
            self.visit_cells(child, level - 1, start..end.max(start + 1), lo, hi, f);
            start = end.max(start);
        }
    }

    /// Finest-cell box `(lo, hi)` (inclusive) of the cells a metre box `lo..hi` touches,
    /// clamped to the root; `None` if it misses the root or is not finite.
    pub fn cells_of_box(&self, lo: Vec3, hi: Vec3) -> Option<([u32; 3], [u32; 3])> {
        let a = (lo - self.origin) / self.cell;
        let b = (hi - self.origin) / self.cell;
        let n = self.cells_per_side() as f32;
        if !(a.is_finite() && b.is_finite())
            || b.cmplt(Vec3::ZERO).any()
            || a.cmpge(Vec3::splat(n)).any()
        {
            return None;
        }
        let side = self.cells_per_side() - 1;
        let c = |v: f32| (v.max(0.0) as u32).min(side);
        Some(([c(a.x), c(a.y), c(a.z)], [c(b.x), c(b.y), c(b.z)]))
    }

    /// Calls `f` for every leaf overlapping the metre box `lo..hi` (see
    /// [`Octree::for_each_leaf_in_cells`]).
    pub fn for_each_leaf_in_box(&self, lo: Vec3, hi: Vec3, f: &mut impl FnMut(LeafId)) {
        if let Some((a, b)) = self.cells_of_box(lo, hi) {
            self.for_each_leaf_in_cells(a, b, f);
        }
    }

    /// Bytes held in memory by the leaf arrays and adjacency (not the triangles).
    pub fn bytes_in_memory(&self) -> usize {
        self.keys.len() * 8
            + self.flags.len()
            + self.labels.len()
            + self.adj_offsets.len() * 4
            + self.adj.len() * 4
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A root of depth 1 split into its 8 finest cells, with a valid face adjacency.
    fn eight_cells() -> OctreeParts {
        let keys: Vec<u64> = (0..8).map(|c| make_key(c, 0)).collect();
        let mut adj_offsets = vec![0u32];
        let mut adj = Vec::new();
        for a in 0..8u64 {
            let ca = morton::decode(a);
            for b in 0..8u64 {
                let cb = morton::decode(b);
                let d: u32 = (0..3).map(|i| ca[i].abs_diff(cb[i])).sum();
                if d == 1 {
                    adj.push(b as LeafId);
                }
            }
            adj_offsets.push(adj.len() as u32);
        }
        OctreeParts {
            origin: Vec3::ZERO,
            cell: 1.0,
            depth: 1,
            keys,
            flags: vec![flags::OPEN | flags::CLEAR; 8],
            labels: vec![NO_LABEL; 8],
            adj_offsets,
            adj,
        }
    }

    #[test]
    fn from_parts_accepts_a_valid_tiling_and_rejects_each_broken_invariant() {
        let o = Octree::from_parts(eight_cells(), 1).expect("valid");
        assert_eq!(o.leaf_count(), 8);
        assert_eq!(o.neighbours(0).len(), 3);
        type Break = (&'static str, fn(&mut OctreeParts));
        let breaks: [Break; 10] = [
            ("voxel size", |p| p.cell = f32::NAN),
            ("depth", |p| p.depth = morton::MAX_DEPTH + 1),
            ("order", |p| p.keys.swap(1, 2)),
            ("cover", |p| {
                p.keys.pop();
                p.flags.pop();
                p.labels.pop();
                p.adj_offsets.pop();
                let m = *p.adj_offsets.last().unwrap() as usize;
                p.adj.truncate(m);
                p.adj.iter_mut().for_each(|a| *a = (*a).min(6));
            }),
            ("alignment", |p| p.keys[0] = make_key(0, 1)),
            ("flags", |p| p.flags[3] = 0x80),
            ("label", |p| p.labels[2] = 1),
            ("offsets", |p| p.adj_offsets[4] = 0),
            ("neighbour", |p| p.adj[0] = 8),
            ("lengths", |p| {
                p.flags.pop();
            }),
        ];
        for (what, brk) in breaks {
            let mut p = eight_cells();
            brk(&mut p);
            assert!(Octree::from_parts(p, 1).is_err(), "{what} not caught");
        }
    }
}
