//! The modified A* of the paper (eq. 11) over the leaf graph, and the traditional baseline.
//!
//! A step from leaf `u` (reached from `p`) to a neighbour `v` costs its length in finest-voxel
//! units times the per-voxel path cost of `v` (eq. 6): `λ_vp C_v + λ_d C_d + λ_s C_s(p, u, v)`,
//! so a path's cost does not depend on how finely the octree happened to split (the step cost
//! is [`CostField::step`], shared with the cost breakdown). The priority
//! is `λ_g g + λ_h h` where `h` prices the straight line to the goal at the current leaf's
//! per-voxel rate (`λ_vp C_v + λ_d C_d`): the paper's estimate of the remaining path cost.
//! Traditional mode costs length only,
//! with the Euclidean heuristic, and so returns shortest paths.

use super::cost::{CostField, turn_cost_in};
use super::params::Mode;
use crate::scene::octree::flags;
use crate::scene::{LeafId, Octree};
use glam::Vec3;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// Most leaves one search may expand before it gives up on a segment.
pub const MAX_EXPANSIONS: u32 = 400_000;

/// Share of the start's estimate (`w_h h(start)`) a limited search adds to the goal's key at
/// its limit before it stops. Without it a search from a hidden place, whose estimate is high
/// while the way out into view is cheap, stopped at its first leaf. Measured against plans
/// without a limit (`dragonpath eval`): with none, 69 of 80 stories alike on
/// `--preset small,campus --scene-seeds 1,2 --no-reference` (3 more than 1 % costlier, 2
/// cheaper) and 2 of the 24 of `cli/tests/eval.rs` 4–9 % costlier; with a quarter, one 8-seed
/// spread of those 24 over 1.10; with half, 78 of the 80 alike (one 1.4 % costlier), the 24
/// alike, and 138 of the 140 of the README's eval (one 1.4 % costlier).
pub const START_SLACK: f32 = 0.5;

/// A path between two leaves.
#[derive(Clone, Debug, PartialEq)]
pub struct Segment {
    /// Leaves from start to goal inclusive.
    pub leaves: Vec<LeafId>,
    /// Path cost of the segment (sum of step costs; eq. 6 weighted by length).
    pub cost: f32,
    /// Leaves expanded by the search.
    pub expansions: u32,
}

/// One leaf's search state, kept together so an expansion touches one cache line per
/// neighbour instead of four arrays.
#[derive(Clone, Copy, Default)]
pub(crate) struct Node {
    /// Path cost from the start (valid when `open == now`).
    g: f32,
    /// The leaf it was reached from.
    parent: LeafId,
    /// Search number that last reached it.
    open: u32,
    /// Search number that expanded it.
    closed: u32,
}

/// Reusable search arrays, sized to the scene (no allocation per search).
pub struct SearchSpace {
    nodes: Vec<Node>,
    now: u32,
    /// Priority key in the high half, leaf in the low half: the order of `(key, leaf)` pairs,
    /// compared as one integer.
    heap: BinaryHeap<Reverse<u64>>,
    /// Total expansions over the life of this space.
    pub expansions: u64,
}

impl SearchSpace {
    /// Arrays for a scene of `leaves` leaves (reusing those of an earlier search space
    /// dropped on this thread).
    pub fn new(leaves: usize) -> Self {
        let (nodes, now) = super::scratch::take_nodes(leaves);
        SearchSpace {
            nodes,
            now,
            heap: BinaryHeap::new(),
            expansions: 0,
        }
    }
}

impl Drop for SearchSpace {
    fn drop(&mut self) {
        super::scratch::give_nodes(std::mem::take(&mut self.nodes), self.now);
    }
}

/// `true` if the creature may pass through `v` in `mode`: flyable leaves when flying; open
/// surface leaves when walking (a walker's body rests on the surface, so the flight clearance
/// does not apply).
#[inline]
pub fn passable(o: &Octree, v: LeafId, mode: Mode) -> bool {
    match mode {
        Mode::Flying | Mode::Traditional => o.is_flyable(v),
        Mode::Surface => {
            o.leaf_flags(v) & (flags::SOLID | flags::SURFACE | flags::OPEN)
                == flags::SURFACE | flags::OPEN
        }
    }
}

/// Neighbours a walking creature can step to from surface leaf `u`: surface leaves across a
/// side face, or one step up over a solid neighbour, or one step down past a free one.
pub fn surface_neighbours(o: &Octree, u: LeafId, out: &mut Vec<LeafId>) {
    out.clear();
    let (um, us) = o.leaf_cells(u);
    for &h in o.neighbours(u) {
        let (hm, hs) = o.leaf_cells(h);
        // Only side faces: vertical ranges overlap.
        if hm[1] >= um[1] + us || hm[1] + hs <= um[1] {
            continue;
        }
        if o.leaf_flags(h) & flags::SURFACE != 0 {
            out.push(h);
        } else if o.is_solid(h) {
            for &up in o.neighbours(h) {
                let (m, _) = o.leaf_cells(up);
                if m[1] == hm[1] + hs && o.leaf_flags(up) & flags::SURFACE != 0 {
                    out.push(up);
                }
            }
        } else {
            for &down in o.neighbours(h) {
                let (m, s) = o.leaf_cells(down);
                if m[1] + s == hm[1] && o.leaf_flags(down) & flags::SURFACE != 0 {
                    out.push(down);
                }
            }
        }
    }
}

/// Asks the cache for the line at `p` (a hint: never faults, whatever `p` is).
#[inline(always)]
pub(crate) fn prefetch<T>(p: *const T) {
    #[cfg(all(target_arch = "x86_64", not(miri)))]
    // SAFETY: a prefetch is a hint; it does not access memory and cannot fault.
    unsafe {
        core::arch::x86_64::_mm_prefetch(p.cast::<i8>(), core::arch::x86_64::_MM_HINT_T0);
    }
    #[cfg(all(target_arch = "aarch64", not(miri)))]
    // SAFETY: as above; `prfm` does not fault.
    unsafe {
        core::arch::asm!("prfm pldl1keep, [{0}]", in(reg) p, options(nostack, readonly, preserves_flags));
    }
    #[cfg(not(all(any(target_arch = "x86_64", target_arch = "aarch64"), not(miri))))]
    let _ = p;
}

/// A heap entry: `key` then `leaf`, in one integer.
#[inline]
fn entry(key: u32, leaf: LeafId) -> u64 {
    (u64::from(key) << 32) | u64::from(leaf)
}

#[inline]
fn key(f: f32) -> u32 {
    // Non-negative finite floats order like their bit patterns.
    f.max(0.0).to_bits()
}

/// Searches a path from `start` to `goal`. `heading` is the direction the creature arrives
/// (zero for none)
/// with at `start` (for the first step's smoothness). `traditional` forces length-only costs
/// (used between two fixed waypoints, paper 6.3). Returns `None` if the goal cannot be
/// reached within `budget` expansions (at most [`MAX_EXPANSIONS`]), or for at most `limit`
/// path cost (`f32::INFINITY`: no limit). With a limit, a leaf reached only at a higher
/// cost is not followed (costs are ≥ 0: nothing beyond it is cheaper), and the search ends
/// once the lowest key left exceeds `w_g · limit` (the goal's key at the limit; `w_g` is
/// `λ_g`, or 1 for length only) plus [`START_SLACK`] of the start's estimate. That second
/// rule is exact where keys never fall along a path; the paper's estimate may fall (a path
/// out of a costly, hidden place into a cheap one), so rarely a path within the limit is
/// given up (`a_cost_limit_turns_away_only_segments_that_cost_more` measures how rarely). And
/// since a leaf's search state depends on the order leaves close in, a limited search may
/// rarely return another path than the unlimited one. A segment it returns never costs more
/// than `limit`.
#[allow(clippy::too_many_arguments)]
pub fn search(
    field: &mut CostField,
    space: &mut SearchSpace,
    start: LeafId,
    goal: LeafId,
    heading: Vec3,
    traditional: bool,
    budget: u32,
    limit: f32,
) -> Option<Segment> {
    let budget = budget.min(MAX_EXPANSIONS);
    let scene = field.scene;
    let o = scene.octree();
    let p = field.params;
    let mode = if traditional {
        Mode::Traditional
    } else {
        p.mode
    };
    let plain = mode == Mode::Traditional;
    let cell = o.min_voxel();
    if o.is_solid(goal) || o.is_solid(start) {
        return None;
    }
    let centers = field.centers;
    let goal_c = centers[goal as usize];
    space.now = space.now.wrapping_add(1);
    if space.now == 0 {
        space.nodes.fill(Node::default());
        space.now = 1;
    }
    let now = space.now;
    space.heap.clear();
    // h: the straight line to the goal priced at the current leaf's rate (eq. 11's estimate
    // of C_path(P_h)); traditional mode: its length, which is admissible.
    let hd = |c: Vec3| c.distance(goal_c) / cell;
    let (wg, wh) = if plain {
        (1.0, 1.0)
    } else {
        (p.lambda_g, p.lambda_h)
    };
    space.nodes[start as usize] = Node {
        g: 0.0,
        parent: start,
        open: now,
        closed: 0,
    };
    let sc = centers[start as usize];
    let h0 = if plain {
        hd(sc)
    } else {
        hd(sc) * field.node_rate(start)
    };
    space.heap.push(Reverse(entry(key(wh * h0), start)));
    // The goal's key at the cost limit, plus a share of the start's estimate: once every open
    // leaf's key is above it, the search stops (see above).
    let key_limit = if limit.is_finite() {
        key(wg * limit + START_SLACK * wh * h0)
    } else {
        u32::MAX
    };
    let lambda_s = p.lambda_s;
    let smooth = lambda_s > 0.0;
    let mut expansions = 0u32;
    let mut nbrs: Vec<LeafId> = Vec::new();
    let nodes = &mut space.nodes[..];
    while let Some(Reverse(e)) = space.heap.pop() {
        let u = e as LeafId;
        if (e >> 32) as u32 > key_limit {
            break;
        }
        let nu = &mut nodes[u as usize];
        if nu.closed == now {
            continue;
        }
        nu.closed = now;
        let (gu, pu) = (nu.g, nu.parent);
        if u == goal {
            let mut leaves = vec![goal];
            let mut k = goal;
            while k != start {
                k = nodes[k as usize].parent;
                leaves.push(k);
            }
            leaves.reverse();
            space.expansions += u64::from(expansions);
            return Some(Segment {
                leaves,
                cost: gu,
                expansions,
            });
        }
        expansions += 1;
        if expansions > budget {
            break;
        }
        // The leaf most likely expanded next is the heap's top now: ask for its adjacency
        // and search state while this one's neighbours are priced.
        if let Some(&Reverse(next)) = space.heap.peek() {
            let t = next as LeafId as usize;
            prefetch(nodes.as_ptr().wrapping_add(t));
            prefetch(centers.as_ptr().wrapping_add(t));
            if let Some(&a) = o.adj_offsets.get(t) {
                prefetch(o.adj.as_ptr().wrapping_add(a as usize));
            }
        }
        let uc = centers[u as usize];
        // Where the creature came from; `uc` itself (no turn) at a start without heading.
        let from = if u == start {
            uc - heading
        } else {
            centers[pu as usize]
        };
        let incoming = (uc - from).normalize_or_zero();
        let list: &[LeafId] = if mode == Mode::Surface {
            surface_neighbours(o, u, &mut nbrs);
            &nbrs
        } else {
            o.neighbours(u)
        };
        // The neighbours' state, centres and rates, asked for at once: the loop below
        // branches on each, which would otherwise wait for them one at a time.
        for &v in list {
            prefetch(nodes.as_ptr().wrapping_add(v as usize));
            prefetch(centers.as_ptr().wrapping_add(v as usize));
            field.prefetch_rate(v);
        }
        for &v in list {
            // Passability first: a byte a leaf, where the search state is sixteen.
            if !(v == goal || passable(o, v, mode) && !field.blocked.has(v)) {
                continue;
            }
            let nv = nodes[v as usize];
            if nv.closed == now {
                continue;
            }
            // `CostField::step_in` written out, the same arithmetic bit for bit (the plan
            // tests check segment costs against the breakdown's, which prices by `step_in`):
            // the centre is read once and the step stays in registers.
            let vc = centers[v as usize];
            let d = vc - uc;
            let dist = d.length();
            let len = dist / cell;
            let (cost, rate) = if plain {
                (len, 1.0)
            } else {
                let smoothness = if smooth {
                    let dir = if dist > 0.0 { d / dist } else { Vec3::ZERO };
                    lambda_s * turn_cost_in(incoming, dir)
                } else {
                    0.0
                };
                let rate = field.node_rate(v);
                (len * (rate + smoothness), rate)
            };
            let gv = gu + cost;
            if gv <= limit && (nv.open != now || gv < nv.g) {
                nodes[v as usize] = Node {
                    g: gv,
                    parent: u,
                    open: now,
                    closed: nv.closed,
                };
                space
                    .heap
                    .push(Reverse(entry(key(wg * gv + wh * hd(vc) * rate), v)));
            }
        }
    }
    space.expansions += u64::from(expansions);
    None
}
