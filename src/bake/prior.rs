//! The no-model semantic prior: compatibility from labels and their neighbourhood, so a scene
//! works without a trained predictor. It is a prior, recorded as such in the scene
//! ([`PRIOR_SOURCE`]); the learned predictor replaces it.

use crate::scene::octree::{LeafId, flags};
use crate::scene::{LabelId, Octree, Scene};
use glam::Vec3;

/// Provenance string stored in scenes whose compatibility comes from this prior.
pub const PRIOR_SOURCE: &str = "prior:semantic-v1";

/// Seed points (leaf centres) in an implicit k-d tree (each slice's middle point splits the
/// rest on axis `depth % 3`), for the distance from a leaf centre to the nearest seed within
/// `radius`. Tree crowns and ponds give thousands of seeds within a radius, so a search that
/// prunes by distance beats scanning every seed of the nearby grid cells.
struct Seeds {
    radius: f32,
    points: Vec<Vec3>,
}

impl Seeds {
    fn new(scene: &Scene, among: &[LeafId], radius: f32, seed: impl Fn(LeafId) -> bool) -> Seeds {
        let o = scene.octree();
        let mut points: Vec<Vec3> = among
            .iter()
            .filter(|&&i| seed(i))
            .map(|&i| o.leaf_center(i))
            .collect();
        Self::build(&mut points, 0);
        Seeds { radius, points }
    }

    fn none(radius: f32) -> Seeds {
        Seeds {
            radius,
            points: Vec::new(),
        }
    }

    fn build(pts: &mut [Vec3], depth: usize) {
        if pts.len() <= 1 {
            return;
        }
        let axis = depth % 3;
        let mid = pts.len() / 2;
        pts.select_nth_unstable_by(mid, |a, b| a[axis].total_cmp(&b[axis]));
        let (left, right) = pts.split_at_mut(mid);
        Self::build(left, depth + 1);
        Self::build(&mut right[1..], depth + 1);
    }

    /// Straight-line distance (metres) from `p` to the nearest seed, `f32::INFINITY` beyond
    /// the radius: the minimum of `seed.distance(p)` over every seed within the radius,
    /// whatever the order the seeds came in.
    fn distance(&self, p: Vec3) -> f32 {
        let mut best = f32::INFINITY;
        Self::nearest(&self.points, 0, p, self.radius, &mut best);
        if best <= self.radius {
            best
        } else {
            f32::INFINITY
        }
    }

    fn nearest(pts: &[Vec3], depth: usize, p: Vec3, radius: f32, best: &mut f32) {
        if pts.is_empty() {
            return;
        }
        let mid = pts.len() / 2;
        let s = pts[mid];
        *best = best.min(s.distance(p));
        let axis = depth % 3;
        let d = p[axis] - s[axis];
        let (near, far) = if d < 0.0 {
            (&pts[..mid], &pts[mid + 1..])
        } else {
            (&pts[mid + 1..], &pts[..mid])
        };
        Self::nearest(near, depth + 1, p, radius, best);
        // A seed beyond the splitting plane is at least |d| away (the margin covers the
        // rounding of a computed distance against |d|).
        if d.abs() <= best.min(radius) * (1.0 + 1e-5) {
            Self::nearest(far, depth + 1, p, radius, best);
        }
    }
}

/// Whether leaf `i` is a water seed of the prior: an open water surface (`water`: the label's
/// id, if the scene has it). A live splice asks the same of old and new leaves.
pub(crate) fn is_water_seed(o: &Octree, i: LeafId, water: Option<LabelId>) -> bool {
    water.is_some()
        && o.leaf_label(i) == water
        && o.leaf_flags(i) & (flags::SURFACE | flags::OPEN) == flags::SURFACE | flags::OPEN
}

/// Whether leaf `i` is a tree seed of the prior: a tree-labelled solid.
pub(crate) fn is_tree_seed(o: &Octree, i: LeafId, tree: Option<LabelId>) -> bool {
    tree.is_some() && o.is_solid(i) && o.leaf_label(i) == tree
}

/// `true` if a tree-labelled solid lies above the leaf within `height` metres.
fn under_canopy(scene: &Scene, i: LeafId, tree: LabelId, height: f32) -> bool {
    let o = scene.octree();
    let (_, max) = o.leaf_bounds(i);
    let mut p = o.leaf_center(i);
    let top = p.y + height;
    p.y = max.y + 0.5 * o.min_voxel();
    let mut below = i;
    while p.y < top {
        let Some(c) = o.cell_of(p) else { return false };
        // The leaf holding `c` borders the one below it: looked up among that leaf's
        // neighbours (the walk goes up one leaf at a time), not searched from the root.
        let j = leaf_among(o, o.neighbours(below), c).unwrap_or_else(|| o.locate_cell(c));
        if o.is_solid(j) {
            return o.leaf_label(j) == Some(tree);
        }
        p.y = o.leaf_bounds(j).1.y + 0.5 * o.min_voxel();
        below = j;
    }
    false
}

/// The leaf of `leaves` holding finest cell `c`, if any.
fn leaf_among(o: &crate::scene::Octree, leaves: &[LeafId], c: [u32; 3]) -> Option<LeafId> {
    leaves.iter().copied().find(|&v| {
        let (m, s) = o.leaf_cells(v);
        (0..3).all(|a| c[a] >= m[a] && c[a] < m[a] + s)
    })
}

/// Compatibility per leaf and action (leaf-major) from labels: water surfaces suit *swim*,
/// shores *drink*, ground under canopy *sleep*, benches, rocks, roofs and lawns *sit*, lawns
/// *eat*.
/// Only open surface leaves get non-zero values; unknown action names get zero everywhere.
///
/// The distances to water and trees are straight lines between leaf centres, so a leaf's
/// values depend only on the scene within 15 m of it (what a live update recomputes).
pub fn semantic_prior(scene: &Scene, actions: &[String]) -> Vec<f32> {
    let all: Vec<LeafId> = (0..scene.octree().leaf_count() as LeafId).collect();
    prior_for(scene, actions, &all)
}

/// Distance (metres) up to which water surfaces make a shore.
pub(crate) const WATER_REACH: f32 = 10.0;
/// Distance (metres) up to which tree solids make a lawn a sleeping place.
pub(crate) const TREE_REACH: f32 = 6.0;
/// Height (metres) above a surface up to which a tree crown makes it "under canopy".
pub(crate) const CANOPY_REACH: f32 = 15.0;

/// [`semantic_prior`] of the leaves `leaves` only: `leaves.len() × actions.len()` values,
/// leaf-major in the order given.
pub(crate) fn prior_for(scene: &Scene, actions: &[String], leaves: &[LeafId]) -> Vec<f32> {
    prior_for_near(scene, actions, leaves, None)
}

/// [`prior_for`] looking for water only among the leaves overlapping the cell box
/// `seeds_in[0]` and for trees only among those overlapping `seeds_in[1]` (inclusive; `None`:
/// everywhere). The boxes must hold every leaf within [`WATER_REACH`] and [`TREE_REACH`] of
/// `leaves` for the result to equal [`prior_for`]'s.
pub(crate) fn prior_for_near(
    scene: &Scene,
    actions: &[String],
    leaves: &[LeafId],
    seeds_in: Option<[([u32; 3], [u32; 3]); 2]>,
) -> Vec<f32> {
    let o = scene.octree();
    let labels = scene.labels();
    let id = |n: &str| labels.id(n);
    let (water, tree, grass, ground, road, building, rock, bench) = (
        id("water"),
        id("tree"),
        id("grass"),
        id("ground"),
        id("road"),
        id("building"),
        id("rock"),
        // Not built in: the OSM importer adds it for benches and picnic tables.
        id("bench"),
    );
    let is = |l: Option<LabelId>, want: Option<LabelId>| l.is_some() && l == want;
    let surface = |i: LeafId| {
        o.leaf_flags(i) & (flags::SURFACE | flags::OPEN) == flags::SURFACE | flags::OPEN
    };
    let wanted = leaves.iter().any(|&i| surface(i));
    let among = |k: usize| -> Vec<LeafId> {
        match seeds_in {
            None => (0..o.leaf_count() as LeafId).collect(),
            Some(b) => {
                let mut v = Vec::new();
                o.for_each_leaf_in_cells(b[k].0, b[k].1, &mut |i| v.push(i));
                v
            }
        }
    };
    let none = Seeds::none;
    let to_water = if wanted && water.is_some() {
        Seeds::new(scene, &among(0), WATER_REACH, |i| {
            is_water_seed(o, i, water)
        })
    } else {
        none(WATER_REACH)
    };
    let to_tree = if wanted && tree.is_some() {
        Seeds::new(scene, &among(1), TREE_REACH, |i| is_tree_seed(o, i, tree))
    } else {
        none(TREE_REACH)
    };
    let mut out = vec![0.0f32; leaves.len() * actions.len()];
    for (k, &i) in leaves.iter().enumerate() {
        if !surface(i) {
            continue;
        }
        let l = o.leaf_label(i);
        let on_water = is(l, water);
        let canopy = tree.is_some_and(|t| !on_water && under_canopy(scene, i, t, CANOPY_REACH));
        let c = o.leaf_center(i);
        let dw = to_water.distance(c);
        let dt = to_tree.distance(c);
        let lawn = is(l, grass) || is(l, ground);
        for (a, name) in actions.iter().enumerate() {
            let v = match name.to_ascii_lowercase().as_str() {
                "swim" if on_water => 1.0,
                "swim" => 0.0,
                "drink" => {
                    if on_water {
                        0.4
                    } else if dw <= 8.0 {
                        1.0 - dw / 10.0
                    } else {
                        0.0
                    }
                }
                "sleep" => {
                    if canopy {
                        0.95
                    } else if lawn && dt <= 5.0 {
                        0.75 - 0.05 * dt
                    } else if is(l, grass) {
                        0.3
                    } else if is(l, ground) {
                        0.2
                    } else if on_water {
                        0.0
                    } else {
                        0.1
                    }
                }
                "sit" => {
                    if is(l, bench) {
                        0.95
                    } else if is(l, rock) {
                        0.9
                    } else if is(l, building) {
                        0.7
                    } else if is(l, grass) {
                        0.5
                    } else if is(l, ground) {
                        0.4
                    } else if is(l, road) || is(l, tree) {
                        0.25
                    } else {
                        0.0
                    }
                }
                "eat" => {
                    if is(l, grass) && !canopy {
                        0.9
                    } else if lawn && dt <= 5.0 {
                        0.7
                    } else if is(l, ground) {
                        0.5
                    } else if is(l, rock) {
                        0.3
                    } else if on_water || is(l, road) || is(l, building) {
                        0.1
                    } else {
                        0.2
                    }
                }
                _ => 0.0,
            };
            out[k * actions.len() + a] = v;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bake::procedural::{Preset, generate_with_layout};
    use crate::bake::{BakeParams, bake};
    use glam::Vec2;
    use rand::{RngExt, SeedableRng};

    /// The canopy walk that steps through neighbour lists finds what a walk locating every
    /// step from the root finds, for every open surface of three baked scenes.
    #[test]
    fn the_canopy_walk_through_neighbours_equals_the_walk_by_locate() {
        let by_locate = |scene: &Scene, i: LeafId, tree: LabelId, height: f32| {
            let o = scene.octree();
            let (_, max) = o.leaf_bounds(i);
            let mut p = o.leaf_center(i);
            let top = p.y + height;
            p.y = max.y + 0.5 * o.min_voxel();
            while p.y < top {
                let Some(j) = o.locate(p) else { return false };
                if o.is_solid(j) {
                    return o.leaf_label(j) == Some(tree);
                }
                p.y = o.leaf_bounds(j).1.y + 0.5 * o.min_voxel();
            }
            false
        };
        let (mut surfaces, mut covered) = (0, 0);
        for (seed, voxel) in [(1u64, 2.0), (2, 1.0), (3, 0.5)] {
            let soup = crate::bake::procedural::generate(Preset::Small, seed);
            let params = BakeParams {
                min_voxel: voxel,
                ..BakeParams::default()
            };
            let scene = bake(&soup, &params, None).unwrap();
            let o = scene.octree();
            let tree = scene.labels().id("tree").unwrap();
            for i in 0..o.leaf_count() as LeafId {
                if o.leaf_flags(i) & (flags::SURFACE | flags::OPEN) != flags::SURFACE | flags::OPEN
                {
                    continue;
                }
                let want = by_locate(&scene, i, tree, CANOPY_REACH);
                assert_eq!(
                    under_canopy(&scene, i, tree, CANOPY_REACH),
                    want,
                    "leaf {i}"
                );
                surfaces += 1;
                covered += usize::from(want);
            }
        }
        assert!(
            surfaces > 10_000 && covered > 100,
            "{surfaces} surfaces, {covered} under trees"
        );
    }

    /// The k-d tree's nearest seed equals a scan of every seed, to the bit, over clustered
    /// and spread seeds, points inside and outside the radius, and several seeds.
    #[test]
    fn seed_distances_equal_a_scan_of_every_seed() {
        let (mut checked, mut within) = (0, 0);
        for seed in 0..6u64 {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let n = [0usize, 1, 2, 50, 2000, 5000][seed as usize];
            // Half the seeds on a grid of 0.25 m (ties on the splitting planes), half spread.
            let mut points: Vec<Vec3> = (0..n)
                .map(|k| {
                    if k % 2 == 0 {
                        Vec3::new(
                            rng.random_range(0..40) as f32 * 0.25,
                            rng.random_range(0..8) as f32 * 0.25,
                            rng.random_range(0..40) as f32 * 0.25,
                        )
                    } else {
                        Vec3::new(
                            rng.random_range(-20.0..30.0),
                            rng.random_range(-5.0..10.0),
                            rng.random_range(-20.0..30.0),
                        )
                    }
                })
                .collect();
            let all = points.clone();
            Seeds::build(&mut points, 0);
            let seeds = Seeds {
                radius: 6.0,
                points,
            };
            for _ in 0..3000 {
                let p = Vec3::new(
                    rng.random_range(-30.0..40.0),
                    rng.random_range(-10.0..15.0),
                    rng.random_range(-30.0..40.0),
                );
                let scan = all
                    .iter()
                    .map(|s| s.distance(p))
                    .fold(f32::INFINITY, f32::min);
                let want = if scan <= 6.0 { scan } else { f32::INFINITY };
                assert_eq!(
                    seeds.distance(p).to_bits(),
                    want.to_bits(),
                    "seed {seed}, {p}"
                );
                checked += 1;
                within += usize::from(want.is_finite());
            }
        }
        assert_eq!(checked, 18_000);
        assert!(
            within > 3000,
            "{within} points had a seed within the radius"
        );
    }

    #[test]
    fn the_prior_on_the_baked_campus_puts_swim_on_the_lake_and_sleep_under_trees() {
        let (soup, layout) = generate_with_layout(Preset::Campus, 1);
        let scene = bake(&soup, &BakeParams::default(), None).unwrap();
        assert_eq!(scene.compat_source(), PRIOR_SOURCE);
        let o = scene.octree();
        let (swim, sleep) = (
            scene.action_index("swim").unwrap(),
            scene.action_index("sleep").unwrap(),
        );
        let surfaces: Vec<LeafId> = (0..o.leaf_count() as LeafId)
            .filter(|&i| crate::bake::sampling::is_sampled(&scene, i))
            .collect();
        // Within one voxel diagonal of the shore counts as on it (leaf centres vs a circle).
        let margin = 2.0 * o.min_voxel();
        let within = |i: LeafId, r: f32| {
            let c = o.leaf_center(i);
            Vec2::new(c.x, c.z).distance(layout.lake_center) < r
        };
        let on_lake = |i: LeafId| within(i, layout.lake_radius + margin);
        // Swim: high on the lake, nowhere else.
        let swimmable: Vec<LeafId> = surfaces
            .iter()
            .copied()
            .filter(|&i| scene.compatibility(i, swim) > 0.9)
            .collect();
        assert!(swimmable.len() > 50, "{} swimmable leaves", swimmable.len());
        for &i in &swimmable {
            assert!(on_lake(i), "swim at {} off the lake", o.leaf_center(i));
        }
        let lake: Vec<LeafId> = surfaces
            .iter()
            .copied()
            .filter(|&i| within(i, layout.lake_radius - margin))
            .collect();
        let swim_on_lake = lake
            .iter()
            .filter(|&&i| scene.compatibility(i, swim) > 0.9)
            .count();
        assert!(
            swim_on_lake * 10 >= lake.len() * 8,
            "{swim_on_lake} of {}",
            lake.len()
        );
        // Sleep: the best places are under a canopy, within a crown of a trunk.
        let best_sleep: Vec<LeafId> = surfaces
            .iter()
            .copied()
            .filter(|&i| scene.compatibility(i, sleep) > 0.9)
            .collect();
        assert!(
            best_sleep.len() > 20,
            "{} sleeping places",
            best_sleep.len()
        );
        for &i in &best_sleep {
            let c = o.leaf_center(i);
            let near = layout
                .trees
                .iter()
                .map(|t| Vec2::new(t.x - c.x, t.z - c.z).length())
                .fold(f32::INFINITY, f32::min);
            // Crowns reach 4 m from the trunk; solid voxels hold them up to a voxel further.
            let reach = 4.0 + std::f32::consts::SQRT_2 * o.min_voxel();
            assert!(
                near < reach,
                "sleep 0.95 at {c}, {near} m from the nearest tree"
            );
        }
        assert!(
            best_sleep
                .iter()
                .all(|&i| !within(i, layout.lake_radius - margin))
        );
    }
}
