//! Lower bounds on segment costs, from Dijkstra trees kept between the annealer's proposals.
//!
//! Most proposals fail their acceptance test, and the search that prices a failing proposal
//! costs as much as one that passes. A proposal moves one or two places and keeps the others,
//! so its new segments start or end at a place that stays: a tree grown from that place once
//! answers, for every place near the moved one, a lower bound on the cost of the segment to
//! (or from) it. A proposal the bounds already fail is turned away without a search; one
//! they pass is priced by [`super::astar::search`] as before, so the test decides as if no
//! bound were used.
//!
//! The annealer asks for bounds in its descent and in a replan's hysteresis, whose proposals
//! try many places for one slot while its neighbours' places stay, so one tree answers many.
//! Not in the chains: there places move often, and trees cost more than they save (measured
//! with `dragonpath bench`: on the 4 M-leaf city, bounds in the chains made cold plans 1.5×
//! and warm replans 1.5× slower at p50, though a campus's warm replans 0.65×).
//!
//! A tree prices a step into leaf `v` at `len · rate(v)`: the step cost of
//! [`super::cost::CostField::step`] without the smoothness term, which is ≥ 0. So a tree's
//! distance is the least cost of any path without its turns, at most what any path costs,
//! the one the search returns included. Trees run on the flying graph (face neighbours, which
//! is symmetric, so a tree toward a place runs backwards over the same edges).

use super::astar::{MAX_EXPANSIONS, passable};
use super::cost::CostField;
use super::params::Mode;
use crate::scene::LeafId;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// Trees kept at once; the least recently used goes first.
const MAX_TREES: usize = 16;
/// Share a bound is lowered by, so rounding (a tree sums a path in another order than the
/// search) never puts it above the search's cost of the same path.
const ROUNDING: f32 = 1e-5;

/// Which way a tree runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Direction {
    /// Costs of paths from the root.
    From,
    /// Costs of paths to the root.
    To,
}

/// A leaf's entry in a tree: its best cost so far and whether it is final.
#[derive(Clone, Copy)]
struct Entry {
    leaf: LeafId,
    cost: f32,
    settled: bool,
}

const EMPTY: LeafId = LeafId::MAX;
/// An unused slot of [`Entries`].
const VACANT: Entry = Entry {
    leaf: EMPTY,
    cost: 0.0,
    settled: false,
};

/// An open-addressing map from leaf to [`Entry`], sized to the leaves a tree reaches (a
/// dense array per tree would cost 8 bytes per scene leaf: 32 MB on a city).
struct Entries {
    slots: Vec<Entry>,
    len: usize,
}

impl Entries {
    fn new() -> Self {
        Entries {
            slots: vec![VACANT; 1024],
            len: 0,
        }
    }

    #[inline]
    fn index(&self, leaf: LeafId) -> usize {
        let mask = self.slots.len() - 1;
        let mut i = (leaf.wrapping_mul(0x9E37_79B1) as usize) & mask;
        loop {
            let l = self.slots[i].leaf;
            if l == leaf || l == EMPTY {
                return i;
            }
            i = (i + 1) & mask;
        }
    }

    #[inline]
    fn get(&self, leaf: LeafId) -> Option<Entry> {
        let e = self.slots[self.index(leaf)];
        (e.leaf == leaf).then_some(e)
    }

    /// The entry of `leaf`, inserted unsettled at infinite cost if absent.
    #[inline]
    fn entry(&mut self, leaf: LeafId) -> &mut Entry {
        if 2 * (self.len + 1) > self.slots.len() {
            self.grow();
        }
        let i = self.index(leaf);
        if self.slots[i].leaf == EMPTY {
            self.len += 1;
            self.slots[i] = Entry {
                leaf,
                cost: f32::INFINITY,
                settled: false,
            };
        }
        &mut self.slots[i]
    }

    fn grow(&mut self) {
        let bigger = vec![VACANT; self.slots.len() * 2];
        let old = std::mem::replace(&mut self.slots, bigger);
        for e in old.into_iter().filter(|e| e.leaf != EMPTY) {
            let i = self.index(e.leaf);
            self.slots[i] = e;
        }
    }
}

/// A Dijkstra tree from (or toward) one leaf, grown only as far as a query needs.
pub struct Tree {
    root: LeafId,
    direction: Direction,
    entries: Entries,
    /// Key (cost bits) in the high half, leaf in the low half, as in the search's heap.
    heap: BinaryHeap<Reverse<u64>>,
    /// Every leaf cheaper than this is settled.
    radius: f32,
    expansions: u32,
}

impl Tree {
    fn new(root: LeafId, direction: Direction) -> Self {
        let mut entries = Entries::new();
        entries.entry(root).cost = 0.0;
        let mut heap = BinaryHeap::new();
        heap.push(Reverse(u64::from(root)));
        Tree {
            root,
            direction,
            entries,
            heap,
            radius: 0.0,
            expansions: 0,
        }
    }

    /// A lower bound on the cost of the segment between the root and `leaf` (from the root
    /// for [`Direction::From`], to it for [`Direction::To`]): exact (without turns) if it is at
    /// most `limit`, else some value above `limit`; infinite if no path joins them. Grows the
    /// tree until it knows which; returns the expansions it did.
    fn bound(&mut self, field: &mut CostField, leaf: LeafId, limit: f32) -> (f32, u32) {
        let o = field.scene.octree();
        let cell = o.min_voxel();
        let centers = field.centers;
        let mut done = 0u32;
        if let Some(e) = self.entries.get(leaf)
            && e.settled
        {
            return (e.cost, done);
        }
        loop {
            if self.radius > limit {
                return (self.radius, done);
            }
            if self.expansions >= MAX_EXPANSIONS {
                // Not grown further: what is not settled costs at least the radius.
                return (self.radius, done);
            }
            let Some(Reverse(top)) = self.heap.pop() else {
                // Everything the root joins is settled: `leaf` is not joined.
                return (f32::INFINITY, done);
            };
            let u = top as LeafId;
            let e = self.entries.entry(u);
            if e.settled {
                continue;
            }
            e.settled = true;
            let gu = e.cost;
            self.radius = gu;
            // The search steps out of its start and into its goal whatever they are, and
            // through passable, unblocked leaves only.
            if u != self.root && (!passable(o, u, Mode::Flying) || field.blocked.has(u)) {
                if u == leaf {
                    return (gu, done);
                }
                continue;
            }
            self.expansions += 1;
            done += 1;
            let uc = centers[u as usize];
            // Toward the root, `u` is where the step from each neighbour ends.
            let rate_u = match self.direction {
                Direction::From => 0.0,
                Direction::To => field.node_rate(u),
            };
            for &v in o.neighbours(u) {
                // No segment starts or ends in geometry (the search refuses them).
                if o.is_solid(v) {
                    continue;
                }
                let vc = centers[v as usize];
                // As `CostField::step_in` measures a step: its length in cells, then priced
                // at the rate of the leaf it ends in.
                let len = (vc - uc).length() / cell;
                let step = match self.direction {
                    Direction::From => len * field.node_rate(v),
                    Direction::To => len * rate_u,
                };
                let ev = self.entries.entry(v);
                let gv = gu + step;
                if !ev.settled && gv < ev.cost {
                    ev.cost = gv;
                    self.heap
                        .push(Reverse((u64::from(gv.to_bits()) << 32) | u64::from(v)));
                }
            }
            // Only once `u` is expanded: a later query grows the tree on from here.
            if u == leaf {
                return (gu, done);
            }
        }
    }
}

/// The trees of one plan, by root and direction.
pub struct Trees {
    trees: Vec<Tree>,
    /// Expansions of all trees so far.
    pub expansions: u64,
}

impl Trees {
    /// No trees yet.
    pub fn new() -> Self {
        Trees {
            trees: Vec::new(),
            expansions: 0,
        }
    }

    /// A lower bound on the path cost of the flying segment `from → to` (turns not counted),
    /// from the tree rooted at `from` ([`Direction::From`]) or at `to` ([`Direction::To`]),
    /// grown (made if need be) until the bound is exact or above `limit`. Lowered by a share
    /// of [`ROUNDING`].
    pub fn segment_bound(
        &mut self,
        field: &mut CostField,
        from: LeafId,
        to: LeafId,
        direction: Direction,
        limit: f32,
    ) -> f32 {
        let (root, other) = match direction {
            Direction::From => (from, to),
            Direction::To => (to, from),
        };
        let i = match self
            .trees
            .iter()
            .position(|t| t.root == root && t.direction == direction)
        {
            Some(i) => i,
            None => {
                if self.trees.len() == MAX_TREES {
                    self.trees.remove(0);
                }
                self.trees.push(Tree::new(root, direction));
                self.trees.len() - 1
            }
        };
        // Most recently used last.
        let mut tree = self.trees.remove(i);
        let (b, n) = tree.bound(field, other, limit);
        self.trees.push(tree);
        self.expansions += u64::from(n);
        b * (1.0 - ROUNDING)
    }
}

impl Default for Trees {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(all(test, feature = "bake"))]
mod tests {
    use super::*;
    use crate::plan::astar::{SearchSpace, search};
    use crate::plan::{PlanParams, Prepared};
    use glam::Vec3;
    use rand::{RngExt, SeedableRng};

    /// The tree's bound against the `pathfinding` crate's Dijkstra over the same graph and
    /// turn-free step costs (in integer micro-units), toward and from the root, with targets
    /// asked in random order and at random limits on one tree each, so a query that stopped
    /// the tree must leave it right for the next: 3 small campuses × 2 standing users × 2
    /// directions × 30 targets.
    #[test]
    fn a_tree_bound_is_the_least_turn_free_cost_in_any_query_order() {
        let (mut exact, mut above) = (0usize, 0usize);
        for seed in 1..=3u64 {
            let fx = crate::testutil::small(seed);
            let s = &fx.scene;
            let o = s.octree();
            let prep = Prepared::new(s);
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let flyable: Vec<LeafId> = (0..o.leaf_count() as LeafId)
                .filter(|&l| o.is_flyable(l))
                .collect();
            let params = PlanParams::default();
            for pose in fx.standing_poses(&mut rng, 2, 0.3) {
                let viewers = [pose];
                let mut field = CostField::new(s, &prep, &params, &viewers);
                // Every open leaf's rate, once per user, for the reference search.
                let rates: std::collections::HashMap<LeafId, f32> = (0..o.leaf_count() as LeafId)
                    .filter(|&l| !o.is_solid(l))
                    .map(|l| (l, field.node_rate(l)))
                    .collect();
                for direction in [Direction::From, Direction::To] {
                    let root = flyable[rng.random_range(0..flyable.len())];
                    let mut tree = Tree::new(root, direction);
                    let micro = |c: f32| (f64::from(c) * 1e6).round() as u64;
                    for _ in 0..30 {
                        let other = flyable[rng.random_range(0..flyable.len())];
                        // The independent reference: the crate's Dijkstra from the segment's
                        // start to its end, each step priced at the rate where it ends.
                        let (a, b) = match direction {
                            Direction::From => (root, other),
                            Direction::To => (other, root),
                        };
                        let reference = pathfinding::prelude::dijkstra(
                            &a,
                            |&u| {
                                let open =
                                    u == a || passable(o, u, Mode::Flying) && !field.blocked.has(u);
                                let uc = o.leaf_center(u);
                                o.neighbours(u)
                                    .iter()
                                    .filter(|&&v| open && !o.is_solid(v))
                                    .map(|&v| {
                                        let len = o.leaf_center(v).distance(uc) / o.min_voxel();
                                        (v, micro(len * rates[&v]))
                                    })
                                    .collect::<Vec<_>>()
                            },
                            |&u| u == b,
                        )
                        .map_or(f64::INFINITY, |(_, c)| c as f64 / 1e6);
                        let limit = if rng.random_range(0.0f32..1.0) < 0.5 {
                            f32::INFINITY
                        } else {
                            (reference as f32) * rng.random_range(0.2f32..1.5)
                        };
                        let (got, _) = tree.bound(&mut field, other, limit);
                        let got = f64::from(got);
                        if reference <= f64::from(limit) {
                            assert!(
                                (got - reference).abs() <= 1e-4 * reference.max(1.0),
                                "seed {seed} {direction:?}: {got} vs Dijkstra {reference}"
                            );
                            exact += 1;
                        } else {
                            assert!(
                                got > f64::from(limit) - 1e-4 && got <= reference + 1e-4,
                                "seed {seed} {direction:?}: {got} for {reference} over {limit}"
                            );
                            above += 1;
                        }
                    }
                }
            }
        }
        assert!(exact >= 150 && above >= 50, "{exact} exact, {above} above");
    }

    /// What the annealer relies on: a bound is never above the cost of the segment the
    /// search returns (the turns it leaves out are ≥ 0), and close to it, or it would turn
    /// little away. 3 small campuses × 3 standing users × 40 random pairs, both directions.
    #[test]
    fn a_tree_bound_is_at_most_the_searched_cost_and_close_to_it() {
        let mut ratios = Vec::new();
        for seed in 1..=3u64 {
            let fx = crate::testutil::small(seed);
            let s = &fx.scene;
            let o = s.octree();
            let prep = Prepared::new(s);
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(10 + seed);
            let flyable: Vec<LeafId> = (0..o.leaf_count() as LeafId)
                .filter(|&l| o.is_flyable(l))
                .collect();
            let params = PlanParams::default();
            for pose in fx.standing_poses(&mut rng, 3, 0.3) {
                let viewers = [pose];
                let mut field = CostField::new(s, &prep, &params, &viewers);
                let mut space = SearchSpace::new(o.leaf_count());
                let mut trees = Trees::new();
                for _ in 0..40 {
                    let a = flyable[rng.random_range(0..flyable.len())];
                    let b = flyable[rng.random_range(0..flyable.len())];
                    let Some(seg) = search(
                        &mut field,
                        &mut space,
                        a,
                        b,
                        Vec3::ZERO,
                        false,
                        MAX_EXPANSIONS,
                        f32::INFINITY,
                    ) else {
                        continue;
                    };
                    for d in [Direction::From, Direction::To] {
                        let lb = trees.segment_bound(&mut field, a, b, d, f32::INFINITY);
                        assert!(
                            lb <= seg.cost,
                            "seed {seed}: bound {lb} above the search's {}",
                            seg.cost
                        );
                        if seg.cost > 1e-3 {
                            ratios.push(lb / seg.cost);
                        }
                    }
                }
            }
        }
        ratios.sort_by(f32::total_cmp);
        let median = ratios[ratios.len() / 2];
        assert!(ratios.len() >= 500, "{} pairs", ratios.len());
        assert!(median >= 0.85, "median bound / cost {median}");
    }
}
