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
        self.keys[id as usize] >> LEVEL_BITS
    }
    /// Level of the leaf (0 = finest).
    #[inline]
    pub fn leaf_level(&self, id: LeafId) -> u32 {
        (self.keys[id as usize] & ((1 << LEVEL_BITS) - 1)) as u32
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

    /// Bytes held in memory by the leaf arrays and adjacency (not the triangles).
    pub fn bytes_in_memory(&self) -> usize {
        self.keys.len() * 8
            + self.flags.len()
            + self.labels.len()
            + self.adj_offsets.len() * 4
            + self.adj.len() * 4
    }
}
