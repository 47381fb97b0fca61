//! Octree building for the bake: the leaves of the adaptive split, face adjacency across
//! levels, and the surface, open-to-sky and clearance flags. `bake()` runs them in order;
//! the result is checked by `Octree::from_parts` like any loaded file.

use crate::scene::LabelId;
use crate::scene::morton;
use crate::scene::octree::{LeafId, NO_LABEL, Octree, flags, make_key};
use glam::Vec3;
use rayon::prelude::*;

/// Where empty nodes must still split.
pub(crate) struct LeafLimits {
    pub(crate) max_leaf_level: u32,
    /// Cell row (y) above which `max_leaf_level` no longer applies.
    pub(crate) ceiling_cell: u32,
}

#[allow(clippy::too_many_arguments)]
pub(crate) fn emit_leaves(
    code: u64,
    level: u32,
    limits: &LeafLimits,
    solid: &[u64],
    solid_label: &[LabelId],
    offset: usize,
    keys: &mut Vec<u64>,
    leaf_flags: &mut Vec<u8>,
    labels: &mut Vec<LabelId>,
) {
    if solid.is_empty()
        && (level <= limits.max_leaf_level || morton::decode(code)[1] >= limits.ceiling_cell)
    {
        keys.push(make_key(code, level));
        leaf_flags.push(0);
        labels.push(NO_LABEL);
        return;
    }
    if level == 0 {
        keys.push(make_key(code, 0));
        leaf_flags.push(flags::SOLID);
        labels.push(solid_label[offset]);
        return;
    }
    let span = morton::span(level - 1);
    let mut rest = solid;
    let mut off = offset;
    for c in 0..8u64 {
        let start = code + c * span;
        let k = rest.partition_point(|&s| s < start + span);
        emit_leaves(
            start,
            level - 1,
            limits,
            &rest[..k],
            solid_label,
            off,
            keys,
            leaf_flags,
            labels,
        );
        rest = &rest[k..];
        off += k;
    }
}

/// Face neighbours of leaf `i`, appended to `out`.
pub(crate) fn leaf_neighbours(o: &Octree, i: LeafId, out: &mut Vec<LeafId>) {
    let (m, s) = o.leaf_cells(i);
    let n = o.cells_per_side();
    let level = o.leaf_level(i);
    for axis in 0..3 {
        for positive in [false, true] {
            let mut nb = m;
            if positive {
                if m[axis] + s >= n {
                    continue;
                }
                nb[axis] = m[axis] + s;
            } else {
                if m[axis] == 0 {
                    continue;
                }
                nb[axis] = m[axis] - s;
            }
            let code = morton::encode(nb[0], nb[1], nb[2]);
            let j = o.locate_code(code);
            if o.leaf_level(j) >= level {
                out.push(j);
                continue;
            }
            // The same-size node across the face is subdivided: its leaves on the face are
            // those overlapping its layer of cells next to the face, found in Morton (= id)
            // order by a descent that skips the rest of the node.
            let mut lo = nb;
            let mut hi = nb.map(|v| v + s - 1);
            if !positive {
                lo[axis] = m[axis] - 1;
            }
            hi[axis] = lo[axis];
            o.for_each_leaf_in_node_cells(code, level, lo, hi, &mut |k| out.push(k));
        }
    }
}

pub(super) fn build_adjacency(o: &mut Octree) {
    let n = o.leaf_count();
    const CHUNK: usize = 1 << 14;
    let parts: Vec<(Vec<u32>, Vec<LeafId>)> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let mut counts = Vec::with_capacity(CHUNK);
            let mut list = Vec::with_capacity(CHUNK * 7);
            for i in c * CHUNK..((c + 1) * CHUNK).min(n) {
                let before = list.len();
                leaf_neighbours(o, i as LeafId, &mut list);
                counts.push((list.len() - before) as u32);
            }
            (counts, list)
        })
        .collect();
    let total: usize = parts.iter().map(|p| p.1.len()).sum();
    let mut offsets = Vec::with_capacity(n + 1);
    let mut adj = Vec::with_capacity(total);
    offsets.push(0u32);
    for (counts, list) in parts {
        for c in counts {
            let last = *offsets.last().expect("non-empty");
            offsets.push(last + c);
        }
        adj.extend(list);
    }
    o.adj_offsets = offsets;
    o.adj = adj;
}

/// Surface flag and label of leaf `i` from its neighbours: a free leaf with a solid leaf under
/// its −Y face is a surface and takes the label covering most of that face, ties to the higher
/// priority. Solid leaves keep their own flags and label.
pub(crate) fn surface_of(o: &Octree, prio: &[u8], i: LeafId) -> (u8, LabelId) {
    if o.is_solid(i) {
        return (flags::SOLID, o.labels[i as usize]);
    }
    let (m, _) = o.leaf_cells(i);
    let mut best: Option<(u64, u8, LabelId)> = None;
    let mut area: Vec<(LabelId, u64)> = Vec::new();
    for &j in o.neighbours(i) {
        let (jm, js) = o.leaf_cells(j);
        if o.is_solid(j) && jm[1] + js == m[1] {
            let l = o.labels[j as usize];
            match area.iter_mut().find(|(x, _)| *x == l) {
                Some(e) => e.1 += 1,
                None => area.push((l, 1)),
            }
        }
    }
    for (l, a) in area {
        let cand = (a, prio.get(l as usize).copied().unwrap_or(0), l);
        if best.is_none_or(|b| (cand.0, cand.1) > (b.0, b.1)) {
            best = Some(cand);
        }
    }
    match best {
        Some((_, _, l)) => (flags::SURFACE, l),
        None => (0, NO_LABEL),
    }
}

/// Marks free leaves with a solid leaf under their −Y face as surfaces ([`surface_of`]).
pub(super) fn mark_surfaces(o: &mut Octree, prio: &[u8]) {
    let n = o.leaf_count();
    let updates: Vec<(u8, LabelId)> = (0..n as LeafId)
        .into_par_iter()
        .map(|i| surface_of(o, prio, i))
        .collect();
    for (i, (f, l)) in updates.into_iter().enumerate() {
        o.flags[i] = (o.flags[i] & !(flags::SURFACE | flags::SOLID)) | f;
        o.labels[i] = l;
    }
}

/// Flood fill from the leaves touching the root's top face through free leaves.
///
/// Leaves touching the root's bottom face are never entered: the bottom layer lies below all
/// geometry (see `fit_grid`), and a terrain with skirts is then sealed without a floor.
pub(crate) fn mark_open(o: &mut Octree) {
    for f in &mut o.flags {
        *f &= !flags::OPEN;
    }
    let n = o.cells_per_side();
    let mut stack: Vec<LeafId> = Vec::new();
    for i in 0..o.leaf_count() as LeafId {
        let (m, s) = o.leaf_cells(i);
        if !o.is_solid(i) && m[1] + s == n {
            o.flags[i as usize] |= flags::OPEN;
            stack.push(i);
        }
    }
    while let Some(i) = stack.pop() {
        let (a, b) = (
            o.adj_offsets[i as usize] as usize,
            o.adj_offsets[i as usize + 1] as usize,
        );
        for k in a..b {
            let j = o.adj[k] as usize;
            if o.flags[j] & (flags::SOLID | flags::OPEN) == 0 && o.leaf_cells(j as LeafId).0[1] != 0
            {
                o.flags[j] |= flags::OPEN;
                stack.push(j as LeafId);
            }
        }
    }
}

/// `true` if a solid cell (sorted Morton codes) lies closer than `r` (cells) to point `p`
/// (cells), searching the node `code`/`level`.
pub(super) fn solid_within(solid: &[u64], code: u64, level: u32, p: Vec3, r2: f32) -> bool {
    if solid.is_empty() {
        return false;
    }
    let m = morton::decode(code);
    let lo = Vec3::new(m[0] as f32, m[1] as f32, m[2] as f32);
    let hi = lo + Vec3::splat((1u32 << level) as f32);
    if crate::scene::point_box_dist2(p, lo, hi) >= r2 {
        return false;
    }
    if level == 0 {
        return true;
    }
    let span = morton::span(level - 1);
    let mut rest = solid;
    for c in 0..8u64 {
        let start = code + c * span;
        let k = rest.partition_point(|&s| s < start + span);
        if solid_within(&rest[..k], start, level - 1, p, r2) {
            return true;
        }
        rest = &rest[k..];
    }
    false
}

/// Sets [`flags::CLEAR`] on free leaves whose centre is at least `clearance` from every solid
/// cell. Solid cells contain all geometry, so this never clears a centre closer than that to a
/// triangle (it may refuse centres up to a voxel diagonal farther: the safe side for wings).
pub(super) fn mark_clear(o: &mut Octree, solid: &[u64], clearance: f32) {
    let r = clearance / o.cell;
    let r2 = r * r;
    let depth = o.depth;
    let clear: Vec<bool> = (0..o.leaf_count() as LeafId)
        .into_par_iter()
        .map(|i| {
            if o.is_solid(i) {
                return false;
            }
            let (m, s) = o.leaf_cells(i);
            // A free leaf holds no solid: its centre is at least s/2 from any.
            if s as f32 * 0.5 >= r {
                return true;
            }
            let c = Vec3::new(m[0] as f32, m[1] as f32, m[2] as f32) + Vec3::splat(s as f32 * 0.5);
            !solid_within(solid, 0, depth, c, r2)
        })
        .collect();
    for (i, c) in clear.into_iter().enumerate() {
        if c {
            o.flags[i] |= flags::CLEAR;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bake::procedural::{Preset, generate};
    use crate::bake::{BakeParams, bake};

    /// Face neighbours by the definition: every leaf sharing a face with `i`, per face (−x,
    /// +x, −y, +y, −z, +z), in id order.
    fn neighbours_by_scan(o: &Octree, i: LeafId) -> Vec<LeafId> {
        let (m, s) = o.leaf_cells(i);
        let mut out = Vec::new();
        for axis in 0..3 {
            for positive in [false, true] {
                for k in 0..o.leaf_count() as LeafId {
                    let (km, ks) = o.leaf_cells(k);
                    let across = if positive {
                        km[axis] == m[axis] + s
                    } else {
                        km[axis] + ks == m[axis]
                    };
                    let overlap = (0..3)
                        .filter(|&a| a != axis)
                        .all(|a| km[a] < m[a] + s && m[a] < km[a] + ks);
                    if across && overlap {
                        out.push(k);
                    }
                }
            }
        }
        out
    }

    /// The adjacency a bake builds (descents over the face layers) equals the definition,
    /// leaf for leaf and in order, on small scenes of three seeds at two voxel sizes.
    #[test]
    fn leaf_neighbours_are_the_face_leaves_in_face_then_id_order() {
        let mut checked = 0;
        for (seed, voxel) in [(1u64, 2.0), (2, 2.0), (3, 1.0)] {
            let soup = generate(Preset::Small, seed);
            let params = BakeParams {
                min_voxel: voxel,
                ..BakeParams::default()
            };
            let scene = bake(&soup, &params, None).unwrap();
            let o = scene.octree();
            // Every leaf of a few thousand, spread over the scene (the scan is quadratic).
            let step = (o.leaf_count() / 1500).max(1);
            for i in (0..o.leaf_count()).step_by(step) {
                let i = i as LeafId;
                assert_eq!(o.neighbours(i), &neighbours_by_scan(o, i)[..], "leaf {i}");
                checked += 1;
            }
        }
        assert!(checked >= 3000, "{checked} leaves checked");
    }
}
