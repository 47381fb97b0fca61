//! Simulated annealing over waypoints (paper 5.3): Metropolis–Hastings acceptance on the
//! Boltzmann objective `exp(C_total / τ)`, 90 % local moves within a range that shrinks with
//! the temperature to 20 %, 10 % swaps, stop when the best cost changes by < 3 % per window.
//!
//! Beyond the paper, because one chain from one start ends in a different local optimum for
//! every seed: the starts come from a beam search over the story order (per step a short,
//! spatially spread list of its best places, ranked by waypoint cost plus a straight-line
//! path estimate, then priced exactly with A*), [`PlanParams::chains`] chains run from the
//! best distinct starts, and a share of the local moves jump to any candidate so a chain can
//! leave a basin (a pond among lawns). The best chain end is then polished by a descent at
//! zero temperature, unless the plan resumed a replan's warm chain. Consecutive steps are kept
//! [`PlanParams::min_step_separation`] apart: a pair closer than that is priced as a segment
//! that cannot be flown. A replan runs its warm chain (if it kept fewer than half of its places,
//! the cold plan's chains; if it lost some, their new places are tuned by the descent first),
//! then keeps each previous waypoint unless moving it lowers the cost by more than
//! [`PlanParams::replan_hysteresis`]. Before its warm chain, a replan also prices the beam's
//! best fresh story when the beam's estimate says it beats the kept places by that margin,
//! and starts from it when it does (a joint move of several places, which the warm chain's
//! one-place moves rarely find).
//!
//! A proposal is priced one segment at a time, and each search is given the most its segment
//! may cost for the proposal to pass its test ([`search`]'s `limit`): most proposals fail, and
//! a search that stops once its segment would cost more does a fraction of the work. A limited
//! search is not the unlimited one to the last leaf: rarely it misses a path within its limit
//! or finds another one (see [`search`]), so rarely a proposal the unlimited search would
//! pass is turned away (measured: 138 of the 140 eval stories plan alike, README).
//!
//! In the descent and the hysteresis, a proposal is first checked against lower bounds on its
//! new segments' costs ([`super::bound`]: Dijkstra trees without the turn term, grown from the
//! places the proposal keeps and reused by every proposal that keeps them); one they fail is
//! turned away unsearched, one they pass is priced as above, so the decisions are those
//! without bounds.
//! A warm chain (a replan's) takes only moves that lower the cost by more than the
//! hysteresis margin: the hysteresis would undo any other.
//!
//! [`PlanParams::chains`]: super::PlanParams::chains
//! [`PlanParams::min_step_separation`]: super::PlanParams::min_step_separation
//! [`PlanParams::replan_hysteresis`]: super::PlanParams::replan_hysteresis

use super::astar::{MAX_EXPANSIONS, SearchSpace, Segment, search};
use super::bound::{Direction, Trees};
use super::cost::CostField;
use super::prepared::bucket;
use crate::scene::LeafId;
use glam::Vec3;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::borrow::Cow;
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// Visibility (σ / V_max) from which a place counts as seen by the user.
pub const SEEN: f32 = 0.5;
/// Random candidates examined per waypoint when starting cold.
const INIT_SAMPLES: usize = 48;
/// Places per free step in the beam's shortlist.
const SHORTLIST: usize = 10;
/// Least distance between two places of a shortlist, metres: the beam needs alternatives, not
/// ten leaves of one roof.
const SHORTLIST_SPACING: f32 = 6.0;
/// Partial assignments kept per step of the beam.
const BEAM_WIDTH: usize = 24;
/// Beam assignments priced exactly (A*) to choose the starts.
const EXACT_STARTS: usize = 6;
/// Share of local moves that jump to any candidate instead of a nearby one.
const JUMP_SHARE: f32 = 0.1;
/// Seed offset between chains.
const CHAIN_SEED_STEP: u64 = 0x9E37_79B9_7F4A_7C15;
/// Seed offset of the descent's random stream.
const POLISH_SEED: u64 = 0xD1B5_4A32_D192_ED03;
/// Most passes of the descent that polishes a cold plan's best chain.
const POLISH_PASSES: usize = 3;
/// Places near its current one the descent tries per free slot and pass.
const POLISH_NEAR: usize = 8;

/// Candidate leaves of one placement kind for one plan.
pub struct Candidates<'p> {
    /// Candidates within `D_max` of the user.
    pub all: Vec<LeafId>,
    /// Those whose centre is in the first viewer's frustum.
    pub in_view: Vec<LeafId>,
    /// Candidates by x/z bucket: the scene's grid, or with a floor a grid of `all` alone.
    grid: Cow<'p, HashMap<(i32, i32), Vec<LeafId>>>,
    eye: Vec3,
    d_max: f32,
    /// Only leaves whose compatibility for this action is at least this floor.
    floor: Option<(usize, f32)>,
    /// Only leaves the user sees.
    seen_only: bool,
}

impl<'p> Candidates<'p> {
    /// Candidate sets, one per floor of `floors`, from the leaves and centres of a per-scene
    /// list, in its order, and its grid, in one pass over the list: limited to `D_max` of the
    /// first viewer and, with a floor `Some((action, z))`, to leaves at least `z` compatible
    /// with `action`. With `keep_in_view` and a floor, a step that has places at the floor
    /// the first viewer sees ([`SEEN`]) gets only those: the story stays in view where it
    /// can.
    pub fn new_per_floor(
        field: &mut CostField,
        list: impl Iterator<Item = (LeafId, Vec3)>,
        grid: &'p HashMap<(i32, i32), Vec<LeafId>>,
        floors: &[Option<(usize, f32)>],
        keep_in_view: bool,
    ) -> Vec<Self> {
        let eye = field.viewers.first().map_or(Vec3::ZERO, |v| v.eye);
        let d_max = field.params.d_max;
        let frustum = field.viewers.first().map(|v| v.frustum());
        /// One set's lists as the pass builds them.
        #[derive(Default)]
        struct Lists {
            all: Vec<LeafId>,
            all_centers: Vec<Vec3>,
            in_view: Vec<LeafId>,
            seen: Vec<(LeafId, Vec3)>,
        }
        let mut sets: Vec<Lists> = floors.iter().map(|_| Lists::default()).collect();
        for (c, p) in list {
            if p.distance_squared(eye) > d_max * d_max || field.blocked.has(c) {
                continue;
            }
            // Asked once per leaf, and only if some set takes it.
            let mut in_frustum = None;
            for (set, floor) in sets.iter_mut().zip(floors) {
                if floor.is_some_and(|(a, z)| field.scene.compatibility(c, a) < z) {
                    continue;
                }
                set.all.push(c);
                if floor.is_some() {
                    set.all_centers.push(p);
                }
                if *in_frustum.get_or_insert_with(|| frustum.is_some_and(|f| f.contains(p))) {
                    set.in_view.push(c);
                    if keep_in_view
                        && floor.is_some()
                        && 1.0 - field.vis.cost(field.scene, c) >= SEEN
                    {
                        set.seen.push((c, p));
                    }
                }
            }
        }
        sets.into_iter()
            .zip(floors)
            .map(|(set, &floor)| {
                let Lists {
                    mut all,
                    mut all_centers,
                    mut in_view,
                    seen,
                } = set;
                let restrict = !seen.is_empty();
                if restrict {
                    all = seen.iter().map(|s| s.0).collect();
                    all_centers = seen.iter().map(|s| s.1).collect();
                    in_view = all.clone();
                }
                // With a floor the candidates are few: a grid of their own, so a local move
                // finds the rare places at the floor instead of drawing lawn after lawn.
                let grid = if floor.is_some() {
                    let mut g: HashMap<(i32, i32), Vec<LeafId>> = HashMap::new();
                    for (&c, &p) in all.iter().zip(&all_centers) {
                        g.entry(bucket(p)).or_default().push(c);
                    }
                    Cow::Owned(g)
                } else {
                    Cow::Borrowed(grid)
                };
                Candidates {
                    all,
                    in_view,
                    grid,
                    eye,
                    d_max,
                    floor,
                    seen_only: restrict,
                }
            })
            .collect()
    }
    /// Whether the candidates are only places the user sees (see [`Candidates::new_per_floor`]).
    pub fn seen_only(&self) -> bool {
        self.seen_only
    }
    /// May `leaf` stand in for one of these candidates (a warm start, a swap)? It must be
    /// within `D_max`, at the floor, and seen if only seen places are candidates.
    fn admits(&self, field: &mut CostField, leaf: LeafId) -> bool {
        field.scene.octree().leaf_center(leaf).distance(self.eye) <= self.d_max
            && !field.blocked.has(leaf)
            && self
                .floor
                .is_none_or(|(a, z)| field.scene.compatibility(leaf, a) >= z)
            && (!self.seen_only || 1.0 - field.vis.cost(field.scene, leaf) >= SEEN)
    }
    /// A random candidate within about `r` metres (x/z) of `p`, if one is found.
    fn near(&self, field: &mut CostField, rng: &mut ChaCha8Rng, p: Vec3, r: f32) -> Option<LeafId> {
        for _ in 0..12 {
            let a = rng.random_range(0.0..std::f32::consts::TAU);
            let d = r * rng.random_range(0.0f32..1.0).sqrt();
            let q = Vec3::new(p.x + a.cos() * d, p.y, p.z + a.sin() * d);
            if let Some(b) = self.grid.get(&bucket(q)) {
                let c = b[rng.random_range(0..b.len())];
                if self.admits(field, c) {
                    return Some(c);
                }
            }
        }
        None
    }
    /// A random candidate anywhere: in view or not, half and half.
    fn jump(&self, rng: &mut ChaCha8Rng) -> Option<LeafId> {
        let list = if !self.in_view.is_empty() && rng.random_bool(0.5) {
            &self.in_view
        } else {
            &self.all
        };
        (!list.is_empty()).then(|| list[rng.random_range(0..list.len())])
    }
}

/// Up to `n` leaves of `list` with the highest compatibility for `action`.
fn most_compatible(
    scene: &crate::scene::Scene,
    list: &[LeafId],
    action: usize,
    n: usize,
) -> Vec<LeafId> {
    let mut v: Vec<(u32, LeafId)> = list
        .iter()
        .map(|&l| ((scene.compatibility(l, action) * 255.0) as u32, l))
        .collect();
    if v.len() > n {
        v.select_nth_unstable_by(n, |a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
        v.truncate(n);
    }
    v.into_iter().map(|(_, l)| l).collect()
}

/// One waypoint slot of the story.
pub struct Slot {
    /// Action index into the scene's actions.
    pub action: usize,
    /// A fixed leaf (paper 6.3) or `None` if the annealer chooses.
    pub fixed: Option<LeafId>,
    /// Candidates for a free slot (shared between slots of the same action).
    pub candidates: usize,
}

/// What the annealer produced.
pub struct Outcome {
    /// Leaf per slot.
    pub leaves: Vec<LeafId>,
    /// Segments: from the start leaf (if any) to slot 0, then slot i−1 → i.
    pub segments: Vec<Segment>,
    /// Waypoint cost `C_way` (eq. 5), unweighted by λ_way.
    pub way_cost: f32,
    /// Path cost `C_path` (eq. 6).
    pub path_cost: f32,
    /// Iterations run.
    pub iterations: u32,
    /// Proposals rejected by a cost bound before all of their path searches ran.
    pub pruned: u32,
    /// The deadline cut the search short.
    pub deadline_hit: bool,
}

/// Why annealing failed.
#[derive(Debug, Clone, PartialEq)]
pub enum AnnealError {
    /// No candidate of slot `slot` can be reached from the previous one.
    Unreachable {
        /// Slot index.
        slot: usize,
    },
    /// The cancel flag was raised.
    Cancelled,
}

type Key = (LeafId, LeafId, bool);

/// A segment of an assignment ([`Annealer::seg_ends`]).
struct SegEnds {
    /// The slots it joins; `None` for the creature's start.
    slots: (Option<usize>, usize),
    from: LeafId,
    to: LeafId,
    /// The creature's heading at `from` (zero for none).
    heading: Vec3,
    /// For a segment between two story steps (not from the creature's start): whether both
    /// are fixed.
    pair: Option<bool>,
    /// Length-only (traditional mode, or two fixed places).
    plain: bool,
}

#[cfg(test)]
thread_local! {
    /// Tests: no lower bounds (every proposal is searched), to compare against.
    pub(crate) static NO_BOUNDS: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
    /// Tests: no replan looks for a fresh start ([`Annealer::fresh_start`]), to compare against.
    pub(crate) static NO_FRESH_START: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
    /// Tests: a passed deadline does not cut the pricing of starts (as before it did), to
    /// compare against.
    pub(crate) static ALL_STARTS: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// A searched segment, or the cost limit its search failed under (`f32::INFINITY`: not
/// found at all within the budget).
enum Cached {
    Found(Segment),
    Failed { limit: f32 },
}

/// The annealer's working state for one plan.
pub struct Annealer<'f, 'a, 'p> {
    field: &'f mut CostField<'a>,
    space: SearchSpace,
    cache: HashMap<Key, Cached>,
    /// Trees that bound segment costs from below before a proposal is searched.
    trees: Trees,
    /// Bounds are asked for: in the descent and the hysteresis, whose proposals keep their
    /// neighbours' places for many tries, not in the chains (see [`super::bound`]).
    bounding: bool,
    start: Option<(LeafId, Vec3)>,
    slots: Vec<Slot>,
    cands: Vec<Candidates<'p>>,
    rng: ChaCha8Rng,
    /// Expansion budget of the searches being run now.
    budget: u32,
    /// Least distance between consecutive places, metres ([`PlanParams::min_step_separation`];
    /// 0 once [`Annealer::run`] found no start that keeps it).
    ///
    /// [`PlanParams::min_step_separation`]: super::PlanParams::min_step_separation
    separation: f32,
    /// The place of the step done before the first slot, which a free first slot keeps the
    /// separation from ([`PlanRequest::previous_place`](super::PlanRequest::previous_place)).
    pub previous_place: Option<Vec3>,
}

impl<'f, 'a, 'p> Annealer<'f, 'a, 'p> {
    /// A new annealer. `start` is the creature's leaf and heading, if it is somewhere.
    pub fn new(
        field: &'f mut CostField<'a>,
        start: Option<(LeafId, Vec3)>,
        slots: Vec<Slot>,
        cands: Vec<Candidates<'p>>,
        seed: u64,
    ) -> Self {
        let n = field.scene.octree().leaf_count();
        let separation = field.params.min_step_separation;
        Annealer {
            field,
            space: SearchSpace::new(n),
            cache: HashMap::new(),
            trees: Trees::new(),
            bounding: false,
            start,
            slots,
            cands,
            rng: ChaCha8Rng::seed_from_u64(seed),
            budget: MAX_EXPANSIONS,
            separation,
            previous_place: None,
        }
    }

    /// Total expansions so far: the searches' and the bounding trees'.
    pub fn expansions(&self) -> u64 {
        self.space.expansions + self.trees.expansions
    }

    /// The segment from `from` to `to`, searched once and kept: `None` if it was not found
    /// within `limit` (a search that failed under a limit is searched again, without one, when
    /// asked for more). A segment once found is returned for any later limit, even one it
    /// costs more than; callers compare its cost. It is the segment of the first search, which
    /// with a limit may (rarely) differ from the unlimited search's (see [`search`]).
    fn segment(
        &mut self,
        from: LeafId,
        to: LeafId,
        heading: Vec3,
        plain: bool,
        limit: f32,
    ) -> Option<&Segment> {
        let key = (from, to, plain);
        let (known, limit) = match self.cache.get(&key) {
            Some(Cached::Found(_)) => (true, limit),
            Some(Cached::Failed { limit: l }) => (limit <= *l, f32::INFINITY),
            None => (false, limit),
        };
        // Asked again for more than it failed under (a chain re-proposes a place at a new
        // threshold): searched without a limit, so at most twice in all.
        if !known {
            let s = search(
                self.field,
                &mut self.space,
                from,
                to,
                heading,
                plain,
                self.budget,
                limit,
            );
            self.cache
                .insert(key, s.map_or(Cached::Failed { limit }, Cached::Found));
        }
        match self.cache.get(&key) {
            Some(Cached::Found(s)) => Some(s),
            _ => None,
        }
    }

    /// Segment `i`'s endpoints: `i = 0` is start → slot 0 when there is a start.
    fn seg_cost(&mut self, leaves: &[LeafId], i: usize) -> f32 {
        self.seg_cost_within(leaves, i, f32::INFINITY)
    }

    /// Segment `i` of `leaves`: its slots (`None` for the creature's start), endpoints, the
    /// heading it starts with, and whether it is length-only.
    fn seg_ends(&self, leaves: &[LeafId], i: usize) -> SegEnds {
        let (a, b, from, heading) = match self.start {
            Some((s, h)) if i == 0 => (None, 0, s, h),
            Some(_) => (Some(i - 1), i, leaves[i - 1], Vec3::ZERO),
            None => (Some(i), i + 1, leaves[i], Vec3::ZERO),
        };
        // Whether the segment joins two fixed story steps.
        let pair = a.map(|k| self.both_fixed(k, b));
        SegEnds {
            slots: (a, b),
            from,
            to: leaves[b],
            heading,
            pair,
            plain: self.field.traditional() || pair == Some(true),
        }
    }

    /// The cost of a segment no search prices: infinite for two places closer than the
    /// separation, 0 for one place.
    fn unsearched(&self, e: &SegEnds) -> Option<f32> {
        if e.pair
            .is_some_and(|fixed| self.too_close(e.from, e.to, fixed))
            || (e.pair.is_none() && self.too_close_to_previous(e.to))
        {
            return Some(f32::INFINITY);
        }
        (e.from == e.to).then_some(0.0)
    }

    /// [`Annealer::seg_cost`], or infinity if no search found the segment within `limit` (a
    /// segment found earlier is priced at its cost, which may exceed `limit`).
    fn seg_cost_within(&mut self, leaves: &[LeafId], i: usize, limit: f32) -> f32 {
        let e = self.seg_ends(leaves, i);
        if let Some(cost) = self.unsearched(&e) {
            return cost;
        }
        self.segment(e.from, e.to, e.heading, e.plain, limit)
            .map_or(f32::INFINITY, |s| s.cost)
    }

    /// A lower bound on [`Annealer::seg_cost`] of segment `i`, when the slots `moved` are the
    /// ones a proposal changed: for a segment that joins a kept place to a moved one, from
    /// the kept place's tree ([`super::bound`]), grown only until the bound is exact or above
    /// `limit`; the cost itself for a segment searched before, the straight line for a
    /// length-only one, and 0 where no tree applies (both ends moved, walking).
    fn seg_bound(&mut self, leaves: &[LeafId], i: usize, moved: &[usize], limit: f32) -> f32 {
        let e = self.seg_ends(leaves, i);
        if let Some(cost) = self.unsearched(&e) {
            return cost;
        }
        if let Some(Cached::Found(s)) = self.cache.get(&(e.from, e.to, e.plain)) {
            return s.cost;
        }
        if e.plain {
            // A length-only path is at least the straight line.
            let o = self.field.scene.octree();
            let line = o.leaf_center(e.from).distance(o.leaf_center(e.to)) / o.min_voxel();
            return line * (1.0 - 1e-5);
        }
        #[cfg(test)]
        if NO_BOUNDS.with(|n| n.get()) {
            return 0.0;
        }
        if !self.bounding || self.field.params.mode != super::params::Mode::Flying {
            return 0.0;
        }
        let kept = |k: Option<usize>| k.is_none_or(|k| !moved.contains(&k));
        let direction = match (kept(e.slots.0), kept(Some(e.slots.1))) {
            (true, false) => Direction::From,
            (false, true) => Direction::To,
            _ => return 0.0,
        };
        self.trees
            .segment_bound(self.field, e.from, e.to, direction, limit)
    }

    /// The most one more segment may cost for the objective to stay at or below `total`,
    /// given the waypoint cost `way` and the path cost `path` already counted; a little more
    /// (a share of the magnitudes the sum is made of, not of the difference), so rounding does
    /// not turn away a segment the exact test would take. Infinite when path costs are not
    /// weighed or a term is not finite.
    fn allowance(&self, total: f32, way: f32, path: f32) -> f32 {
        let p = self.field.params;
        if p.lambda_path <= 0.0 {
            return f32::INFINITY;
        }
        let scale = (total.abs() + p.lambda_way * way.abs()) / p.lambda_path + path.abs();
        let a = (total - p.lambda_way * way) / p.lambda_path - path;
        if !(a.is_finite() && scale.is_finite()) {
            return f32::INFINITY;
        }
        a + scale * 1e-5 + 1e-3
    }

    /// Are the places `a` and `b` of two consecutive steps closer than the separation? Never
    /// for two fixed places (`both_fixed`).
    fn too_close(&self, a: LeafId, b: LeafId, both_fixed: bool) -> bool {
        !both_fixed
            && self.separation > 0.0
            && self.field.centers[a as usize].distance(self.field.centers[b as usize])
                < self.separation
    }

    /// Is `leaf`, as the first slot's place, closer than the separation to the place of the
    /// step done before it? Never for a fixed first slot.
    fn too_close_to_previous(&self, leaf: LeafId) -> bool {
        self.previous_place.is_some_and(|p| {
            self.slots.first().is_some_and(|s| s.fixed.is_none())
                && self.separation > 0.0
                && self.field.centers[leaf as usize].distance(p) < self.separation
        })
    }

    fn both_fixed(&self, a: usize, b: usize) -> bool {
        self.slots[a].fixed.is_some() && self.slots[b].fixed.is_some()
    }

    fn seg_count(&self) -> usize {
        if self.start.is_some() {
            self.slots.len()
        } else {
            self.slots.len() - 1
        }
    }

    /// Segments touching slot `k`.
    fn segs_of(&self, k: usize) -> [Option<usize>; 2] {
        let n = self.seg_count();
        let (a, b) = if self.start.is_some() {
            (k, k + 1)
        } else {
            (k.wrapping_sub(1), k)
        };
        [(a < n).then_some(a), (b < n).then_some(b)]
    }

    fn way_cost(&mut self, leaves: &[LeafId]) -> f32 {
        (0..leaves.len())
            .map(|i| self.field.waypoint_cost(leaves[i], self.slots[i].action))
            .sum()
    }

    fn total(&mut self, leaves: &[LeafId]) -> (f32, f32, Vec<f32>) {
        let way = self.way_cost(leaves);
        let segs: Vec<f32> = (0..self.seg_count())
            .map(|i| self.seg_cost(leaves, i))
            .collect();
        (way, segs.iter().sum(), segs)
    }

    fn objective(&self, way: f32, path: f32) -> f32 {
        let p = self.field.params;
        p.lambda_way * way + p.lambda_path * path
    }

    /// The path-cost estimate of going from `a` to `b` in a straight line: length in cells
    /// times the mean of the endpoints' per-cell rates. Used to rank starts, never as a cost.
    fn path_estimate(&mut self, a: LeafId, b: LeafId) -> f32 {
        let o = self.field.scene.octree();
        let len = o.leaf_center(a).distance(o.leaf_center(b)) / o.min_voxel();
        len * 0.5 * (self.field.node_rate(a) + self.field.node_rate(b))
    }

    /// The places free slot `k` is started from: sampled candidates (random, in view, and the
    /// most compatible in view and anywhere) ranked by waypoint cost, of which the best
    /// [`SHORTLIST`] at least [`SHORTLIST_SPACING`] apart.
    fn shortlist(&mut self, k: usize) -> Vec<LeafId> {
        let ci = self.slots[k].candidates;
        let action = self.slots[k].action;
        let mut sample: Vec<LeafId> = Vec::with_capacity(INIT_SAMPLES * 5);
        let n = self.cands[ci].all.len();
        for _ in 0..INIT_SAMPLES {
            sample.push(self.cands[ci].all[self.rng.random_range(0..n)]);
        }
        let seen_n = self.cands[ci].in_view.len();
        if seen_n <= 2 * INIT_SAMPLES {
            sample.extend_from_slice(&self.cands[ci].in_view);
        } else {
            for _ in 0..2 * INIT_SAMPLES {
                sample.push(self.cands[ci].in_view[self.rng.random_range(0..seen_n)]);
            }
        }
        // A pond among twenty thousand lawn leaves is rarely drawn at random.
        for list in [&self.cands[ci].in_view, &self.cands[ci].all] {
            sample.extend(most_compatible(
                self.field.scene,
                list,
                action,
                INIT_SAMPLES / 2,
            ));
        }
        sample.sort_unstable();
        sample.dedup();
        let mut scored: Vec<(f32, LeafId)> = sample
            .into_iter()
            .map(|l| (self.field.waypoint_cost(l, action), l))
            .collect();
        scored.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let o = self.field.scene.octree();
        let mut out: Vec<LeafId> = Vec::with_capacity(SHORTLIST);
        for (_, l) in scored {
            let c = o.leaf_center(l);
            if out
                .iter()
                .all(|&m| o.leaf_center(m).distance(c) >= SHORTLIST_SPACING)
            {
                out.push(l);
                if out.len() == SHORTLIST {
                    break;
                }
            }
        }
        out
    }

    /// Starting assignments, best first, at most `n`, all with finite cost: the
    /// [`Annealer::beam`]'s best [`EXACT_STARTS`] priced exactly (A*), fewer once the deadline
    /// has passed (at least one priced). Empty if none of them can be flown.
    fn beam_starts(&mut self, n: usize, stop: &Stop, stats: &mut Stats) -> Vec<(f32, Vec<LeafId>)> {
        let beam = self.beam(None);
        let mut exact: Vec<(f32, Vec<LeafId>)> = Vec::new();
        for (_, leaves) in beam.into_iter().take(EXACT_STARTS.max(n)) {
            // Past the deadline, the starts priced so far (each costs its full searches).
            #[cfg(test)]
            let cut = !ALL_STARTS.with(|a| a.get());
            #[cfg(not(test))]
            let cut = true;
            if cut && !exact.is_empty() && stop.deadline.is_some_and(|d| Instant::now() >= d) {
                stats.deadline_hit = true;
                break;
            }
            let (w, path, _) = self.total(&leaves);
            let c = self.objective(w, path);
            if c.is_finite() {
                exact.push((c, leaves));
            }
        }
        exact.sort_by(|a, b| a.0.total_cmp(&b.0).then_with(|| a.1.cmp(&b.1)));
        exact.truncate(n);
        exact
    }

    /// The beam over the story order: per step its shortlist (or its fixed place; for the
    /// first step `first` if given), assignments ranked by [`Annealer::estimate`], the best
    /// [`BEAM_WIDTH`] kept per step; best first.
    fn beam(&mut self, first: Option<LeafId>) -> Vec<(f32, Vec<LeafId>)> {
        let p = self.field.params.clone();
        let mut beam: Vec<(f32, Vec<LeafId>)> = vec![(0.0, Vec::new())];
        for k in 0..self.slots.len() {
            let options = match (self.slots[k].fixed, first) {
                (Some(f), _) => vec![f],
                (None, Some(f)) if k == 0 => vec![f],
                (None, _) => self.shortlist(k),
            };
            let action = self.slots[k].action;
            let way: Vec<f32> = options
                .iter()
                .map(|&o| self.field.waypoint_cost(o, action))
                .collect();
            let mut next: Vec<(f32, Vec<LeafId>)> = Vec::with_capacity(beam.len() * options.len());
            for (c, prefix) in &beam {
                let prev = prefix.last().copied().or(self.start.map(|s| s.0));
                let fixed_pair = k > 0 && self.both_fixed(k - 1, k);
                for (&o, &w) in options.iter().zip(&way) {
                    if k > 0 && self.too_close(prefix[k - 1], o, fixed_pair)
                        || k == 0 && self.too_close_to_previous(o)
                    {
                        continue;
                    }
                    let path = prev.map_or(0.0, |q| self.path_estimate(q, o));
                    let mut leaves = prefix.clone();
                    leaves.push(o);
                    next.push((c + p.lambda_way * w + p.lambda_path * path, leaves));
                }
            }
            next.sort_by(|a, b| a.0.total_cmp(&b.0).then_with(|| a.1.cmp(&b.1)));
            next.truncate(BEAM_WIDTH);
            beam = next;
        }
        beam
    }

    /// What the beam ranks an assignment by: waypoint costs plus straight-line path estimates
    /// ([`Annealer::path_estimate`]) from the start, summed in the beam's order.
    fn estimate(&mut self, leaves: &[LeafId]) -> f32 {
        let p = self.field.params.clone();
        let mut c = 0.0;
        let mut prev = self.start.map(|s| s.0);
        for (k, &l) in leaves.iter().enumerate() {
            let w = self.field.waypoint_cost(l, self.slots[k].action);
            let path = prev.map_or(0.0, |q| self.path_estimate(q, l));
            c += p.lambda_way * w + p.lambda_path * path;
            prev = Some(l);
        }
        c
    }

    /// A replan's joint move: the beam's best fresh assignment, if both its estimate and its
    /// exact cost beat the kept places' (`kept`, exact cost `cost`) by the hysteresis margin.
    /// The warm chain moves one or two places at a time, each within a short range, so it
    /// rarely finds a story elsewhere that beats the kept one only when several places move
    /// at once (measured on the eval's walks, `dragonpath eval`: 24 % of the walks ended more
    /// than 5 % costlier than a fresh plan there, 17 % with this). The estimate is checked
    /// first, so most replans price nothing more (warm replans' time unchanged within the
    /// bench's noise).
    ///
    /// While the creature flies (a start), the step it flies to keeps its place: a fresh
    /// story that moved it could redirect the creature at every few steps of the user, who
    /// makes another story cheaper by the margin, and it would never arrive (the Mono
    /// director test `HandoverFlight`, a user walking 6 m back and forth, failed so).
    fn fresh_start(
        &mut self,
        kept: &[LeafId],
        cost: f32,
        free: &[usize],
    ) -> Option<(f32, Vec<LeafId>)> {
        #[cfg(test)]
        if NO_FRESH_START.with(|n| n.get()) {
            return None;
        }
        let scale = 1.0 + self.field.params.replan_hysteresis;
        let first = self.start.and(kept.first().copied());
        let (guess, leaves) = self.beam(first).into_iter().find(|(_, l)| l != kept)?;
        if guess >= self.estimate(kept) / scale {
            return None;
        }
        let most = cost / scale;
        let c = self.exact_within(&leaves, free, most);
        (c < most).then_some((c, leaves))
    }

    /// Greedy start (the fallback when no beam start can be flown, and the warm start): per
    /// free slot the warm leaf if any, then candidates ranked by waypoint cost plus a
    /// straight-line path estimate from the previous place; the first the path reaches is
    /// taken.
    fn initial(&mut self, warm: &[Option<LeafId>]) -> Result<Vec<LeafId>, AnnealError> {
        let p = self.field.params.clone();
        let mut leaves: Vec<LeafId> = Vec::with_capacity(self.slots.len());
        for k in 0..self.slots.len() {
            let mut options: Vec<LeafId> = Vec::new();
            if let Some(f) = self.slots[k].fixed {
                options.push(f);
            } else {
                if let Some(Some(w)) = warm.get(k)
                    && self.cands[self.slots[k].candidates].admits(self.field, *w)
                {
                    options.push(*w);
                }
                let ci = self.slots[k].candidates;
                let n = self.cands[ci].all.len();
                let mut sample: Vec<LeafId> = Vec::with_capacity(INIT_SAMPLES * 2);
                for _ in 0..INIT_SAMPLES {
                    sample.push(self.cands[ci].all[self.rng.random_range(0..n)]);
                }
                sample.extend(self.shortlist(k));
                let action = self.slots[k].action;
                let prev = match (k, self.start) {
                    (0, Some((s, _))) => Some(s),
                    (0, None) => None,
                    _ => Some(leaves[k - 1]),
                };
                let mut scored: Vec<(f32, LeafId)> = Vec::with_capacity(sample.len());
                for l in sample {
                    let path = prev.map_or(0.0, |q| self.path_estimate(q, l));
                    scored.push((
                        p.lambda_way * self.field.waypoint_cost(l, action) + p.lambda_path * path,
                        l,
                    ));
                }
                scored.sort_by(|a, b| a.0.total_cmp(&b.0));
                options.extend(scored.into_iter().map(|(_, l)| l));
            }
            let mut chosen = None;
            for o in options {
                leaves.push(o);
                let reach = match self.segs_of(k)[0] {
                    Some(s) if self.start.is_some() || k > 0 => {
                        self.seg_cost(&leaves, s).is_finite()
                    }
                    _ => true,
                };
                // A fixed next place is known already: keep apart from it too.
                let apart = self
                    .slots
                    .get(k + 1)
                    .and_then(|n| n.fixed)
                    .is_none_or(|f| !self.too_close(o, f, self.slots[k].fixed.is_some()));
                let reach = reach && apart;
                leaves.pop();
                if reach {
                    chosen = Some(o);
                    break;
                }
            }
            match chosen {
                Some(c) => leaves.push(c),
                None => return Err(AnnealError::Unreachable { slot: k }),
            }
        }
        Ok(leaves)
    }

    /// The slot whose segment cannot be flown in `leaves` (for the error).
    fn unreachable_slot(&mut self, leaves: &[LeafId]) -> usize {
        let slot = (0..self.seg_count())
            .find(|&i| !self.seg_cost(leaves, i).is_finite())
            .unwrap_or(0);
        let slot = if self.start.is_some() { slot } else { slot + 1 };
        slot.min(self.slots.len() - 1)
    }

    /// One annealing chain from `start` (finite cost `cost`); `cool` starts it at the floor
    /// of the temperature and move range (a replan resumes from its previous places).
    fn chain(
        &mut self,
        start: Vec<LeafId>,
        cost: f32,
        cool: bool,
        stop: &Stop,
        stats: &mut Stats,
    ) -> Result<(Vec<LeafId>, f32), AnnealError> {
        let p = self.field.params.clone();
        let mut cur = start;
        let (_, mut path, _) = self.total(&cur);
        let mut cost = cost;
        let (mut best, mut best_cost) = (cur.clone(), cost);
        let free: Vec<usize> = (0..self.slots.len())
            .filter(|&k| self.slots[k].fixed.is_none())
            .collect();
        let keep_margin = (cool && p.replan_hysteresis > 0.0).then_some(p.replan_hysteresis);
        let t0 = (0.05 * cost).max(1e-3);
        let mut tau = if cool {
            t0 * p.min_move_range_fraction
        } else {
            t0
        };
        let mut window_best = best_cost;
        let mut iterations = 0u32;
        while !free.is_empty() && iterations < p.max_iterations {
            if stop.cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                return Err(AnnealError::Cancelled);
            }
            if stop.deadline.is_some_and(|d| Instant::now() >= d) {
                stats.deadline_hit = true;
                break;
            }
            iterations += 1;
            let mut next = cur.clone();
            let mut touched: Vec<usize> = Vec::with_capacity(2);
            let local =
                free.len() < 2 || self.rng.random_range(0.0f32..1.0) < p.local_move_probability;
            if local {
                let k = free[self.rng.random_range(0..free.len())];
                let ci = self.slots[k].candidates;
                let moved = if self.rng.random_range(0.0f32..1.0) < JUMP_SHARE {
                    self.cands[ci].jump(&mut self.rng)
                } else {
                    let range = p.move_range * (tau / t0).clamp(p.min_move_range_fraction, 1.0);
                    let here = self.field.scene.octree().leaf_center(cur[k]);
                    self.cands[ci].near(self.field, &mut self.rng, here, range)
                };
                let Some(c) = moved else {
                    tau *= p.cooling;
                    continue;
                };
                next[k] = c;
                touched.push(k);
            } else {
                let a = free[self.rng.random_range(0..free.len())];
                let b = free[self.rng.random_range(0..free.len())];
                if a == b
                    || cur[a] == cur[b]
                    || !self.cands[self.slots[a].candidates].admits(self.field, cur[b])
                    || !self.cands[self.slots[b].candidates].admits(self.field, cur[a])
                {
                    tau *= p.cooling;
                    continue;
                }
                next.swap(a, b);
                touched.extend([a, b]);
            }
            // Metropolis: accept iff ΔC < −τ ln u. Draw u first so a bound can reject early.
            let metropolis = -tau * self.rng.random_range(f32::MIN_POSITIVE..1.0f32).ln();
            // A resumed warm chain takes only moves the replan's hysteresis would keep: any
            // other is undone by it (`keep_warm`), so pricing it is wasted.
            let threshold = match keep_margin {
                Some(m) => -cost * m / (1.0 + m),
                None => metropolis,
            };
            let mut segs: Vec<usize> = touched
                .iter()
                .flat_map(|&k| self.segs_of(k))
                .flatten()
                .collect();
            segs.sort_unstable();
            segs.dedup();
            let way_next = self.way_cost(&next);
            let old_segs: f32 = segs.iter().map(|&s| self.seg_cost(&cur, s)).sum();
            // Path costs are ≥ 0: the new total is at least this.
            let bound = self.objective(way_next, path - old_segs);
            if bound - cost > threshold {
                stats.pruned += 1;
            } else {
                let priced = self.price_segments(
                    &next,
                    &segs,
                    &touched,
                    way_next,
                    path - old_segs,
                    cost + threshold,
                    |o| o - cost > threshold,
                );
                let path_next = priced.unwrap_or(f32::INFINITY);
                let c = self.objective(way_next, path_next);
                if priced.is_none() {
                    stats.pruned += 1;
                } else if c.is_finite() && c - cost <= threshold {
                    cur = next;
                    path = path_next;
                    cost = c;
                    if cost < best_cost {
                        best_cost = cost;
                        best = cur.clone();
                    }
                }
            }
            tau *= p.cooling;
            // A cold start gets two windows to get going before convergence is judged.
            let first_check = if cool { p.window } else { 3 * p.window };
            if iterations.is_multiple_of(p.window) && iterations >= first_check {
                if window_best - best_cost < p.convergence * window_best {
                    break;
                }
                window_best = best_cost;
            } else if iterations.is_multiple_of(p.window) {
                window_best = best_cost;
            }
        }
        stats.iterations += iterations;
        Ok((best, best_cost))
    }

    /// Zero-temperature descent from the best chain's end (a cold plan's chains stop where
    /// their short cooling leaves them, often a move short of the basin's floor), or of a
    /// partly warm replan's new places: each of the free slots `free` in turn tries its
    /// shortlist and [`POLISH_NEAR`] places near its current one, moving to each that lowers
    /// the exact total as it is found; passes repeat while one improves, at most
    /// [`POLISH_PASSES`]. A move whose waypoint cost alone (with the untouched segments)
    /// already reaches the total is not priced.
    fn polish(
        &mut self,
        mut leaves: Vec<LeafId>,
        mut cost: f32,
        free: &[usize],
        stop: &Stop,
        stats: &mut Stats,
    ) -> Result<(Vec<LeafId>, f32), AnnealError> {
        let p = self.field.params.clone();
        let (_, mut path, _) = self.total(&leaves);
        // Each slot's shortlist is drawn once: a later pass re-tries it where a neighbour moved
        // (new searches only for the segments that changed) and adds new near places.
        let mut shortlists: Vec<Option<Vec<LeafId>>> = vec![None; self.slots.len()];
        for _ in 0..POLISH_PASSES {
            let mut improved = false;
            for &k in free {
                if stop.reached(stats)? {
                    return Ok((leaves, cost));
                }
                let ci = self.slots[k].candidates;
                let mut options = match &shortlists[k] {
                    Some(l) => l.clone(),
                    None => {
                        let l = self.shortlist(k);
                        shortlists[k] = Some(l.clone());
                        l
                    }
                };
                let here = self.field.scene.octree().leaf_center(leaves[k]);
                let range = p.move_range * p.min_move_range_fraction;
                for _ in 0..POLISH_NEAR {
                    if let Some(c) = self.cands[ci].near(self.field, &mut self.rng, here, range) {
                        options.push(c);
                    }
                }
                options.sort_unstable();
                options.dedup();
                let segs: Vec<usize> = self.segs_of(k).into_iter().flatten().collect();
                for c in options {
                    if stop.reached(stats)? {
                        return Ok((leaves, cost));
                    }
                    if c == leaves[k] || !self.cands[ci].admits(self.field, c) {
                        continue;
                    }
                    let mut next = leaves.clone();
                    next[k] = c;
                    let way_next = self.way_cost(&next);
                    let old: f32 = segs.iter().map(|&s| self.seg_cost(&leaves, s)).sum();
                    if self.objective(way_next, path - old) >= cost {
                        stats.pruned += 1;
                        continue;
                    }
                    let Some(path_next) =
                        self.price_segments(&next, &segs, &[k], way_next, path - old, cost, |o| {
                            o >= cost
                        })
                    else {
                        stats.pruned += 1;
                        continue;
                    };
                    let c2 = self.objective(way_next, path_next);
                    if c2.is_finite() && c2 < cost {
                        leaves = next;
                        path = path_next;
                        cost = c2;
                        improved = true;
                    }
                }
                if let Some((l, c)) = self.make_room(&leaves, k, cost, stop, stats)? {
                    leaves = l;
                    cost = c;
                    path = self.total(&leaves).1;
                    improved = true;
                }
            }
            if !improved {
                break;
            }
        }
        Ok((leaves, cost))
    }

    /// The descent's pair move. Two steps that suit one place cannot both take it (the
    /// separation), and a single move cannot hand it over: the step that holds it must first
    /// step aside, which alone costs more. If free slot `k` prices its free neighbour's place
    /// better than its own, this tries `k` there and the neighbour at [`POLISH_NEAR`] places
    /// beside it; the first assignment cheaper than `cost` is returned with its cost.
    fn make_room(
        &mut self,
        leaves: &[LeafId],
        k: usize,
        cost: f32,
        stop: &Stop,
        stats: &mut Stats,
    ) -> Result<Option<(Vec<LeafId>, f32)>, AnnealError> {
        let action = self.slots[k].action;
        let ci = self.slots[k].candidates;
        let here = self.field.waypoint_cost(leaves[k], action);
        let beside = (3.0 * self.separation).max(SHORTLIST_SPACING);
        for n in [k.wrapping_sub(1), k + 1] {
            let Some(&target) = leaves.get(n) else {
                continue;
            };
            if self.slots[n].fixed.is_some()
                || self.field.waypoint_cost(target, action) >= here
                || !self.cands[ci].admits(self.field, target)
            {
                continue;
            }
            let cn = self.slots[n].candidates;
            let at = self.field.scene.octree().leaf_center(target);
            for _ in 0..POLISH_NEAR {
                if stop.reached(stats)? {
                    return Ok(None);
                }
                let Some(d) = self.cands[cn].near(self.field, &mut self.rng, at, beside) else {
                    continue;
                };
                let mut next = leaves.to_vec();
                next[k] = target;
                next[n] = d;
                let c = self.exact_within(&next, &[k, n], cost);
                if c.is_finite() && c < cost {
                    return Ok(Some((next, c)));
                }
            }
        }
        Ok(None)
    }

    /// The exact total cost of `leaves` (infinite if a segment cannot be flown).
    fn exact(&mut self, leaves: &[LeafId]) -> f32 {
        let (w, path, _) = self.total(leaves);
        self.objective(w, path)
    }

    /// [`Annealer::exact`] where only a total of at most `most` matters: infinite as soon as
    /// the part priced before the last segment exceeds it, and no search follows paths beyond
    /// what is left of it (a total above `most` may still be returned: callers compare).
    fn exact_within(&mut self, leaves: &[LeafId], moved: &[usize], most: f32) -> f32 {
        let way = self.way_cost(leaves);
        let segs: Vec<usize> = (0..self.seg_count()).collect();
        self.price_segments(leaves, &segs, moved, way, 0.0, most, |o| o > most)
            .map_or(f32::INFINITY, |path| self.objective(way, path))
    }

    /// `base` plus the path costs of segments `segs` of `leaves`, priced one at a time: each
    /// search is given what an objective of at most `most` (with waypoint cost `way`) leaves
    /// it, and once the objective of the part priced `fails` before the last segment, the
    /// rest are not searched (`None`). Costs are ≥ 0 and the sum runs in one order, so a
    /// caller's test on the result decides as if every segment had been priced.
    #[allow(clippy::too_many_arguments)]
    fn price_segments(
        &mut self,
        leaves: &[LeafId],
        segs: &[usize],
        moved: &[usize],
        way: f32,
        base: f32,
        most: f32,
        fails: impl Fn(f32) -> bool,
    ) -> Option<f32> {
        // Bounds first: a proposal they fail would fail priced, and is not searched.
        let mut least = 0.0f32;
        for &s in segs {
            let limit = self.allowance(most, way, base + least);
            least += self.seg_bound(leaves, s, moved, limit);
            if fails(self.objective(way, base + least)) {
                return None;
            }
        }
        let mut new = 0.0f32;
        for (j, &s) in segs.iter().enumerate() {
            let limit = self.allowance(most, way, base + new);
            new += self.seg_cost_within(leaves, s, limit);
            if j + 1 < segs.len() && fails(self.objective(way, base + new)) {
                return None;
            }
        }
        Some(base + new)
    }

    /// Hysteresis of a replan: each free slot whose leaf moved from its warm leaf goes back
    /// to it unless moving lowers the total by more than `margin` (a share of the total).
    fn keep_warm(
        &mut self,
        mut leaves: Vec<LeafId>,
        warm: &[Option<LeafId>],
        margin: f32,
    ) -> (Vec<LeafId>, f32) {
        let mut cost = self.exact(&leaves);
        for k in 0..self.slots.len() {
            let Some(Some(w)) = warm.get(k) else { continue };
            if self.slots[k].fixed.is_some()
                || leaves[k] == *w
                || !self.cands[self.slots[k].candidates].admits(self.field, *w)
            {
                continue;
            }
            let mut back = leaves.clone();
            back[k] = *w;
            let c = self.exact_within(&back, &[k], cost * (1.0 + margin));
            if c.is_finite() && c <= cost * (1.0 + margin) {
                leaves = back;
                cost = c;
            }
        }
        (leaves, cost)
    }

    /// The chains' starts, best first, all with finite cost, and how many free slots keep the
    /// previous plan's place ([`Warmth`]; a replan then resumes its warm chain alone): a
    /// replan's warm assignment (its places still admitted, new ones for the rest), or the
    /// beam's best fresh one where that beats it by the margin ([`Annealer::fresh_start`]); a cold
    /// plan's best `chains` distinct beam starts; the greedy start if none of them can be
    /// flown. `Unreachable` if not even that can.
    #[allow(clippy::type_complexity)]
    fn starts(
        &mut self,
        warm: &[Option<LeafId>],
        free: &[usize],
        chains: usize,
        stop: &Stop,
        stats: &mut Stats,
    ) -> Result<(Vec<(f32, Vec<LeafId>, bool)>, Warmth), AnnealError> {
        let greedy = if warm.iter().any(Option::is_some) {
            self.initial(warm).ok()
        } else {
            None
        };
        // The free slots the greedy start keeps at their previous place. With fewer than half,
        // the replan is a new plan, and gets the cold plan's chains.
        let kept = greedy.as_ref().map_or(0, |g| {
            free.iter()
                .filter(|&&k| warm.get(k).copied().flatten() == Some(g[k]))
                .count()
        });
        let mut warmth = Warmth::None;
        let mut starts: Vec<(f32, Vec<LeafId>, bool)> = Vec::new();
        if let Some(g) = &greedy {
            let c = self.exact(g);
            if c.is_finite() {
                warmth = if kept == 0 || 2 * kept < free.len() {
                    Warmth::None
                } else if kept == free.len() {
                    Warmth::All
                } else {
                    Warmth::Part
                };
                starts.push((c, g.clone(), warmth != Warmth::None));
            }
        }
        // A replan resumes its warm chain alone: a fresh chain would triple its time (measured
        // with `dragonpath bench`), and the hysteresis keeps the warm places anyway. So does
        // one that kept most places but lost some (a ball on one, or out of view after the
        // user's step): the greedy pass gives those new places and [`Annealer::run`] tunes
        // them by the descent first. The cold plan's chains instead moved every place and cost
        // as much as a cold plan (`dragonpath bench --preset campus --runs 40`: 4 of 120 warm
        // replans, 0.14× the time at the median, 1–10 % costlier).
        if warmth != Warmth::None
            && let Some((c, l)) = self.fresh_start(&starts[0].1.clone(), starts[0].0, free)
        {
            // Resumed as a warm chain from there; the hysteresis still weighs each kept place.
            starts[0] = (c, l, true);
            warmth = Warmth::All;
        }
        let n_fresh = if warmth == Warmth::None { chains } else { 0 };
        let fresh = if n_fresh > 0 {
            self.beam_starts(n_fresh, stop, stats)
        } else {
            Vec::new()
        };
        for (c, l) in fresh {
            if !starts.iter().any(|s| s.1 == l) {
                starts.push((c, l, false));
            }
        }
        if starts.is_empty() {
            let g = self.initial(warm)?;
            let c = self.exact(&g);
            if !c.is_finite() {
                return Err(AnnealError::Unreachable {
                    slot: self.unreachable_slot(&g),
                });
            }
            starts.push((c, g, false));
        }
        Ok((starts, warmth))
    }

    /// Runs the annealing. `warm` gives a previous leaf per slot (replan).
    pub fn run(
        &mut self,
        warm: &[Option<LeafId>],
        cancel: Option<&AtomicBool>,
        deadline: Option<Instant>,
    ) -> Result<Outcome, AnnealError> {
        let p = self.field.params.clone();
        self.budget = MAX_EXPANSIONS;
        let stop = Stop { cancel, deadline };
        let mut stats = Stats::default();
        let free: Vec<usize> = (0..self.slots.len())
            .filter(|&k| self.slots[k].fixed.is_none())
            .collect();
        let (starts, warmth) = match self.starts(warm, &free, p.chains as usize, &stop, &mut stats)
        {
            // No plan keeps the steps apart (one place suits two actions and nothing else is
            // in reach): they may share it, and every start is looked for again.
            Err(AnnealError::Unreachable { .. }) if self.separation > 0.0 => {
                self.separation = 0.0;
                self.starts(warm, &free, p.chains as usize, &stop, &mut stats)?
            }
            r => r?,
        };
        self.budget = if p.move_expansion_budget == 0 {
            MAX_EXPANSIONS
        } else {
            p.move_expansion_budget
        };
        let starts = if warmth == Warmth::Part {
            // The steps that lost their place are tuned to the kept places by the descent,
            // then the replan goes on as one that kept them all: the warm chain's margin and
            // the hysteresis are about moving kept places.
            let (c, l, _) = starts.into_iter().next().expect("a partly warm start");
            let lost: Vec<usize> = free
                .iter()
                .copied()
                .filter(|&k| warm.get(k).copied().flatten() != Some(l[k]))
                .collect();
            self.rng = ChaCha8Rng::seed_from_u64(p.seed ^ POLISH_SEED);
            self.bounding = true;
            let (l, c) = self.polish(l, c, &lost, &stop, &mut stats)?;
            self.bounding = false;
            vec![(c, l, true)]
        } else {
            starts
        };
        let mut best: Option<(Vec<LeafId>, f32)> = None;
        for (i, (c, leaves, cool)) in starts.into_iter().enumerate() {
            if i > 0 && stats.deadline_hit {
                break;
            }
            // Each chain its own stream, so adding chains does not change the first one.
            self.rng = ChaCha8Rng::seed_from_u64(
                p.seed
                    .wrapping_add((i as u64).wrapping_mul(CHAIN_SEED_STEP)),
            );
            let (l, c) = self.chain(leaves, c, cool, &stop, &mut stats)?;
            if best.as_ref().is_none_or(|b| c < b.1) {
                best = Some((l, c));
            }
        }
        let (mut best, best_cost) = best.expect("at least one start");
        if warmth == Warmth::None && !stats.deadline_hit {
            // Its own stream: the places the descent tries do not depend on how many chains ran.
            self.rng = ChaCha8Rng::seed_from_u64(p.seed ^ POLISH_SEED);
            self.bounding = true;
            best = self.polish(best, best_cost, &free, &stop, &mut stats)?.0;
        }
        if warmth != Warmth::None && p.replan_hysteresis > 0.0 {
            self.budget = MAX_EXPANSIONS;
            self.bounding = true;
            best = self.keep_warm(best, warm, p.replan_hysteresis).0;
        }
        self.bounding = false;
        self.budget = MAX_EXPANSIONS;
        let (w, pc, _) = self.total(&best);
        let segments = (0..self.seg_count())
            .map(|i| {
                let e = self.seg_ends(&best, i);
                if e.from == e.to {
                    Segment {
                        leaves: vec![e.from],
                        cost: 0.0,
                        expansions: 0,
                    }
                } else {
                    self.segment(e.from, e.to, e.heading, e.plain, f32::INFINITY)
                        .cloned()
                        .expect("best plan has all its segments")
                }
            })
            .collect();
        Ok(Outcome {
            leaves: best,
            segments,
            way_cost: w,
            path_cost: pc,
            iterations: stats.iterations,
            pruned: stats.pruned,
            deadline_hit: stats.deadline_hit,
        })
    }
}

/// How much of a replan's previous plan its start keeps ([`Annealer::starts`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Warmth {
    /// No previous place (a cold plan), or fewer than half of them kept: planned anew.
    None,
    /// At least half of the free slots keep their previous place; the others lost it (not
    /// admitted now, not reached, or none: a step new to the story).
    Part,
    /// Every free slot keeps its previous place.
    All,
}

/// When a chain must stop early.
struct Stop<'c> {
    cancel: Option<&'c AtomicBool>,
    deadline: Option<Instant>,
}

impl Stop<'_> {
    /// `Err(Cancelled)` once the cancel flag is up; `Ok(true)` (and the deadline flagged in
    /// `stats`) once the deadline has passed: stop and return the best so far.
    fn reached(&self, stats: &mut Stats) -> Result<bool, AnnealError> {
        if self.cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
            return Err(AnnealError::Cancelled);
        }
        if self.deadline.is_some_and(|d| Instant::now() >= d) {
            stats.deadline_hit = true;
            return Ok(true);
        }
        Ok(false)
    }
}

/// Counters summed over chains.
#[derive(Default)]
struct Stats {
    iterations: u32,
    pruned: u32,
    deadline_hit: bool,
}
