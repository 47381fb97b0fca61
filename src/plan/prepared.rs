//! Per-scene data the planner reuses across plans: candidate places and triangle tiles for
//! fast depth-map rendering. Build once per scene (milliseconds), share across plans.

use crate::scene::octree::flags;
use crate::scene::{LeafId, Scene};
use glam::Vec3;
use std::collections::HashMap;

/// Side of the candidate buckets, metres.
pub const BUCKET: f32 = 8.0;
/// Side of the triangle tiles, metres.
const TILE: f32 = 32.0;
/// Consecutive candidates per [`Reach`] box.
const CHUNK: usize = 64;

/// Bounds of each run of [`CHUNK`] consecutive entries of a candidate list, so the
/// candidates within a distance are found without reading the whole list. Lists are in leaf
/// order (Morton order), so a run lies close together and its box is small.
#[derive(Clone, Debug, Default)]
pub struct Reach {
    boxes: Vec<(Vec3, Vec3)>,
}

impl Reach {
    fn new(centers: &[Vec3]) -> Self {
        let boxes = centers
            .chunks(CHUNK)
            .map(|c| {
                c.iter().fold(
                    (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
                    |(lo, hi), &p| (lo.min(p), hi.max(p)),
                )
            })
            .collect();
        Reach { boxes }
    }

    /// The entries of `list` (with `centers`, the lists this was built from) whose centre
    /// is within `r` metres of `p`, in list order: the same as filtering the whole list.
    pub fn within<'l>(
        &'l self,
        list: &'l [LeafId],
        centers: &'l [Vec3],
        p: Vec3,
        r: f32,
    ) -> impl Iterator<Item = (LeafId, Vec3)> + 'l {
        let r2 = r * r;
        self.boxes
            .iter()
            .enumerate()
            // The box's nearest point to `p`: a run wholly beyond `r` is skipped.
            .filter(move |(_, (lo, hi))| p.clamp(*lo, *hi).distance_squared(p) <= r2)
            .flat_map(move |(k, _)| {
                let run = k * CHUNK..((k + 1) * CHUNK).min(list.len());
                list[run.clone()]
                    .iter()
                    .copied()
                    .zip(centers[run].iter().copied())
            })
            .filter(move |(_, c)| c.distance_squared(p) <= r2)
    }
}

/// Triangles whose centroids fall in one x/z tile, with their bounds.
#[derive(Clone, Debug)]
pub struct Tile {
    /// Bounds of the tile's triangles, metres.
    pub lo: Vec3,
    /// Bounds of the tile's triangles, metres.
    pub hi: Vec3,
    /// Range into [`Prepared::tile_triangles`].
    pub range: std::ops::Range<u32>,
}

/// Reusable per-scene planner data.
#[derive(Clone, Debug)]
pub struct Prepared {
    /// Surface leaves the creature can land on ([`is_landing`]): where surface actions happen.
    pub surface: Vec<LeafId>,
    /// Centres of `surface`, metres.
    pub surface_centers: Vec<Vec3>,
    /// Centres of `air`, metres.
    pub air_centers: Vec<Vec3>,
    /// Boxes over runs of `surface`.
    pub surface_reach: Reach,
    /// Boxes over runs of `air`.
    pub air_reach: Reach,
    /// All flyable leaves: where mid-air actions may happen.
    pub air: Vec<LeafId>,
    /// `surface` bucketed by x/z.
    pub surface_grid: HashMap<(i32, i32), Vec<LeafId>>,
    /// `air` bucketed by x/z.
    pub air_grid: HashMap<(i32, i32), Vec<LeafId>>,
    /// Centre of every leaf, metres (decoding Morton codes in the search's inner loop costs
    /// more than these 12 bytes per leaf).
    pub centers: Vec<Vec3>,
    /// Triangle tiles.
    pub tiles: Vec<Tile>,
    /// Triangle indices ordered by tile.
    pub tile_triangles: Vec<u32>,
}

/// `true` if the creature can land on surface leaf `l`: it is open to the sky and either
/// clear of geometry itself or right under a flyable leaf (a surface leaf thinner than the
/// clearance radius is still a place to sit if the creature can hover down onto it).
pub fn is_landing(scene: &Scene, l: LeafId) -> bool {
    let o = scene.octree();
    let f = o.leaf_flags(l);
    if f & (flags::SOLID | flags::SURFACE | flags::OPEN) != flags::SURFACE | flags::OPEN {
        return false;
    }
    if o.is_flyable(l) {
        return true;
    }
    let (lo, hi) = o.leaf_bounds(l);
    let above = Vec3::new(
        (lo.x + hi.x) * 0.5,
        hi.y + 0.5 * o.min_voxel(),
        (lo.z + hi.z) * 0.5,
    );
    o.locate(above).is_some_and(|a| o.is_flyable(a))
}

/// Bucket key of a position.
#[inline]
pub fn bucket(p: Vec3) -> (i32, i32) {
    ((p.x / BUCKET).floor() as i32, (p.z / BUCKET).floor() as i32)
}

impl Prepared {
    /// Scans the scene once.
    pub fn new(scene: &Scene) -> Prepared {
        let o = scene.octree();
        let all_centers: Vec<Vec3> = (0..o.leaf_count() as LeafId)
            .map(|l| o.leaf_center(l))
            .collect();
        let air: Vec<LeafId> = (0..o.leaf_count() as LeafId)
            .filter(|&l| o.is_flyable(l))
            .collect();
        let surface: Vec<LeafId> = (0..o.leaf_count() as LeafId)
            .filter(|&l| is_landing(scene, l))
            .collect();
        let grid = |v: &[LeafId]| {
            let mut g: HashMap<(i32, i32), Vec<LeafId>> = HashMap::new();
            for &l in v {
                g.entry(bucket(o.leaf_center(l))).or_default().push(l);
            }
            g
        };
        let mut by_tile: HashMap<(i32, i32), Vec<u32>> = HashMap::new();
        scene.mesh.for_each_triangle(|i, t| {
            let c = (t[0] + t[1] + t[2]) / 3.0;
            by_tile
                .entry(((c.x / TILE).floor() as i32, (c.z / TILE).floor() as i32))
                .or_default()
                .push(i as u32);
        });
        let mut keys: Vec<(i32, i32)> = by_tile.keys().copied().collect();
        keys.sort_unstable();
        let mut tiles = Vec::with_capacity(keys.len());
        let mut tile_triangles = Vec::with_capacity(scene.triangle_count());
        let mut piece = 0;
        for k in keys {
            let start = tile_triangles.len() as u32;
            let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
            for &t in &by_tile[&k] {
                for v in scene.mesh.triangle(t as usize, &mut piece) {
                    lo = lo.min(v);
                    hi = hi.max(v);
                }
                tile_triangles.push(t);
            }
            tiles.push(Tile {
                lo,
                hi,
                range: start..tile_triangles.len() as u32,
            });
        }
        let centers =
            |v: &[LeafId]| -> Vec<Vec3> { v.iter().map(|&l| all_centers[l as usize]).collect() };
        let (surface_centers, air_centers) = (centers(&surface), centers(&air));
        Prepared {
            surface_grid: grid(&surface),
            air_grid: grid(&air),
            surface_reach: Reach::new(&surface_centers),
            air_reach: Reach::new(&air_centers),
            surface_centers,
            air_centers,
            surface,
            air,
            centers: all_centers,
            tiles,
            tile_triangles,
        }
    }
}

#[cfg(all(test, feature = "bake"))]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// [`Reach::within`] is the whole list filtered by distance, in the same order (the
    /// annealer's random draws index into it): 3 small campuses × both lists × 60 random
    /// points in and around the scene at radii from 0 to past the scene's size.
    #[test]
    fn reach_within_is_the_list_filtered_by_distance_in_list_order() {
        let mut nonempty = 0;
        for seed in 1..=3u64 {
            let fx = crate::testutil::small(seed);
            let prep = Prepared::new(&fx.scene);
            let (lo, hi) = fx.scene.octree().root_bounds();
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            for (list, centers, reach) in [
                (&prep.surface, &prep.surface_centers, &prep.surface_reach),
                (&prep.air, &prep.air_centers, &prep.air_reach),
            ] {
                for _ in 0..60 {
                    let p = Vec3::new(
                        rng.random_range(lo.x - 20.0..hi.x + 20.0),
                        rng.random_range(lo.y..hi.y),
                        rng.random_range(lo.z - 20.0..hi.z + 20.0),
                    );
                    let r = rng.random_range(0.0..(hi - lo).length());
                    let want: Vec<(LeafId, Vec3)> = list
                        .iter()
                        .zip(centers)
                        .filter(|(_, c)| c.distance_squared(p) <= r * r)
                        .map(|(&l, &c)| (l, c))
                        .collect();
                    let got: Vec<(LeafId, Vec3)> = reach.within(list, centers, p, r).collect();
                    assert_eq!(got, want, "seed {seed}: {p} within {r} m");
                    nonempty += usize::from(!want.is_empty() && want.len() < list.len());
                }
            }
        }
        // Most queries take part of a list, not none or all of it.
        assert!(
            nonempty >= 200,
            "{nonempty} of 360 queries took part of a list"
        );
    }
}
