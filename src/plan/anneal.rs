//! Simulated annealing over waypoints (paper 5.3): Metropolis–Hastings acceptance on the
//! Boltzmann objective `exp(C_total / τ)`, 90 % local moves within a range that shrinks with
//! the temperature to 20 %, 10 % swaps, stop when the best cost changes by < 3 % per window.

use super::astar::{MAX_EXPANSIONS, SearchSpace, Segment, search};
use super::cost::CostField;
use super::prepared::bucket;
use crate::scene::LeafId;
use glam::Vec3;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// Random candidates examined per waypoint when starting cold.
const INIT_SAMPLES: usize = 48;

/// Candidate leaves of one placement kind for one plan.
pub struct Candidates<'p> {
    /// Candidates within `D_max` of the user.
    pub all: Vec<LeafId>,
    /// Those whose centre is in the first viewer's frustum.
    pub in_view: Vec<LeafId>,
    grid: &'p HashMap<(i32, i32), Vec<LeafId>>,
    eye: Vec3,
    d_max: f32,
    /// Only leaves whose compatibility for this action is at least this floor.
    floor: Option<(usize, f32)>,
}

impl<'p> Candidates<'p> {
    /// Candidates from a per-scene list and its grid, limited to `D_max` of the first viewer
    /// and, with `floor = Some((action, z))`, to leaves at least `z` compatible with `action`.
    pub fn new(
        field: &CostField,
        list: &[LeafId],
        centers: &[Vec3],
        grid: &'p HashMap<(i32, i32), Vec<LeafId>>,
        floor: Option<(usize, f32)>,
    ) -> Self {
        let eye = field.viewers.first().map_or(Vec3::ZERO, |v| v.eye);
        let d_max = field.params.d_max;
        let frustum = field.viewers.first().map(|v| v.frustum());
        let mut all = Vec::new();
        let mut in_view = Vec::new();
        for (&c, &p) in list.iter().zip(centers) {
            if p.distance_squared(eye) > d_max * d_max
                || floor.is_some_and(|(a, z)| field.scene.compatibility(c, a) < z)
            {
                continue;
            }
            all.push(c);
            if frustum.is_some_and(|f| f.contains(p)) {
                in_view.push(c);
            }
        }
        Candidates {
            all,
            in_view,
            grid,
            eye,
            d_max,
            floor,
        }
    }
    /// May `leaf` stand in for one of these candidates (a warm start, a swap)?
    fn admits(&self, scene: &crate::scene::Scene, leaf: LeafId) -> bool {
        self.floor
            .is_none_or(|(a, z)| scene.compatibility(leaf, a) >= z)
    }
    /// A random candidate within about `r` metres (x/z) of `p`, if one is found.
    fn near(&self, field: &CostField, rng: &mut ChaCha8Rng, p: Vec3, r: f32) -> Option<LeafId> {
        let o = field.scene.octree();
        for _ in 0..12 {
            let a = rng.random_range(0.0..std::f32::consts::TAU);
            let d = r * rng.random_range(0.0f32..1.0).sqrt();
            let q = Vec3::new(p.x + a.cos() * d, p.y, p.z + a.sin() * d);
            if let Some(b) = self.grid.get(&bucket(q)) {
                let c = b[rng.random_range(0..b.len())];
                if o.leaf_center(c).distance(self.eye) <= self.d_max && self.admits(field.scene, c)
                {
                    return Some(c);
                }
            }
        }
        None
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
    /// Proposals rejected by the cost bound before any path search.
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

/// The annealer's working state for one plan.
pub struct Annealer<'f, 'a, 'p> {
    field: &'f mut CostField<'a>,
    space: SearchSpace,
    cache: HashMap<Key, Option<Segment>>,
    start: Option<(LeafId, Vec3)>,
    slots: Vec<Slot>,
    cands: Vec<Candidates<'p>>,
    rng: ChaCha8Rng,
    /// Expansion budget of the searches being run now.
    budget: u32,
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
        Annealer {
            field,
            space: SearchSpace::new(n),
            cache: HashMap::new(),
            start,
            slots,
            cands,
            rng: ChaCha8Rng::seed_from_u64(seed),
            budget: MAX_EXPANSIONS,
        }
    }

    /// Total A* expansions so far.
    pub fn expansions(&self) -> u64 {
        self.space.expansions
    }

    fn segment(
        &mut self,
        from: LeafId,
        to: LeafId,
        heading: Vec3,
        plain: bool,
    ) -> Option<&Segment> {
        let key = (from, to, plain);
        if !self.cache.contains_key(&key) {
            let s = search(
                self.field,
                &mut self.space,
                from,
                to,
                heading,
                plain,
                self.budget,
            );
            self.cache.insert(key, s);
        }
        self.cache.get(&key).and_then(|s| s.as_ref())
    }

    /// Segment `i`'s endpoints: `i = 0` is start → slot 0 when there is a start.
    fn seg_cost(&mut self, leaves: &[LeafId], i: usize) -> f32 {
        let plain_mode = self.field.traditional();
        let (from, to, heading, plain) = match (self.start, i) {
            (Some((s, h)), 0) => (s, leaves[0], h, plain_mode),
            (Some(_), k) => (
                leaves[k - 1],
                leaves[k],
                Vec3::ZERO,
                plain_mode || self.both_fixed(k - 1, k),
            ),
            (None, k) => (
                leaves[k],
                leaves[k + 1],
                Vec3::ZERO,
                plain_mode || self.both_fixed(k, k + 1),
            ),
        };
        if from == to {
            return 0.0;
        }
        self.segment(from, to, heading, plain)
            .map_or(f32::INFINITY, |s| s.cost)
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

    /// Cold start: per free slot, candidates ranked by their waypoint cost plus a straight-line
    /// estimate of the path cost from the previous place, half of them drawn from the user's
    /// view; the best one the path can reach is taken.
    fn initial(&mut self, warm: &[Option<LeafId>]) -> Result<Vec<LeafId>, AnnealError> {
        let o = self.field.scene.octree();
        let cell = o.min_voxel();
        let p = self.field.params.clone();
        let mut leaves: Vec<LeafId> = Vec::with_capacity(self.slots.len());
        for k in 0..self.slots.len() {
            let mut options: Vec<LeafId> = Vec::new();
            if let Some(f) = self.slots[k].fixed {
                options.push(f);
            } else {
                if let Some(Some(w)) = warm.get(k)
                    && self.cands[self.slots[k].candidates].admits(self.field.scene, *w)
                {
                    options.push(*w);
                }
                let ci = self.slots[k].candidates;
                let n = self.cands[ci].all.len();
                let mut sample: Vec<LeafId> = Vec::with_capacity(INIT_SAMPLES * 2);
                for _ in 0..INIT_SAMPLES {
                    sample.push(self.cands[ci].all[self.rng.random_range(0..n)]);
                }
                let seen = &self.cands[ci].in_view;
                for _ in 0..INIT_SAMPLES.min(seen.len()) {
                    sample.push(seen[self.rng.random_range(0..seen.len())]);
                }
                // The most compatible places too, in view and anywhere: a pond among twenty
                // thousand lawn leaves is rarely drawn at random.
                let action = self.slots[k].action;
                for list in [&self.cands[ci].in_view, &self.cands[ci].all] {
                    sample.extend(most_compatible(
                        self.field.scene,
                        list,
                        action,
                        INIT_SAMPLES / 2,
                    ));
                }
                let prev = match (k, self.start) {
                    (0, Some((s, _))) => Some(o.leaf_center(s)),
                    (0, None) => None,
                    _ => Some(o.leaf_center(leaves[k - 1])),
                };
                let mut scored: Vec<(f32, LeafId)> = Vec::with_capacity(sample.len());
                for l in sample {
                    let c = o.leaf_center(l);
                    let rate = self.field.node_rate(l);
                    let path = prev.map_or(0.0, |q| q.distance(c) / cell * rate);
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

    /// Runs the annealing. `warm` gives a previous leaf per slot (replan).
    pub fn run(
        &mut self,
        warm: &[Option<LeafId>],
        cancel: Option<&AtomicBool>,
        deadline: Option<Instant>,
    ) -> Result<Outcome, AnnealError> {
        let p = self.field.params.clone();
        self.budget = MAX_EXPANSIONS;
        let mut cur = self.initial(warm)?;
        let (way, mut path, _) = self.total(&cur);
        let mut cost = self.objective(way, path);
        if !cost.is_finite() {
            let slot = (0..self.seg_count())
                .find(|&i| !self.seg_cost(&cur, i).is_finite())
                .unwrap_or(0);
            let slot = if self.start.is_some() { slot } else { slot + 1 };
            return Err(AnnealError::Unreachable {
                slot: slot.min(self.slots.len() - 1),
            });
        }
        let (mut best, mut best_cost) = (cur.clone(), cost);
        let free: Vec<usize> = (0..self.slots.len())
            .filter(|&k| self.slots[k].fixed.is_none())
            .collect();
        let t0 = (0.05 * cost).max(1e-3);
        // A replan warm-started in every free slot resumes where annealing ended: cool, with
        // the move range already at its floor.
        let warm_all = !free.is_empty()
            && free
                .iter()
                .all(|&k| warm.get(k).copied().flatten() == Some(cur[k]));
        let mut tau = if warm_all {
            t0 * p.min_move_range_fraction
        } else {
            t0
        };
        let mut window_best = best_cost;
        let (mut iterations, mut pruned, mut deadline_hit) = (0u32, 0u32, false);
        self.budget = if p.move_expansion_budget == 0 {
            MAX_EXPANSIONS
        } else {
            p.move_expansion_budget
        };
        while !free.is_empty() && iterations < p.max_iterations {
            if cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                return Err(AnnealError::Cancelled);
            }
            if deadline.is_some_and(|d| Instant::now() >= d) {
                deadline_hit = true;
                break;
            }
            iterations += 1;
            let mut next = cur.clone();
            let mut touched: Vec<usize> = Vec::with_capacity(2);
            let local =
                free.len() < 2 || self.rng.random_range(0.0f32..1.0) < p.local_move_probability;
            if local {
                let k = free[self.rng.random_range(0..free.len())];
                let range = p.move_range * (tau / t0).clamp(p.min_move_range_fraction, 1.0);
                let here = self.field.scene.octree().leaf_center(cur[k]);
                let Some(c) = self.cands[self.slots[k].candidates].near(
                    self.field,
                    &mut self.rng,
                    here,
                    range,
                ) else {
                    continue;
                };
                next[k] = c;
                touched.push(k);
            } else {
                let a = free[self.rng.random_range(0..free.len())];
                let b = free[self.rng.random_range(0..free.len())];
                let scene = self.field.scene;
                if a == b
                    || cur[a] == cur[b]
                    || !self.cands[self.slots[a].candidates].admits(scene, cur[b])
                    || !self.cands[self.slots[b].candidates].admits(scene, cur[a])
                {
                    continue;
                }
                next.swap(a, b);
                touched.extend([a, b]);
            }
            // Metropolis: accept iff ΔC < −τ ln u. Draw u first so a bound can reject early.
            let threshold = -tau * self.rng.random_range(f32::MIN_POSITIVE..1.0f32).ln();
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
                pruned += 1;
            } else {
                let new_segs: f32 = segs.iter().map(|&s| self.seg_cost(&next, s)).sum();
                let path_next = path - old_segs + new_segs;
                let c = self.objective(way_next, path_next);
                if c.is_finite() && c - cost <= threshold {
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
            let first_check = if warm_all { p.window } else { 3 * p.window };
            if iterations % p.window == 0 && iterations >= first_check {
                if window_best - best_cost < p.convergence * window_best {
                    break;
                }
                window_best = best_cost;
            } else if iterations % p.window == 0 {
                window_best = best_cost;
            }
        }
        let (w, pc, _) = self.total(&best);
        let segments = (0..self.seg_count())
            .map(|i| {
                let (from, to, heading, plain) = match (self.start, i) {
                    (Some((s, h)), 0) => (s, best[0], h, self.field.traditional()),
                    (Some(_), k) => (
                        best[k - 1],
                        best[k],
                        Vec3::ZERO,
                        self.field.traditional() || self.both_fixed(k - 1, k),
                    ),
                    (None, k) => (
                        best[k],
                        best[k + 1],
                        Vec3::ZERO,
                        self.field.traditional() || self.both_fixed(k, k + 1),
                    ),
                };
                if from == to {
                    Segment {
                        leaves: vec![from],
                        cost: 0.0,
                        expansions: 0,
                    }
                } else {
                    self.segment(from, to, heading, plain)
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
            iterations,
            pruned,
            deadline_hit,
        })
    }
}
