//! Regions: the aligned cubes a version 3 `.dpscene` file stores as independently loadable,
//! separately checksummed blocks, so that a headset can keep only the part of a city around
//! its user in memory ([`crate::runtime::stream`]) and a bake can be split over machines and
//! merged bit for bit ([`merge_parts`]).
//!
//! A scene's regions tile its root: each is the cube of `2^level` finest cells holding some
//! leaves (all of them inside it), or a single leaf larger than that (sky above the ceiling).
//! Regions are in Morton order, so region `r`'s leaves are one run of leaf ids, and a leaf's
//! neighbours, stored as scene-wide leaf ids, are found in other regions by a binary search
//! over the runs. Each triangle is stored with the region holding its centroid.
//!
//! ```text
//! RIDX, 16 + 48 × count bytes
//!  0  4  region level (u32): a region is a cube of 2^level finest cells (or one larger leaf)
//!  4  4  entry count (u32)
//!  8  4  part (u32): this file holds share `part` of `parts` of the scene's regions
//! 12  4  parts (u32) ≥ 1; 0 of 1 is a whole scene
//!  then per entry, in Morton order:
//!  0  8  region key (u64): Morton code << 5 | level of the region's cube
//!  8  4  first leaf (u32): scene-wide id of the region's first leaf
//! 12  4  leaves (u32) ≥ 1
//! 16  4  adjacency entries (u32)
//! 20  4  vertices (u32)
//! 24  4  triangles (u32)
//! 28  4  CRC-32 (IEEE) of the region's block
//! 32  8  block offset from the start of RDAT (u64)
//! 40  8  block length (u64), a multiple of 8
//!
//! RDAT: the blocks, back to back in entry order. A block:
//!  keys u64[leaves] | adjacency offsets u32[leaves + 1], from 0 | adjacency u32[adj],
//!  scene-wide leaf ids | vertices f32[3 × vertices] | triangles u32[3 × triangles], the
//!  block's own vertex ids | flags u8[leaves] | label ids u8[leaves] |
//!  compatibility u8[leaves × actions] | triangle labels u8[triangles] | zero padding to 8
//! ```
//!
//! The header's CRC-32 covers the file up to `RDAT` (so a streaming reader checks the index
//! without reading the blocks); each block's CRC is in its entry.

use super::morton;
use super::octree::{LeafId, Octree, flags, key_code, key_level, make_key};
use super::{SceneError, SceneMesh};
use glam::Vec3;
use std::ops::Range;
use std::sync::Arc;

/// Default edge of a region, metres: a few of the planner's steps, and small enough that
/// the regions around a user are a small share of a city.
pub const DEFAULT_REGION_SIZE: f32 = 64.0;
/// Bytes of one index entry.
pub(crate) const ENTRY_SIZE: usize = 48;
/// Bytes of the index before its entries.
pub(crate) const INDEX_HEAD: usize = 16;
/// Most parts a bake may be split into.
pub const MAX_PARTS: u32 = 65_536;

/// One region of a scene, as its index entry describes it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct RegionEntry {
    /// Morton key of the region's cube (code << 5 | level).
    pub key: u64,
    /// Scene-wide id of its first leaf.
    pub first_leaf: u32,
    /// Its leaves (≥ 1).
    pub leaves: u32,
    /// Its directed face adjacencies.
    pub adjacency: u32,
    /// Vertices of its triangles.
    pub vertices: u32,
    /// Triangles whose centroid lies in it.
    pub triangles: u32,
    /// CRC-32 of its block.
    pub crc: u32,
    /// Offset of its block from the start of `RDAT`, bytes.
    pub offset: u64,
    /// Length of its block, bytes.
    pub length: u64,
}

impl RegionEntry {
    /// Morton code of the cube's minimum cell.
    pub fn code(&self) -> u64 {
        key_code(self.key)
    }

    /// Level of the cube (its edge is `2^level` finest cells).
    pub fn level(&self) -> u32 {
        key_level(self.key)
    }

    /// Scene-wide ids of its leaves.
    pub fn leaf_range(&self) -> Range<u32> {
        self.first_leaf..self.first_leaf + self.leaves
    }

    /// The cube's (min, max) corners in metres, scene frame, for a root at `origin` with
    /// finest cells of `cell` metres.
    pub fn bounds(&self, origin: Vec3, cell: f32) -> (Vec3, Vec3) {
        let m = morton::decode(self.code());
        let lo = origin + Vec3::new(m[0] as f32, m[1] as f32, m[2] as f32) * cell;
        (lo, lo + Vec3::splat((1u64 << self.level()) as f32 * cell))
    }

    pub(crate) fn encode(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.key.to_le_bytes());
        for v in [
            self.first_leaf,
            self.leaves,
            self.adjacency,
            self.vertices,
            self.triangles,
            self.crc,
        ] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out.extend_from_slice(&self.offset.to_le_bytes());
        out.extend_from_slice(&self.length.to_le_bytes());
    }

    fn decode(b: &[u8]) -> RegionEntry {
        let u32_at = |at: usize| u32::from_le_bytes(b[at..at + 4].try_into().expect("4"));
        let u64_at = |at: usize| u64::from_le_bytes(b[at..at + 8].try_into().expect("8"));
        RegionEntry {
            key: u64_at(0),
            first_leaf: u32_at(8),
            leaves: u32_at(12),
            adjacency: u32_at(16),
            vertices: u32_at(20),
            triangles: u32_at(24),
            crc: u32_at(28),
            offset: u64_at(32),
            length: u64_at(40),
        }
    }

    /// Bytes of a block with these counts and `actions` actions, or `None` past `u64`.
    fn block_len(&self, actions: u64) -> Option<u64> {
        let (n, m, v, t) = (
            u64::from(self.leaves),
            u64::from(self.adjacency),
            u64::from(self.vertices),
            u64::from(self.triangles),
        );
        let words = (n + 1)
            .checked_add(m)?
            .checked_add(3 * v)?
            .checked_add(3 * t)?;
        let bytes = (8 * n)
            .checked_add(4 * words)?
            .checked_add(2 * n)?
            .checked_add(n.checked_mul(actions)?)?
            .checked_add(t)?;
        Some(bytes.next_multiple_of(8))
    }
}

/// The index of a version 3 file: the region level, which share of a split bake the file
/// holds, and its regions' entries.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RegionIndex {
    /// Region level: a region is a cube of `2^level` finest cells (or one larger leaf).
    pub level: u32,
    /// Which share of the scene's regions this file holds (0-based).
    pub part: u32,
    /// Shares the regions were split into; a whole scene is part 0 of 1.
    pub parts: u32,
    /// The regions in this file, in Morton order.
    pub entries: Vec<RegionEntry>,
}

/// The scene-wide facts a region's block is checked against.
#[derive(Clone, Copy, Debug)]
pub(crate) struct BlockContext {
    /// Root min corner, metres, and finest voxel edge, metres: where a triangle's centroid is.
    pub origin: Vec3,
    pub cell: f32,
    pub depth: u32,
    pub leaves: u64,
    pub actions: usize,
    pub labels: usize,
}

impl RegionIndex {
    /// Encodes `RIDX`.
    pub(crate) fn encode(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(INDEX_HEAD + ENTRY_SIZE * self.entries.len());
        for v in [self.level, self.entries.len() as u32, self.part, self.parts] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        for e in &self.entries {
            e.encode(&mut out);
        }
        out
    }

    /// Parses and checks `RIDX` against the scene's facts and the length of `RDAT`: entries in
    /// strictly increasing Morton order, each cube aligned inside the root, blocks back to back
    /// with the length their counts imply, and (for a whole scene) the regions tiling the root
    /// with leaf runs that add up to the scene's leaves.
    pub(crate) fn decode(
        b: &[u8],
        ctx: &BlockContext,
        rdat_len: u64,
    ) -> Result<RegionIndex, SceneError> {
        let bad = |s: String| SceneError::Malformed(format!("RIDX: {s}"));
        if b.len() < INDEX_HEAD {
            return Err(bad(format!("{} bytes, at least {INDEX_HEAD}", b.len())));
        }
        let u32_at = |at: usize| u32::from_le_bytes(b[at..at + 4].try_into().expect("4"));
        let (level, count, part, parts) = (u32_at(0), u32_at(4), u32_at(8), u32_at(12));
        if level > ctx.depth {
            return Err(bad(format!(
                "region level {level} above the root's {}",
                ctx.depth
            )));
        }
        if !(1..=MAX_PARTS).contains(&parts) || part >= parts {
            return Err(bad(format!("part {part} of {parts}")));
        }
        if (b.len() - INDEX_HEAD) as u64 != u64::from(count) * ENTRY_SIZE as u64 {
            return Err(bad(format!(
                "{count} entries need {} bytes, the section has {}",
                u64::from(count) * ENTRY_SIZE as u64,
                b.len() - INDEX_HEAD
            )));
        }
        let entries: Vec<RegionEntry> = b[INDEX_HEAD..]
            .chunks_exact(ENTRY_SIZE)
            .map(RegionEntry::decode)
            .collect();
        let root = morton::span(ctx.depth);
        let mut at = 0u64;
        let mut prev_end = 0u64;
        for (i, e) in entries.iter().enumerate() {
            let (code, lvl) = (e.code(), e.level());
            if e.key >> 63 != 0 || lvl > ctx.depth || code % morton::span(lvl) != 0 {
                return Err(bad(format!(
                    "entry {i}: key {:#x} is not an aligned cube",
                    e.key
                )));
            }
            if code
                .checked_add(morton::span(lvl))
                .is_none_or(|end| end > root)
            {
                return Err(bad(format!("entry {i}: cube outside the root")));
            }
            if lvl < level || (lvl > level && e.leaves != 1) {
                return Err(bad(format!(
                    "entry {i}: a level {lvl} cube with {} leaves (regions are level {level}, or one larger leaf)",
                    e.leaves
                )));
            }
            if i > 0 && code < prev_end {
                return Err(bad(format!(
                    "entry {i} overlaps or precedes the one before"
                )));
            }
            if e.leaves == 0 || u64::from(e.first_leaf) + u64::from(e.leaves) > ctx.leaves {
                return Err(bad(format!(
                    "entry {i}: leaves {}..+{} of {}",
                    e.first_leaf, e.leaves, ctx.leaves
                )));
            }
            if e.offset != at {
                return Err(bad(format!(
                    "entry {i}: block at {}, the writer puts it at {at}",
                    e.offset
                )));
            }
            let need = e.block_len(ctx.actions as u64);
            if need != Some(e.length) {
                return Err(bad(format!(
                    "entry {i}: block of {} bytes, its counts imply {need:?}",
                    e.length
                )));
            }
            at = at
                .checked_add(e.length)
                .ok_or_else(|| bad("blocks overflow".into()))?;
            prev_end = code + morton::span(lvl);
        }
        if at != rdat_len {
            return Err(bad(format!(
                "the blocks end at {at}, RDAT has {rdat_len} bytes"
            )));
        }
        let index = RegionIndex {
            level,
            part,
            parts,
            entries,
        };
        if parts == 1 {
            index.check_whole(ctx)?;
        }
        Ok(index)
    }

    /// For a whole scene: regions tile the root and their leaf runs follow each other from 0
    /// to the scene's leaf count.
    pub(crate) fn check_whole(&self, ctx: &BlockContext) -> Result<(), SceneError> {
        let mut next_code = 0u64;
        let mut next_leaf = 0u64;
        for (i, e) in self.entries.iter().enumerate() {
            if e.code() != next_code || u64::from(e.first_leaf) != next_leaf {
                return Err(SceneError::Malformed(format!(
                    "RIDX: entry {i} leaves a gap (cube at {:#x}, expected {next_code:#x}; first leaf {}, expected {next_leaf})",
                    e.code(),
                    e.first_leaf
                )));
            }
            next_code += morton::span(e.level());
            next_leaf += u64::from(e.leaves);
        }
        if next_code != morton::span(ctx.depth) || next_leaf != ctx.leaves {
            return Err(SceneError::Malformed(format!(
                "RIDX: the regions cover {next_leaf} of {} leaves and do not tile the root",
                ctx.leaves
            )));
        }
        Ok(())
    }
}

/// The decoded contents of one region's block.
#[derive(Clone, Debug, PartialEq)]
pub struct RegionData {
    /// Leaf keys, in Morton order, all inside the region's cube.
    pub(crate) keys: Vec<u64>,
    pub(crate) flags: Vec<u8>,
    pub(crate) labels: Vec<u8>,
    /// Compatibility, leaf-major.
    pub(crate) compat: Vec<u8>,
    /// Adjacency offsets from 0.
    pub(crate) adj_offsets: Vec<u32>,
    /// Neighbours as scene-wide leaf ids.
    pub(crate) adj: Vec<LeafId>,
    /// The region's triangles.
    pub(crate) mesh: Arc<SceneMesh>,
}

impl RegionData {
    /// Bytes this region holds in memory.
    pub fn bytes_in_memory(&self) -> usize {
        self.keys.len() * 8
            + self.flags.len()
            + self.labels.len()
            + self.compat.len()
            + 4 * (self.adj_offsets.len() + self.adj.len())
            + self.mesh.vertices.len() * 12
            + self.mesh.triangles.len() * 13
    }

    /// Its leaves.
    pub fn leaf_count(&self) -> usize {
        self.keys.len()
    }
}

fn crc(b: &[u8]) -> u32 {
    let mut h = crc32fast::Hasher::new();
    h.update(b);
    h.finalize()
}

/// Decodes and checks region `e`'s block `b`: its CRC, its keys tiling its cube in Morton
/// order, flags, labels, adjacency bounds (scene-wide ids), triangle vertex ids and finite
/// vertices. A block that passes can be put into a scene without further checks.
pub(crate) fn decode_block(
    b: &[u8],
    e: &RegionEntry,
    ctx: &BlockContext,
) -> Result<RegionData, SceneError> {
    let bad = |s: String| {
        SceneError::Malformed(format!(
            "region at {:#x} (level {}): {s}",
            e.code(),
            e.level()
        ))
    };
    // The index checked this already; checked again so that no caller can get it wrong.
    if b.len() as u64 != e.length || e.block_len(ctx.actions as u64) != Some(e.length) {
        return Err(bad(format!(
            "{} bytes, the index says {} and its counts {:?}",
            b.len(),
            e.length,
            e.block_len(ctx.actions as u64)
        )));
    }
    let computed = crc(b);
    if computed != e.crc {
        return Err(SceneError::Checksum {
            stored: e.crc,
            computed,
        });
    }
    let (n, m, v, t) = (
        e.leaves as usize,
        e.adjacency as usize,
        e.vertices as usize,
        e.triangles as usize,
    );
    let mut at = 0usize;
    let mut take = |len: usize| {
        let s = &b[at..at + len];
        at += len;
        s
    };
    let u64s = |s: &[u8]| -> Vec<u64> {
        s.chunks_exact(8)
            .map(|c| u64::from_le_bytes(c.try_into().expect("8")))
            .collect()
    };
    let u32s = |s: &[u8]| -> Vec<u32> {
        s.chunks_exact(4)
            .map(|c| u32::from_le_bytes(c.try_into().expect("4")))
            .collect()
    };
    // The index checked the block's length against these counts.
    let keys = u64s(take(8 * n));
    let adj_offsets = u32s(take(4 * (n + 1)));
    let adj = u32s(take(4 * m));
    let verts = u32s(take(12 * v));
    let tris = u32s(take(12 * t));
    let flag_b = take(n).to_vec();
    let label_b = take(n).to_vec();
    let compat = take(n * ctx.actions).to_vec();
    let tlab = take(t).to_vec();
    if let Some(i) = b[at..].iter().position(|&x| x != 0) {
        return Err(bad(format!("padding byte {} is not zero", at + i)));
    }
    let mut next = e.code();
    for (i, &k) in keys.iter().enumerate() {
        let (code, level) = (key_code(k), key_level(k));
        if k >> 63 != 0 || level > e.level() || code != next || code % morton::span(level) != 0 {
            return Err(bad(format!(
                "leaf {i} breaks the Morton tiling of the region"
            )));
        }
        next = code + morton::span(level);
    }
    if next != e.code() + morton::span(e.level()) {
        return Err(bad("its leaves do not cover its cube".into()));
    }
    if let Some(i) = flag_b.iter().position(|f| f & !flags::ALL != 0) {
        return Err(bad(format!("leaf {i} has unknown flag bits")));
    }
    if let Some(i) = label_b
        .iter()
        .position(|&l| l != super::octree::NO_LABEL && usize::from(l) >= ctx.labels)
    {
        return Err(bad(format!("leaf {i} has label id {}", label_b[i])));
    }
    if adj_offsets[0] != 0
        || adj_offsets[n] as usize != m
        || adj_offsets.windows(2).any(|w| w[0] > w[1])
    {
        return Err(bad("adjacency offsets are not a monotone run from 0".into()));
    }
    if adj.iter().any(|&a| u64::from(a) >= ctx.leaves) {
        return Err(bad("adjacency refers to a leaf that does not exist".into()));
    }
    let vertices: Vec<Vec3> = verts
        .chunks_exact(3)
        .map(|c| {
            Vec3::new(
                f32::from_bits(c[0]),
                f32::from_bits(c[1]),
                f32::from_bits(c[2]),
            )
        })
        .collect();
    if !vertices.iter().all(|p| p.is_finite()) {
        return Err(bad("a vertex is not finite".into()));
    }
    let triangles: Vec<[u32; 3]> = tris.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    // The writer numbers a block's vertices in order of first use and keeps only used ones,
    // and puts a triangle in the region of its centroid: anything else would load but not
    // re-save to the same bytes.
    let mut next = 0u32;
    for &i in triangles.iter().flatten() {
        if i > next || i as usize >= v {
            return Err(bad(format!(
                "triangle vertex {i}: vertices must be numbered in order of first use (next new one {next})"
            )));
        }
        next += u32::from(i == next);
    }
    if next as usize != v {
        return Err(bad(format!(
            "{} of its {v} vertices are used by no triangle",
            v - next as usize
        )));
    }
    let side = 1u32 << ctx.depth;
    let span = morton::span(e.level());
    for (k, t) in triangles.iter().enumerate() {
        let code = centroid_code(t.map(|i| vertices[i as usize]), ctx.origin, ctx.cell, side);
        if !(e.code()..e.code() + span).contains(&code) {
            return Err(bad(format!(
                "triangle {k}'s centroid lies in another region"
            )));
        }
    }
    if tlab.iter().any(|&l| usize::from(l) >= ctx.labels) {
        return Err(bad("a triangle has an unknown label id".into()));
    }
    Ok(RegionData {
        keys,
        flags: flag_b,
        labels: label_b,
        compat,
        adj_offsets,
        adj,
        mesh: Arc::new(SceneMesh {
            vertices,
            triangles,
            labels: tlab,
        }),
    })
}

/// The region level for regions of about `size` metres over finest cells of `cell` metres:
/// the smallest power of two cells at least that wide, at most the root.
pub fn level_for_size(size: f32, cell: f32, depth: u32) -> u32 {
    let cells = (size / cell).max(1.0);
    (cells.log2().ceil() as u32).min(depth)
}

/// `(key, first leaf, leaves)` of each region of `o` at `level`, in Morton order.
pub(crate) fn partition(o: &Octree, level: u32) -> Vec<(u64, u32, u32)> {
    let mut out: Vec<(u64, u32, u32)> = Vec::new();
    let mask = !(morton::span(level) - 1);
    let mut cur: Option<u64> = None;
    for (i, &k) in o.keys.iter().enumerate() {
        let (code, lvl) = (key_code(k), key_level(k));
        if lvl >= level {
            out.push((k, i as u32, 1));
            cur = None;
            continue;
        }
        let rc = code & mask;
        match (cur, out.last_mut()) {
            (Some(c), Some(last)) if c == rc => last.2 += 1,
            _ => {
                out.push((make_key(rc, level), i as u32, 1));
                cur = Some(rc);
            }
        }
    }
    out
}

/// The region (index into `regions`, from [`partition`]) holding each triangle's centroid
/// (clamped into the root).
pub(crate) fn triangle_regions(
    o: &Octree,
    regions: &[(u64, u32, u32)],
    mesh: &SceneMesh,
) -> Vec<u32> {
    let n = o.cells_per_side();
    let codes: Vec<u64> = regions.iter().map(|r| key_code(r.0)).collect();
    mesh.triangles
        .iter()
        .map(|t| {
            let code = centroid_code(t.map(|i| mesh.vertices[i as usize]), o.origin, o.cell, n);
            (codes.partition_point(|&c| c <= code) - 1) as u32
        })
        .collect()
}

/// Morton code of the finest cell holding a triangle's centroid, clamped into a root of `n`
/// cells per side at `origin` with cells of `cell` metres: the one rule the writer and the
/// loader share.
fn centroid_code([a, b, c]: [Vec3; 3], origin: Vec3, cell: f32, n: u32) -> u64 {
    let f = ((a + b + c) / 3.0 - origin) / cell;
    // NaN and negatives clamp to 0 (`as` saturates; vertices are finite, a far centroid may overflow).
    let cl = |x: f32| (x.floor().max(0.0) as u32).min(n - 1);
    morton::encode(cl(f.x), cl(f.y), cl(f.z))
}

/// Contiguous shares of `weights` (one per region) for `parts` machines, each near an equal
/// share of the total: the split a region bake (`--region I/N`) and the writer agree on.
pub fn share_ranges(weights: &[u64], parts: u32) -> Vec<Range<usize>> {
    let total: u64 = weights.iter().sum();
    let parts = parts.max(1) as u64;
    let mut out = Vec::with_capacity(parts as usize);
    let (mut start, mut acc) = (0usize, 0u64);
    for p in 1..=parts {
        // The share ends where the running total first reaches p/parts of the whole.
        let goal = (total as u128 * p as u128 / parts as u128) as u64;
        let mut end = start;
        while end < weights.len() && (acc < goal || p == parts) {
            acc += weights[end];
            end += 1;
        }
        out.push(start..end);
        start = end;
    }
    out
}

/// The weight of a region for [`share_ranges`]: its leaves (what the predictor's images and
/// a block's bytes grow with), plus one so that single sky leaves count.
pub(crate) fn region_weight(leaves: u32) -> u64 {
    u64::from(leaves) + 1
}

impl super::Scene {
    /// The leaves of share `part` of `parts` of the scene's regions at `level` (the share
    /// [`super::Scene::part_bytes`] writes): one run, since shares are runs of regions in
    /// Morton order.
    pub fn share_leaf_range(&self, level: u32, part: u32, parts: u32) -> Range<LeafId> {
        let regions = partition(&self.octree, level.min(self.octree.depth));
        let weights: Vec<u64> = regions.iter().map(|r| region_weight(r.2)).collect();
        let parts = parts.clamp(1, MAX_PARTS);
        let s = share_ranges(&weights, parts)[part.min(parts - 1) as usize].clone();
        let first = |i: usize| {
            regions
                .get(i)
                .map_or(self.octree.leaf_count() as u32, |r| r.1)
        };
        first(s.start)..first(s.end)
    }
}

/// Encodes region `(key, first, count)` of a scene's arrays, with `tris` (indices into
/// `mesh`, in order) as its triangles. Returns the entry (offset 0) and the block.
pub(crate) fn encode_block(
    o: &Octree,
    compat: &[u8],
    actions: usize,
    mesh: &SceneMesh,
    (key, first, count): (u64, u32, u32),
    tris: &[u32],
) -> (RegionEntry, Vec<u8>) {
    let r = first as usize..(first + count) as usize;
    let a0 = o.adj_offsets[r.start];
    let adj = &o.adj[a0 as usize..o.adj_offsets[r.end] as usize];
    // Vertices in order of first use by the region's triangles.
    let mut local: std::collections::HashMap<u32, u32> = std::collections::HashMap::new();
    let mut verts: Vec<Vec3> = Vec::new();
    let mut local_tris: Vec<[u32; 3]> = Vec::with_capacity(tris.len());
    for &t in tris {
        let tri = mesh.triangles[t as usize].map(|g| {
            *local.entry(g).or_insert_with(|| {
                verts.push(mesh.vertices[g as usize]);
                (verts.len() - 1) as u32
            })
        });
        local_tris.push(tri);
    }
    let mut b = Vec::new();
    for k in &o.keys[r.clone()] {
        b.extend_from_slice(&k.to_le_bytes());
    }
    for off in &o.adj_offsets[r.start..=r.end] {
        b.extend_from_slice(&(off - a0).to_le_bytes());
    }
    for x in adj {
        b.extend_from_slice(&x.to_le_bytes());
    }
    for p in &verts {
        for c in p.to_array() {
            b.extend_from_slice(&c.to_bits().to_le_bytes());
        }
    }
    for t in &local_tris {
        for i in t {
            b.extend_from_slice(&i.to_le_bytes());
        }
    }
    b.extend_from_slice(&o.flags[r.clone()]);
    b.extend_from_slice(&o.labels[r.clone()]);
    b.extend_from_slice(&compat[r.start * actions..r.end * actions]);
    b.extend(tris.iter().map(|&t| mesh.labels[t as usize]));
    b.resize(b.len().next_multiple_of(8), 0);
    let entry = RegionEntry {
        key,
        first_leaf: first,
        leaves: count,
        adjacency: adj.len() as u32,
        vertices: verts.len() as u32,
        triangles: tris.len() as u32,
        crc: crc(&b),
        offset: 0,
        length: b.len() as u64,
    };
    (entry, b)
}

/// Splits a parsed file's `RDAT` into blocks by `index`, decodes each and joins them into the
/// arrays of a whole scene (leaf arrays in region order, which is Morton order) and its mesh
/// pieces (one per region).
pub(crate) fn join_blocks(
    index: &RegionIndex,
    rdat: &[u8],
    ctx: &BlockContext,
) -> Result<(JoinedRegions, Vec<Arc<SceneMesh>>), SceneError> {
    let n = ctx.leaves as usize;
    let mut j = JoinedRegions {
        keys: Vec::with_capacity(n),
        flags: Vec::with_capacity(n),
        labels: Vec::with_capacity(n),
        compat: Vec::with_capacity(n * ctx.actions),
        adj_offsets: Vec::with_capacity(n + 1),
        adj: Vec::new(),
    };
    j.adj_offsets.push(0);
    let mut pieces = Vec::with_capacity(index.entries.len());
    for e in &index.entries {
        let b = &rdat[e.offset as usize..(e.offset + e.length) as usize];
        let d = decode_block(b, e, ctx)?;
        let base = j.adj.len() as u32;
        j.keys.extend_from_slice(&d.keys);
        j.flags.extend_from_slice(&d.flags);
        j.labels.extend_from_slice(&d.labels);
        j.compat.extend_from_slice(&d.compat);
        j.adj_offsets
            .extend(d.adj_offsets[1..].iter().map(|&x| x + base));
        j.adj.extend_from_slice(&d.adj);
        pieces.push(d.mesh);
    }
    Ok((j, pieces))
}

/// A whole scene's leaf arrays joined from its regions.
pub(crate) struct JoinedRegions {
    pub keys: Vec<u64>,
    pub flags: Vec<u8>,
    pub labels: Vec<u8>,
    pub compat: Vec<u8>,
    pub adj_offsets: Vec<u32>,
    pub adj: Vec<LeafId>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shares_are_contiguous_cover_everything_and_are_near_equal() {
        for (weights, parts) in [
            (vec![1u64; 10], 4u32),
            (vec![5, 1, 1, 1, 1, 1, 5, 2, 2], 3),
            (vec![3], 4),
            (vec![], 2),
            ((1..=50).collect::<Vec<u64>>(), 7),
        ] {
            let s = share_ranges(&weights, parts);
            assert_eq!(s.len(), parts as usize);
            assert_eq!(s.first().map(|r| r.start), Some(0));
            assert_eq!(s.last().map(|r| r.end), Some(weights.len()));
            for w in s.windows(2) {
                assert_eq!(w[0].end, w[1].start);
            }
            let total: u64 = weights.iter().sum();
            let max_w = weights.iter().copied().max().unwrap_or(0);
            for r in &s {
                let got: u64 = weights[r.clone()].iter().sum();
                // No share exceeds an equal share by more than one region's weight.
                assert!(
                    got <= total / u64::from(parts) + 2 * max_w,
                    "{weights:?} / {parts}: {s:?}"
                );
            }
        }
    }

    #[test]
    fn level_for_size_is_the_smallest_power_of_two_at_least_that_wide() {
        assert_eq!(level_for_size(64.0, 2.0, 12), 5);
        assert_eq!(level_for_size(65.0, 2.0, 12), 6);
        assert_eq!(level_for_size(1.0, 2.0, 12), 0);
        assert_eq!(level_for_size(1e9, 2.0, 12), 12);
    }
}
