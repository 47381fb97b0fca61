//! Build-time half: voxelize labelled triangles into a [`Scene`], importers, procedural scenes,
//! virtual objects and the semantic compatibility prior.

// Feature `live` (what a headset needs to voxelize its own spatial map): the voxelizer, the
// octree building and the prior. Feature `bake` adds the importers and the offline tools.
#[cfg(feature = "bake")]
pub mod head;
#[cfg(feature = "bake")]
pub mod import;
#[cfg(feature = "onnx")]
pub mod predict;
pub mod prior;
#[cfg(feature = "bake")]
pub mod procedural;
#[cfg(feature = "bake")]
pub mod render;
#[cfg(feature = "bake")]
pub mod sampling;
pub mod soup;
#[cfg(feature = "bake")]
pub mod virtual_objects;
pub mod voxelize;

mod error;
pub(crate) mod leaves;
pub use error::BakeError;
pub use soup::TriangleSoup;

use crate::scene::labels::{DEFAULT_ACTIONS, MAX_ACTIONS, check_name};
use crate::scene::morton::{self, MAX_DEPTH};
use crate::scene::octree::Octree;
use crate::scene::{LabelId, Scene, SceneMesh};
use glam::Vec3;
use leaves::{LeafLimits, build_adjacency, emit_leaves, mark_clear, mark_open, mark_surfaces};
use rayon::prelude::*;
use voxelize::Grid;

/// Parameters of a bake.
#[derive(Clone, Debug, PartialEq)]
pub struct BakeParams {
    /// Region to voxelize as (min, max) corners in metres; `None` fits the geometry.
    /// The root is the smallest power-of-two cube of `min_voxel` cells holding it.
    pub bounds: Option<(Vec3, Vec3)>,
    /// Edge of the finest voxel, metres (> 0).
    pub min_voxel: f32,
    /// Largest edge a free leaf may have, metres (≥ `min_voxel`): bigger empty nodes split,
    /// so visibility and distance stay resolved in open sky.
    pub max_leaf: f32,
    /// Creature clearance radius, metres (≥ 0): free leaves whose centre is closer than this
    /// to a solid leaf are not flyable.
    pub clearance: f32,
    /// Height above the highest geometry, metres (≥ 0), up to which `max_leaf` applies;
    /// higher sky is left in leaves as big as the octree allows (nobody watches a dragon
    /// a kilometre up, and a cubic root over a wide flat extract is mostly such sky).
    pub ceiling: f32,
    /// Action names to carry compatibility for.
    pub actions: Vec<String>,
}

impl Default for BakeParams {
    fn default() -> Self {
        BakeParams {
            bounds: None,
            min_voxel: 2.0,
            max_leaf: 32.0,
            clearance: 1.0,
            ceiling: 100.0,
            actions: DEFAULT_ACTIONS.iter().map(|s| s.to_string()).collect(),
        }
    }
}

impl BakeParams {
    /// Checks every field; errors name the field and the bad value.
    pub fn validate(&self) -> Result<(), BakeError> {
        let bad = |s: String| Err(BakeError::Invalid(s));
        if !(self.min_voxel.is_finite() && self.min_voxel > 0.0) {
            return bad(format!(
                "min_voxel must be a positive number of metres, got {}",
                self.min_voxel
            ));
        }
        if !(self.max_leaf.is_finite() && self.max_leaf >= self.min_voxel) {
            return bad(format!(
                "max_leaf must be ≥ min_voxel ({}), got {}",
                self.min_voxel, self.max_leaf
            ));
        }
        if !(self.ceiling.is_finite() && self.ceiling >= 0.0) {
            return bad(format!("ceiling must be ≥ 0 metres, got {}", self.ceiling));
        }
        if !(self.clearance.is_finite() && self.clearance >= 0.0) {
            return bad(format!(
                "clearance must be ≥ 0 metres, got {}",
                self.clearance
            ));
        }
        if let Some((lo, hi)) = self.bounds
            && !(lo.is_finite() && hi.is_finite() && hi.cmpgt(lo).all())
        {
            return bad(format!(
                "bounds must be finite with min < max, got {lo} .. {hi}"
            ));
        }
        if self.actions.len() > MAX_ACTIONS {
            return bad(format!(
                "{} actions, at most {MAX_ACTIONS}",
                self.actions.len()
            ));
        }
        for (i, a) in self.actions.iter().enumerate() {
            check_name(a).map_err(BakeError::Invalid)?;
            if self.actions[..i].iter().any(|b| b.eq_ignore_ascii_case(a)) {
                return bad(format!("action {a:?} listed twice"));
            }
        }
        Ok(())
    }
}

/// Progress callback: called on the calling thread with the fraction done in `[0, 1]`;
/// returning `false` cancels the bake.
pub type Progress<'a> = &'a mut dyn FnMut(f32) -> bool;

fn report(progress: &mut Option<Progress<'_>>, f: f32) -> Result<(), BakeError> {
    match progress {
        Some(p) => {
            if p(f) {
                Ok(())
            } else {
                Err(BakeError::Cancelled)
            }
        }
        None => Ok(()),
    }
}

/// Voxelizes `soup` into a scene with the semantic compatibility prior ([`prior`]).
///
/// Work runs on rayon's pool in chunks; `progress` is called between chunks on this thread.
pub fn bake(
    soup: &TriangleSoup,
    params: &BakeParams,
    progress: Option<Progress<'_>>,
) -> Result<Scene, BakeError> {
    params.validate()?;
    soup.validate()?;
    let grid = fit_grid(soup, params)?;
    let top = soup.bounds().map_or(grid.origin.y, |b| b.1.y) + params.ceiling;
    bake_on(soup, params, grid, top, progress)
}

/// The label a finest cell gets from the labels of the geometry touching it: the highest
/// priority, ties to the higher label id (so the result does not depend on the order the
/// triangles came in).
#[inline]
pub(crate) fn merge_label(prio: &[u8], a: LabelId, b: LabelId) -> LabelId {
    if (prio[b as usize], b) > (prio[a as usize], a) {
        b
    } else {
        a
    }
}

/// Fewest cells [`merge_cells`] sorts on the thread pool.
const PARALLEL_SORT_MIN: usize = 1 << 18;

/// Sorted solid cells with their merged labels ([`merge_label`]) from `(code, label)` pairs.
pub(crate) fn merge_cells(mut cells: Vec<(u64, LabelId)>, prio: &[u8]) -> (Vec<u64>, Vec<LabelId>) {
    // A live update sorts a chunk's or a node's cells on the engine's thread: the thread pool
    // is for bakes (its wake-ups cost more than a small sort and stall behind other work).
    // The merged labels do not depend on the order of equal codes.
    if cells.len() < PARALLEL_SORT_MIN {
        cells.sort_unstable_by_key(|c| c.0);
    } else {
        cells.par_sort_unstable_by_key(|c| c.0);
    }
    let mut solid: Vec<u64> = Vec::with_capacity(cells.len());
    let mut solid_label: Vec<LabelId> = Vec::with_capacity(cells.len());
    for (code, label) in cells {
        if solid.last() == Some(&code) {
            let l = solid_label.last_mut().expect("paired");
            *l = merge_label(prio, *l, label);
        } else {
            solid.push(code);
            solid_label.push(label);
        }
    }
    (solid, solid_label)
}

/// Where free space must still split for a grid: `max_leaf` as a level, and the cell row
/// above `top_y` (metres) from which sky leaves may grow as big as the octree allows.
pub(crate) fn leaf_limits(params: &BakeParams, grid: &Grid, top_y: f32) -> LeafLimits {
    LeafLimits {
        max_leaf_level: ((params.max_leaf / params.min_voxel).log2().floor() as u32)
            .min(grid.depth),
        ceiling_cell: ((top_y - grid.origin.y) / grid.cell).ceil().max(0.0) as u32,
    }
}

/// [`bake`] on a given grid, with sky leaves unlimited above `top_y` (metres): what a full bake
/// and a live world ([`crate::live`]) share.
pub(crate) fn bake_on(
    soup: &TriangleSoup,
    params: &BakeParams,
    grid: Grid,
    top_y: f32,
    mut progress: Option<Progress<'_>>,
) -> Result<Scene, BakeError> {
    report(&mut progress, 0.0)?;

    // 1. Solid cells with the highest-priority label of the triangles touching them.
    let prio: Vec<u8> = soup.label_set.priorities().to_vec();
    let mut cells: Vec<(u64, LabelId)> = Vec::new();
    const CHUNK: usize = 1 << 15;
    let n_tri = soup.triangles.len();
    for (ci, chunk) in soup.triangles.chunks(CHUNK).enumerate() {
        let base = ci * CHUNK;
        let part: Vec<(u64, LabelId)> = chunk
            .par_iter()
            .enumerate()
            .fold(Vec::new, |mut acc, (i, t)| {
                let label = soup.labels[base + i];
                let tri = t.map(|v| soup.vertices[v as usize]);
                grid.voxelize_triangle(tri, &mut |c| {
                    acc.push((morton::encode(c[0], c[1], c[2]), label))
                });
                acc
            })
            .reduce(Vec::new, |mut a, mut b| {
                a.append(&mut b);
                a
            });
        cells.extend(part);
        report(
            &mut progress,
            0.5 * ((ci + 1) * CHUNK).min(n_tri) as f32 / n_tri.max(1) as f32,
        )?;
    }
    let (solid, solid_label) = merge_cells(cells, &prio);
    report(&mut progress, 0.55)?;

    // 2. Leaves in Morton order.
    let limits = leaf_limits(params, &grid, top_y);
    let mut keys = Vec::new();
    let mut leaf_flags = Vec::new();
    let mut labels = Vec::new();
    emit_leaves(
        0,
        grid.depth,
        &limits,
        &solid,
        &solid_label,
        0,
        &mut keys,
        &mut leaf_flags,
        &mut labels,
    );
    if keys.len() > u32::MAX as usize / 2 {
        return Err(BakeError::Limit {
            what: "leaf count",
            value: keys.len() as u64,
            max: u32::MAX as u64 / 2,
        });
    }
    let mut octree = Octree {
        origin: grid.origin,
        cell: grid.cell,
        depth: grid.depth,
        keys,
        flags: leaf_flags,
        labels,
        adj_offsets: Vec::new(),
        adj: Vec::new(),
    };
    report(&mut progress, 0.6)?;

    // 3. Face adjacency.
    build_adjacency(&mut octree);
    report(&mut progress, 0.8)?;

    // 4. Surface, open-to-sky and clearance flags.
    mark_surfaces(&mut octree, &prio);
    mark_open(&mut octree);
    mark_clear(&mut octree, &solid, params.clearance);
    // The bake's octree passes the same checks as one read from a file.
    let octree = Octree::from_parts(octree.into_parts(), soup.label_set.len())
        .map_err(|e| BakeError::Invalid(format!("the bake broke an octree invariant: {e}")))?;
    report(&mut progress, 0.9)?;

    let mesh = SceneMesh {
        vertices: soup.vertices.clone(),
        triangles: soup.triangles.clone(),
        labels: soup.labels.clone(),
    };
    // Built without actions first: the prior reads the finished octree.
    let mut scene = Scene::from_parts(
        octree,
        soup.label_set.clone(),
        Vec::new(),
        Vec::new(),
        String::new(),
        mesh,
        params.clearance,
    )?;
    scene.set_geo(soup.geo);
    let values = prior::semantic_prior(&scene, &params.actions);
    scene.set_compatibility(
        params.actions.clone(),
        &values,
        prior::PRIOR_SOURCE.to_string(),
    )?;
    report(&mut progress, 1.0)?;
    Ok(scene)
}

/// Chooses the root cube: bottom just below the lowest geometry, centred in x and z.
pub(crate) fn fit_grid(soup: &TriangleSoup, params: &BakeParams) -> Result<Grid, BakeError> {
    let (lo, hi) = match params.bounds {
        Some(b) => b,
        None => {
            let (lo, hi) = soup.bounds().ok_or_else(|| {
                BakeError::Invalid("no geometry to bake and no bounds given".into())
            })?;
            // A bottom margin of 3/8 voxel keeps the usual flat ground at y = 0 off a cell
            // face (a plane on a face would mark two layers solid).
            (lo - Vec3::new(0.0, 0.375 * params.min_voxel, 0.0), hi)
        }
    };
    let ext = (hi - lo).max(Vec3::splat(params.min_voxel));
    let cells = (ext.max_element() / params.min_voxel).ceil().max(2.0);
    let depth = cells.log2().ceil() as u32;
    if depth > MAX_DEPTH {
        return Err(BakeError::Limit {
            what: "scene extent in finest voxels (per side, as a power of two)",
            value: 1u64 << depth.min(63),
            max: 1 << MAX_DEPTH,
        });
    }
    let side = params.min_voxel * (1u32 << depth) as f32;
    let origin = Vec3::new((lo.x + hi.x - side) * 0.5, lo.y, (lo.z + hi.z - side) * 0.5);
    Ok(Grid {
        origin,
        cell: params.min_voxel,
        depth,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bake::procedural::{Preset, generate};
    use crate::scene::octree::flags;
    use crate::scene::{LeafId, LeafKind};
    use parry3d::bounding_volume::Aabb;
    use parry3d::math::Pose;
    use parry3d::query::intersection_test;
    use parry3d::shape::{Cuboid, Triangle};
    use rand::{RngExt, SeedableRng};
    use std::sync::OnceLock;

    /// The small campus at 1 m voxels: terrain, lake, buildings, trees, rocks.
    fn small() -> &'static Scene {
        &crate::testutil::fixture(Preset::Small, 5, 1.0, 16.0).scene
    }

    /// Random triangles of all sizes and orientations in a 40 m cube, at 0.7 m voxels.
    fn jumble() -> &'static Scene {
        static S: OnceLock<Scene> = OnceLock::new();
        S.get_or_init(|| {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
            let mut soup = TriangleSoup::new();
            let mut p = || {
                Vec3::new(
                    rng.random_range(0.0..40.0),
                    rng.random_range(0.0..40.0),
                    rng.random_range(0.0..40.0),
                )
            };
            for k in 0..60 {
                let a = p();
                let (b, c) = if k % 3 == 0 {
                    (a + (p() - a) * 0.05, a + (p() - a) * 0.05)
                } else {
                    (p(), p())
                };
                soup.push_triangle(a, b, c, (k % 7) as u8);
            }
            bake(
                &soup,
                &BakeParams {
                    min_voxel: 0.7,
                    max_leaf: 8.0,
                    clearance: 1.0,
                    ..Default::default()
                },
                None,
            )
            .unwrap()
        })
    }

    fn scenes() -> [&'static Scene; 2] {
        [small(), jumble()]
    }

    #[test]
    fn leaves_tile_the_root_exactly() {
        for s in scenes() {
            let o = s.octree();
            let cells: u128 = (0..o.leaf_count() as LeafId)
                .map(|i| u128::from(o.leaf_cells(i).1).pow(3))
                .sum();
            assert_eq!(cells, u128::from(o.cells_per_side()).pow(3));
            let metres: f64 = (0..o.leaf_count() as LeafId)
                .map(|i| f64::from(o.leaf_size(i)).powi(3))
                .sum();
            assert!((metres - f64::from(o.root_size()).powi(3)).abs() < 1e-9 * metres);
        }
    }

    #[test]
    fn random_points_map_to_exactly_one_leaf() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        for s in scenes() {
            let o = s.octree();
            let (lo, hi) = o.root_bounds();
            for _ in 0..300 {
                let p = Vec3::new(
                    rng.random_range(lo.x..hi.x),
                    rng.random_range(lo.y..hi.y),
                    rng.random_range(lo.z..hi.z),
                );
                let holders: Vec<LeafId> = (0..o.leaf_count() as LeafId)
                    .filter(|&i| {
                        let (a, b) = o.leaf_bounds(i);
                        p.cmpge(a).all() && p.cmplt(b).all()
                    })
                    .collect();
                assert_eq!(holders.len(), 1, "point {p} in {holders:?}");
                assert_eq!(o.locate(p), Some(holders[0]));
            }
            assert_eq!(o.locate(hi + Vec3::ONE), None);
            assert_eq!(o.locate(Vec3::NAN), None);
        }
    }

    #[test]
    fn adjacency_is_symmetric_and_covers_every_shared_face() {
        for s in scenes() {
            let o = s.octree();
            let n = o.cells_per_side();
            for i in 0..o.leaf_count() as LeafId {
                let (m, sz) = o.leaf_cells(i);
                let mut covered = [0u64; 6];
                for &j in o.neighbours(i) {
                    assert!(o.neighbours(j).contains(&i), "{i} → {j} is not mirrored");
                    let (jm, js) = o.leaf_cells(j);
                    let mut face = None;
                    for a in 0..3 {
                        if jm[a] == m[a] + sz {
                            face = Some(a * 2 + 1);
                        } else if jm[a] + js == m[a] {
                            face = Some(a * 2);
                        }
                    }
                    let f = face.unwrap_or_else(|| {
                        panic!("{j} listed as neighbour of {i} but shares no face")
                    });
                    let a = f / 2;
                    let overlap: u64 = (0..3)
                        .filter(|&b| b != a)
                        .map(|b| {
                            u64::from((m[b] + sz).min(jm[b] + js).saturating_sub(m[b].max(jm[b])))
                        })
                        .product();
                    assert!(overlap > 0, "{i} and {j} touch only along an edge");
                    covered[f] += overlap;
                }
                for (f, c) in covered.iter().enumerate() {
                    let a = f / 2;
                    let on_root_face = if f % 2 == 1 {
                        m[a] + sz == n
                    } else {
                        m[a] == 0
                    };
                    let want = if on_root_face {
                        0
                    } else {
                        u64::from(sz) * u64::from(sz)
                    };
                    assert_eq!(*c, want, "leaf {i} face {f}");
                }
            }
        }
    }

    fn box_hits_mesh(s: &Scene, lo: Vec3, hi: Vec3) -> bool {
        let mesh = s.exact_mesh().unwrap();
        let aabb = Aabb::new(lo, hi);
        let cuboid = Cuboid::new((hi - lo) * 0.5);
        let pose = Pose::from_translation((lo + hi) * 0.5);
        mesh.bvh().intersect_aabb(&aabb).any(|t| {
            let v = s.mesh().triangles[t as usize].map(|k| s.mesh().vertices[k as usize]);
            let tri = Triangle::new(v[0], v[1], v[2]);
            intersection_test(&pose, &cuboid, &Pose::IDENTITY, &tri)
                .unwrap()
                .intersecting
        })
    }

    #[test]
    fn every_solid_leaf_intersects_a_triangle_and_no_free_leaf_does() {
        for s in scenes() {
            let o = s.octree();
            let eps = Vec3::splat(o.min_voxel() * 1e-3);
            for i in 0..o.leaf_count() as LeafId {
                let (lo, hi) = o.leaf_bounds(i);
                if o.is_solid(i) {
                    assert!(
                        box_hits_mesh(s, lo - eps, hi + eps),
                        "solid leaf {i} {lo}..{hi} touches no triangle"
                    );
                } else {
                    assert!(
                        !box_hits_mesh(s, lo + eps, hi - eps),
                        "free leaf {i} {lo}..{hi} holds a triangle"
                    );
                }
            }
        }
    }

    #[test]
    fn surface_leaves_rest_on_geometry_with_its_label() {
        for s in scenes() {
            let o = s.octree();
            let mut surfaces = 0;
            for i in 0..o.leaf_count() as LeafId {
                if o.leaf_kind(i) != LeafKind::Surface {
                    continue;
                }
                surfaces += 1;
                let (lo, hi) = o.leaf_bounds(i);
                let eps = Vec3::splat(o.min_voxel() * 1e-3);
                let below = Vec3::new(lo.x, lo.y - o.min_voxel(), lo.z);
                assert!(
                    box_hits_mesh(s, below - eps, Vec3::new(hi.x, lo.y, hi.z) + eps),
                    "surface leaf {i} floats"
                );
                assert!(o.leaf_label(i).is_some());
            }
            assert!(surfaces > 0);
        }
        // The lake's surface leaves say water.
        let s = small();
        let water = s.labels().id("water").unwrap();
        let wet = (0..s.octree().leaf_count() as LeafId)
            .filter(|&i| {
                s.octree().leaf_kind(i) == LeafKind::Surface
                    && s.octree().leaf_label(i) == Some(water)
            })
            .count();
        assert!(wet > 100, "{wet} water surface leaves");
    }

    #[test]
    fn flyable_leaves_keep_the_clearance_from_every_triangle() {
        use parry3d::query::PointQuery;
        for s in scenes() {
            let o = s.octree();
            let mesh = s.exact_mesh().unwrap();
            let (mut near, mut refused) = (0, 0);
            for i in 0..o.leaf_count() as LeafId {
                if o.is_solid(i) {
                    continue;
                }
                let c = o.leaf_center(i);
                let d = mesh.distance_to_local_point(c, true);
                if o.leaf_flags(i) & flags::CLEAR != 0 {
                    assert!(d >= s.clearance() - 1e-4, "leaf {i} is {d} m from geometry");
                }
                if d < s.clearance() {
                    near += 1;
                    refused += usize::from(o.leaf_flags(i) & flags::CLEAR == 0);
                }
            }
            assert_eq!(near, refused);
        }
    }

    #[test]
    fn space_under_the_terrain_and_inside_buildings_is_not_open() {
        let (soup, layout) = procedural::generate_with_layout(Preset::Small, 5);
        let s = bake(
            &soup,
            &BakeParams {
                min_voxel: 1.0,
                ..Default::default()
            },
            None,
        )
        .unwrap();
        let o = s.octree();
        let c = layout.lake_center;
        let under = o
            .locate(Vec3::new(
                c.x + 30.0,
                layout.ground_height(c.x + 30.0, c.y) - 2.5,
                c.y,
            ))
            .unwrap();
        assert_eq!(o.leaf_flags(under) & flags::OPEN, 0);
        let (bl, bh) = layout.buildings[0];
        let inside = o.locate((bl + bh) * 0.5).unwrap();
        assert!(!o.is_solid(inside));
        assert_eq!(o.leaf_flags(inside) & flags::OPEN, 0);
        let sky = o.locate(Vec3::new(0.0, 60.0, 0.0)).unwrap();
        assert!(o.is_flyable(sky));
    }

    #[test]
    fn bake_rejects_bad_parameters_with_the_field_named() {
        let soup = generate(Preset::Small, 1);
        for (p, field) in [
            (
                BakeParams {
                    min_voxel: f32::NAN,
                    ..Default::default()
                },
                "min_voxel",
            ),
            (
                BakeParams {
                    min_voxel: -1.0,
                    ..Default::default()
                },
                "min_voxel",
            ),
            (
                BakeParams {
                    max_leaf: 0.5,
                    ..Default::default()
                },
                "max_leaf",
            ),
            (
                BakeParams {
                    clearance: -0.1,
                    ..Default::default()
                },
                "clearance",
            ),
            (
                BakeParams {
                    min_voxel: 1e-6,
                    ..Default::default()
                },
                "extent",
            ),
        ] {
            let e = bake(&soup, &p, None).unwrap_err().to_string();
            assert!(e.contains(field), "{e}");
        }
        assert!(bake(&TriangleSoup::new(), &BakeParams::default(), None).is_err());
    }

    #[test]
    fn bake_is_deterministic_and_cancellable() {
        let soup = generate(Preset::Small, 2);
        let a = bake(&soup, &BakeParams::default(), None).unwrap();
        let b = bake(&soup, &BakeParams::default(), None).unwrap();
        assert!(a == b);
        let mut calls = 0;
        let mut cancel = |_f: f32| {
            calls += 1;
            calls < 2
        };
        assert!(matches!(
            bake(&soup, &BakeParams::default(), Some(&mut cancel)),
            Err(BakeError::Cancelled)
        ));
    }
}
