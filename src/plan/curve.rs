//! The flight curve: a Bézier through the A* path, refined until it keeps clear of geometry.

use super::anneal::Outcome;
use super::bezier::{self, Bezier, fit_through, simplify};
use super::blocked::Blocked;
use super::request::Creature;
use crate::scene::{LeafId, Octree, Scene};
use glam::Vec3;

/// The path as a polyline: the creature's exact position, then leaf centres. The waypoints
/// (and the creature's position) are the points the curve must pass through.
pub(super) struct Polyline {
    /// Points, metres.
    pub points: Vec<Vec3>,
    /// The leaf of each point.
    pub path: Vec<LeafId>,
    /// Indices into `points` the curve must pass through, in order.
    pub must: Vec<usize>,
    /// Per entry of `must`: `true` for a waypoint, `false` for the creature's position.
    pub is_waypoint: Vec<bool>,
}

impl Polyline {
    /// The polyline of the annealer's outcome. `start` is the creature's leaf (with
    /// `creature`).
    pub fn new(
        o: &Octree,
        creature: Option<Creature>,
        start: Option<LeafId>,
        outcome: &Outcome,
    ) -> Polyline {
        let mut points: Vec<Vec3> = Vec::new();
        let mut path: Vec<LeafId> = Vec::new();
        let mut must: Vec<usize> = Vec::new();
        let mut is_waypoint: Vec<bool> = Vec::new();
        if let Some(c) = creature {
            points.push(c.position);
            path.push(start.expect("creature has a leaf"));
            must.push(0);
            is_waypoint.push(false);
        }
        for (k, &leaf) in outcome.leaves.iter().enumerate() {
            // With a creature, segment k ends at waypoint k; without, waypoint 0 starts the
            // path.
            let si = if creature.is_some() {
                Some(k)
            } else {
                k.checked_sub(1)
            };
            if let Some(seg) = si.map(|s| &outcome.segments[s]) {
                for &l in &seg.leaves[1..] {
                    points.push(o.leaf_center(l));
                    path.push(l);
                }
                // A waypoint in the leaf the creature is in: the curve still goes to the
                // waypoint's position (the leaf centre), not only to the creature.
                let c = o.leaf_center(leaf);
                if seg.leaves.len() == 1 && points.last().is_none_or(|p| p.distance(c) > 1e-3) {
                    points.push(c);
                    path.push(leaf);
                }
            } else {
                points.push(o.leaf_center(leaf));
                path.push(leaf);
            }
            must.push(points.len() - 1);
            is_waypoint.push(true);
        }
        Polyline {
            points,
            path,
            must,
            is_waypoint,
        }
    }

    /// The curve parameter of each waypoint, given the polyline index of each curve key
    /// (as [`build_curve`] returns them).
    pub fn waypoint_params(&self, keys: &[usize]) -> Vec<f32> {
        self.must
            .iter()
            .zip(&self.is_waypoint)
            .filter(|(_, w)| **w)
            .map(|(m, _)| {
                keys.iter()
                    .position(|x| x == m)
                    .expect("waypoints are keys") as f32
            })
            .collect()
    }
}

/// Arc-length spacing of the curve check samples, metres.
const CHECK_STEP: f32 = 0.25;

/// Fits the curve through the path and refines it until no sample enters a solid leaf or a
/// leaf too close to geometry (except near the start and the waypoints, where the creature
/// lands). Returns the curve and the polyline index of each curve key.
pub(super) fn build_curve(
    scene: &Scene,
    blocked: &Blocked,
    points: &[Vec3],
    path: &[LeafId],
    must: &[usize],
    heading: Vec3,
) -> (Bezier, Vec<usize>) {
    let o = scene.octree();
    let tol = o.min_voxel();
    let mut keys: Vec<usize> = Vec::new();
    for w in must.windows(2) {
        let mut k = Vec::new();
        simplify(points, w[0], w[1], tol, &mut k);
        if !keys.is_empty() {
            k.remove(0);
        }
        keys.extend(k);
    }
    if keys.is_empty() {
        keys.push(0);
    }
    let allowed: Vec<LeafId> = must.iter().map(|&m| path[m]).collect();
    let mut scale = vec![1.0f32; keys.len()];
    for _round in 0..64 {
        let pts: Vec<Vec3> = keys.iter().map(|&k| points[k]).collect();
        let curve = fit_through(&pts, heading, &scale);
        let bad = bad_pieces(scene, blocked, &curve, &allowed);
        if bad.is_empty() {
            return (curve, keys);
        }
        for &i in bad.iter().rev() {
            let (a, b) = (keys[i], keys[i + 1]);
            if b > a + 1 {
                keys.insert(i + 1, (a + b) / 2);
                scale.insert(i + 1, 1.0);
            } else {
                scale[i] *= 0.5;
                scale[i + 1] *= 0.5;
                if scale[i] < 0.05 {
                    scale[i] = 0.0;
                }
                if scale[i + 1] < 0.05 {
                    scale[i + 1] = 0.0;
                }
            }
        }
    }
    // Still not clean: straight pieces through every leaf centre of the path. A segment
    // between the centres of two face-adjacent leaves stays inside the two of them.
    let keys: Vec<usize> = (0..points.len()).collect();
    let zero = vec![0.0; keys.len()];
    (fit_through(points, heading, &zero), keys)
}

/// Pieces of `curve` with a sample in a solid leaf, or in a non-flyable or blocked leaf other
/// than the `allowed` endpoint leaves and their neighbours.
fn bad_pieces(scene: &Scene, blocked: &Blocked, curve: &Bezier, allowed: &[LeafId]) -> Vec<usize> {
    let o = scene.octree();
    let mut bad = Vec::new();
    for (i, piece) in curve.pieces().iter().enumerate() {
        let len =
            piece[0].distance(piece[1]) + piece[1].distance(piece[2]) + piece[2].distance(piece[3]);
        let n = ((len / CHECK_STEP).ceil() as usize).clamp(2, 100_000);
        let ok = (0..=n).all(|k| {
            let p = bezier::de_casteljau(piece, k as f32 / n as f32);
            let Some(l) = o.locate(p) else { return false };
            if o.is_solid(l) {
                return false;
            }
            o.is_flyable(l) && !blocked.has(l)
                || allowed.contains(&l)
                || o.neighbours(l).iter().any(|n| allowed.contains(n))
        });
        if !ok {
            bad.push(i);
        }
    }
    bad
}
