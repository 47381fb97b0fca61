//! Cost terms of the paper (eq. 7–10) and the beyond-the-paper comfort terms, evaluated per
//! leaf for one plan (one pose).

use super::params::{Mode, PlanParams};
use super::pose::UserPose;
use super::prepared::Prepared;
use super::visibility::Visibility;
use crate::scene::{LeafId, Scene};
use glam::Vec3;

/// Everything that prices a leaf for one plan: the scene, the weights, the viewers and their
/// memoised visibility.
pub struct CostField<'a> {
    /// The scene.
    pub scene: &'a Scene,
    /// Weights and settings.
    pub params: &'a PlanParams,
    /// Viewers (the first is "the user"; distance is to the nearest).
    pub viewers: &'a [UserPose],
    /// Memoised visibility.
    pub vis: Visibility,
    /// Leaf centres ([`Prepared::centers`]).
    pub centers: &'a [Vec3],
    /// Memoised [`CostField::node_rate`] per leaf (NaN until asked).
    rate: super::scratch::Memo,
    /// Leaves the request's obstacles block (none unless set after [`CostField::new`]).
    pub blocked: super::blocked::Blocked,
}

impl<'a> CostField<'a> {
    /// A field for these viewers; renders their depth maps.
    pub fn new(
        scene: &'a Scene,
        prepared: &'a Prepared,
        params: &'a PlanParams,
        viewers: &'a [UserPose],
    ) -> Self {
        let vis = Visibility::new(
            scene,
            prepared,
            viewers,
            params.viewers,
            params.depth_map_width,
        );
        CostField {
            scene,
            params,
            viewers,
            vis,
            centers: &prepared.centers,
            rate: super::scratch::Memo::new(scene.octree().leaf_count()),
            blocked: Default::default(),
        }
    }

    /// Distance from the nearest viewer's eye to `p`, metres.
    #[inline]
    pub fn user_distance(&self, p: Vec3) -> f32 {
        self.viewers
            .iter()
            .map(|v| v.eye.distance(p))
            .fold(f32::INFINITY, f32::min)
    }

    /// `C_l(v, a) = 1 − Z_a(v)` (eq. 7).
    #[inline]
    pub fn compat_cost(&self, leaf: LeafId, action: usize) -> f32 {
        1.0 - self.scene.compatibility(leaf, action)
    }

    /// `C_d(v) = d_v / D_max` (eq. 9), or with a comfort band, the distance outside the band
    /// over `D_max`.
    #[inline]
    pub fn distance_cost(&self, p: Vec3) -> f32 {
        let d = self.user_distance(p);
        let over = match self.params.comfort_band {
            None => d,
            Some((near, far)) => (near - d).max(0.0) + (d - far).max(0.0),
        };
        over / self.params.d_max
    }

    /// Neck-comfort cost in `[0, 1]`: elevation of `p` above the first viewer's horizon beyond
    /// the free angle, over the rest of the way to straight up.
    #[inline]
    pub fn neck_cost(&self, p: Vec3) -> f32 {
        let Some(v) = self.viewers.first() else {
            return 0.0;
        };
        let d = p - v.eye;
        let elev = d.y.atan2(Vec3::new(d.x, 0.0, d.z).length()).to_degrees();
        ((elev - self.params.neck_free_deg) / (90.0 - self.params.neck_free_deg)).max(0.0)
    }

    /// The unweighted per-voxel path cost terms at `leaf` (eq. 6 without smoothness); a term
    /// whose weight is zero is not evaluated and reads 0.
    #[inline]
    pub fn node_costs(&mut self, leaf: LeafId) -> NodeCosts {
        let p = self.centers[leaf as usize];
        NodeCosts {
            distance: self.distance_cost(p),
            visibility: if self.params.lambda_vp > 0.0 {
                self.vis.cost(self.scene, leaf)
            } else {
                0.0
            },
            neck: if self.params.neck_weight > 0.0 {
                self.neck_cost(p)
            } else {
                0.0
            },
        }
    }

    /// Per-voxel path cost without smoothness: `λ_vp C_v + λ_d C_d` (+ neck), eq. 6
    /// ([`NodeCosts::rate`] of [`CostField::node_costs`], memoised).
    #[inline]
    pub fn node_rate(&mut self, leaf: LeafId) -> f32 {
        let cached = self.rate.get(leaf as usize);
        if !cached.is_nan() {
            return cached;
        }
        let r = self.node_costs(leaf).rate(self.params);
        self.rate.set(leaf as usize, r);
        r
    }

    /// Asks the cache for `leaf`'s memoised rate (a hint).
    #[inline(always)]
    pub(crate) fn prefetch_rate(&self, leaf: LeafId) {
        super::astar::prefetch(self.rate.as_ptr().wrapping_add(leaf as usize));
    }

    /// One step of a path from leaf `u` to its neighbour `v`, the creature arriving at `u`
    /// from the point `from` (`u`'s own centre for no turn). `plain` prices length only
    /// (traditional A*). This is the one step cost: the cost breakdown
    /// ([`super::metrics::segment_terms`]) splits its steps into their terms, and the A*
    /// search ([`super::astar::search`]) adds up [`Step::cost`], written out in its inner loop
    /// with the same arithmetic.
    #[inline]
    pub fn step(&mut self, from: Vec3, u: LeafId, v: LeafId, plain: bool) -> Step {
        let incoming = (self.centers[u as usize] - from).normalize_or_zero();
        self.step_in(incoming, u, v, plain)
    }

    /// [`CostField::step`] with the creature's incoming direction at `u` given as a unit
    /// vector (`(u − from).normalize_or_zero()`), normalised once per leaf instead of once
    /// per neighbour. The same numbers as [`CostField::step`].
    #[inline]
    pub fn step_in(&mut self, incoming: Vec3, u: LeafId, v: LeafId, plain: bool) -> Step {
        let (uc, vc) = (self.centers[u as usize], self.centers[v as usize]);
        let d = vc - uc;
        let dist = d.length();
        let len = dist / self.scene.octree().min_voxel();
        if plain {
            return Step {
                len,
                rate: 1.0,
                turn: 0.0,
                smoothness: 0.0,
            };
        }
        let (turn, smoothness) = if self.params.lambda_s > 0.0 {
            // One square root per step: the direction from the length already taken.
            let dir = if dist > 0.0 { d / dist } else { Vec3::ZERO };
            let t = turn_cost_in(incoming, dir);
            (t, self.params.lambda_s * t)
        } else {
            (0.0, 0.0)
        };
        Step {
            len,
            rate: self.node_rate(v),
            turn,
            smoothness,
        }
    }

    /// Waypoint cost of `leaf` for `action`: `λ_l C_l + λ_vw C_v` (eq. 5, one term).
    #[inline]
    pub fn waypoint_cost(&mut self, leaf: LeafId, action: usize) -> f32 {
        let mut c = self.params.lambda_l * self.compat_cost(leaf, action);
        if self.params.lambda_vw > 0.0 {
            c += self.params.lambda_vw * self.vis.cost(self.scene, leaf);
        }
        c
    }

    /// `true` if the mode ignores the user (plain shortest paths).
    pub fn traditional(&self) -> bool {
        self.params.mode == Mode::Traditional
    }
}

/// The unweighted per-voxel path cost terms at one leaf.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct NodeCosts {
    /// `C_d` (eq. 9).
    pub distance: f32,
    /// `C_v` (eq. 8); 0 when `λ_vp = 0`.
    pub visibility: f32,
    /// Neck-comfort cost; 0 when its weight is 0.
    pub neck: f32,
}

impl NodeCosts {
    /// The per-voxel rate `λ_d C_d + λ_vp C_v + w_neck · neck`.
    #[inline]
    pub fn rate(&self, p: &PlanParams) -> f32 {
        p.lambda_d * self.distance + p.lambda_vp * self.visibility + p.neck_weight * self.neck
    }
}

/// One step of a path ([`CostField::step`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    /// Length in finest-voxel units (so a path's cost does not depend on how finely the
    /// octree split).
    pub len: f32,
    /// Per-voxel rate of the leaf stepped to ([`CostField::node_rate`]); 1 for a length-only
    /// step.
    pub rate: f32,
    /// `C_s` of the turn into the step (eq. 10); 0 for a length-only step or when `λ_s = 0`.
    pub turn: f32,
    /// `λ_s C_s`.
    pub smoothness: f32,
}

impl Step {
    /// The step's path cost: `len · (rate + λ_s C_s)` (eq. 6 weighted by length); `len` for a
    /// length-only step.
    #[inline]
    pub fn cost(&self) -> f32 {
        self.len * (self.rate + self.smoothness)
    }
}

/// `C_s = (1 − cos θ) / 2` for the turn from direction `a→b` to `b→c` (eq. 10).
#[inline]
pub fn turn_cost(a: Vec3, b: Vec3, c: Vec3) -> f32 {
    turn_cost_in((b - a).normalize_or_zero(), (c - b).normalize_or_zero())
}

/// [`turn_cost`] of two directions given as unit vectors (or zero for none: no turn).
#[inline]
pub fn turn_cost_in(u: Vec3, v: Vec3) -> f32 {
    if u == Vec3::ZERO || v == Vec3::ZERO {
        return 0.0;
    }
    0.5 * (1.0 - u.dot(v).clamp(-1.0, 1.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn turn_cost_is_zero_straight_half_at_right_angle_one_reversing() {
        let (a, b) = (Vec3::ZERO, Vec3::X);
        assert_eq!(turn_cost(a, b, Vec3::new(2.0, 0.0, 0.0)), 0.0);
        assert!((turn_cost(a, b, Vec3::new(1.0, 1.0, 0.0)) - 0.5).abs() < 1e-6);
        assert!((turn_cost(a, b, Vec3::ZERO) - 1.0).abs() < 1e-6);
    }
}
