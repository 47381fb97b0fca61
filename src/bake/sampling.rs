//! Sampled locations for the location-compatibility predictor (paper section 4, fig. 5): each
//! open surface leaf gets several locations on its geometry — more in larger leaves, never the
//! leaf centre — and a camera that looks at each, as a person photographing the place would.

use crate::bake::BakeError;
use crate::scene::Scene;
use crate::scene::octree::{LeafId, flags};
use glam::Vec3;

/// Vertical field of view of a location camera, degrees.
pub const CAMERA_FOV_Y_DEG: f32 = 60.0;
/// Horizontal distance from a location camera to the location it looks at, metres.
pub const CAMERA_DISTANCE: f32 = 4.0;
/// Height of a location camera above the location, metres (standing eye height).
pub const CAMERA_HEIGHT: f32 = 1.6;
/// Most locations per finest-voxel footprint ([`sample_locations`]'s `per_voxel`).
pub const MAX_PER_VOXEL: u32 = 64;
/// Most locations one call may produce: bounds the memory a large `per_voxel` can ask for.
pub const MAX_SAMPLES: usize = 1 << 24;

/// A location inside a surface leaf and the camera that photographs it. Scene frame, metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocationSample {
    /// The surface leaf the location lies in.
    pub leaf: LeafId,
    /// The location on the geometry.
    pub point: Vec3,
    /// Camera position.
    pub eye: Vec3,
    /// Unit view direction, from `eye` towards `point`.
    pub forward: Vec3,
}

/// Radical inverse of `i` in `base`: the Halton sequence's coordinate, in `[0, 1)`.
fn radical_inverse(mut i: u32, base: u32) -> f32 {
    let (mut f, mut r) = (1.0f32, 0.0f32);
    while i > 0 {
        f /= base as f32;
        r += f * (i % base) as f32;
        i /= base;
    }
    r
}

/// Footprints counted at most per leaf: a roof leaf of 16 × 16 voxels is one place, and its
/// mean settles long before 256 × `per_voxel` images.
pub const MAX_FOOTPRINTS_PER_LEAF: usize = 16;

/// Locations per open surface leaf: `per_voxel` per finest-voxel footprint, so a leaf of edge
/// `k` voxels gets `per_voxel · min(k², MAX_FOOTPRINTS_PER_LEAF)`.
fn count_for(scene: &Scene, id: LeafId, per_voxel: u32) -> usize {
    let k = 1usize << scene.octree().leaf_level(id);
    per_voxel as usize * (k * k).min(MAX_FOOTPRINTS_PER_LEAF)
}

/// `true` for the leaves that get locations: free, resting on geometry and open to the sky.
pub fn is_sampled(scene: &Scene, id: LeafId) -> bool {
    scene.octree().leaf_flags(id) & (flags::SURFACE | flags::OPEN) == flags::SURFACE | flags::OPEN
}

/// Number of locations [`sample_locations`] would produce, without producing them.
pub fn sample_count(scene: &Scene, per_voxel: u32) -> usize {
    (0..scene.octree().leaf_count() as LeafId)
        .filter(|&i| is_sampled(scene, i))
        .map(|i| count_for(scene, i, per_voxel))
        .sum()
}

/// Sampled locations of every open surface leaf, in leaf order (deterministic).
///
/// Within a leaf the footprint positions follow the Halton (2, 3) sequence from index 1, so
/// they spread evenly, differ between locations and are never the centre (no Halton point is
/// `(½, ½)`). Each location sits on the geometry under it (exact ray down), and its camera
/// stands [`CAMERA_DISTANCE`] away and [`CAMERA_HEIGHT`] up at a heading that turns by the
/// golden angle from location to location, pulled in where geometry is in the way.
///
/// # Errors
/// `per_voxel` outside `1..=`[`MAX_PER_VOXEL`], or more than [`MAX_SAMPLES`] locations.
pub fn sample_locations(scene: &Scene, per_voxel: u32) -> Result<Vec<LocationSample>, BakeError> {
    if !(1..=MAX_PER_VOXEL).contains(&per_voxel) {
        return Err(BakeError::Invalid(format!(
            "images per voxel must be 1..={MAX_PER_VOXEL}, got {per_voxel}"
        )));
    }
    let total = sample_count(scene, per_voxel);
    if total > MAX_SAMPLES {
        return Err(BakeError::Limit {
            what: "sampled locations",
            value: total as u64,
            max: MAX_SAMPLES as u64,
        });
    }
    let o = scene.octree();
    let golden = std::f32::consts::PI * (3.0 - 5f32.sqrt());
    let mut out = Vec::with_capacity(total);
    for id in 0..o.leaf_count() as LeafId {
        if !is_sampled(scene, id) {
            continue;
        }
        let (min, max) = o.leaf_bounds(id);
        let size = max.x - min.x;
        for s in 0..count_for(scene, id, per_voxel) as u32 {
            let (u, v) = (radical_inverse(s + 1, 2), radical_inverse(s + 1, 3));
            let top = Vec3::new(min.x + u * size, max.y, min.z + v * size);
            // The geometry under a surface leaf is in the solid cell below it.
            let reach = size + 1.5 * o.min_voxel();
            let y = scene
                .ray_hit_exact(top, Vec3::NEG_Y, reach)
                .map_or(min.y, |t| top.y - t);
            let point = Vec3::new(top.x, y, top.z);
            let eye = camera_for(scene, point, golden * out.len() as f32);
            out.push(LocationSample {
                leaf: id,
                point,
                eye,
                forward: (point - eye).normalize_or(Vec3::NEG_Y),
            });
        }
    }
    Ok(out)
}

/// The camera position for `point`: [`CAMERA_DISTANCE`] back and [`CAMERA_HEIGHT`] up at
/// `heading` (radians about +Y), or at the next of eight headings if geometry is in the way;
/// failing all, the freest of them pulled in short of the geometry, or straight above.
/// The camera never looks at the location from inside a wall, a roof or a tree.
fn camera_for(scene: &Scene, point: Vec3, heading: f32) -> Vec3 {
    let start = point + Vec3::Y * 0.05;
    let mut best = (0.0f32, Vec3::Y);
    for k in 0..8 {
        let a = heading + k as f32 * std::f32::consts::FRAC_PI_4;
        let want =
            point - Vec3::new(a.cos(), 0.0, a.sin()) * CAMERA_DISTANCE + Vec3::Y * CAMERA_HEIGHT;
        let d = want - start;
        let (len, dir) = (d.length(), d.normalize());
        match scene.ray_hit_exact(start, dir, len) {
            None => return want,
            Some(t) if t > best.0 => best = (t, dir),
            Some(_) => {}
        }
    }
    if best.0 >= 1.0 {
        return start + best.1 * (best.0 - 0.25);
    }
    let up = scene
        .ray_hit_exact(start, Vec3::Y, CAMERA_HEIGHT + 0.25)
        .map_or(CAMERA_HEIGHT, |t| (t - 0.25).max(0.05 * t));
    start + Vec3::Y * up
}

/// Paper eq. 3: each sampled leaf's compatibility is the mean over its locations,
/// `Z_a(v) = (1/|α|) Σ_{I∈α} Z_a(I)`. `values` holds `|A|` values per location, in the order of
/// `leaf_of`; leaves without locations get 0. Returns `leaves × |A|` values, leaf-major.
///
/// # Errors
/// Sizes that disagree, a leaf index out of range, or a value outside `[0, 1]`.
pub fn average_per_leaf(
    leaves: usize,
    actions: usize,
    leaf_of: &[LeafId],
    values: &[f32],
) -> Result<Vec<f32>, BakeError> {
    if values.len() != leaf_of.len() * actions {
        return Err(BakeError::Invalid(format!(
            "{} values for {} locations × {actions} actions",
            values.len(),
            leaf_of.len()
        )));
    }
    let mut sum = vec![0.0f64; leaves * actions];
    let mut count = vec![0u32; leaves];
    for (k, &leaf) in leaf_of.iter().enumerate() {
        let l = leaf as usize;
        if l >= leaves {
            return Err(BakeError::Invalid(format!(
                "location {k} is in leaf {leaf}, the scene has {leaves}"
            )));
        }
        let row = &values[k * actions..(k + 1) * actions];
        if let Some(v) = row.iter().find(|v| !(0.0..=1.0).contains(*v)) {
            return Err(BakeError::Invalid(format!(
                "location {k}: compatibility {v} outside [0, 1]"
            )));
        }
        count[l] += 1;
        for (s, v) in sum[l * actions..(l + 1) * actions].iter_mut().zip(row) {
            *s += f64::from(*v);
        }
    }
    Ok(sum
        .chunks(actions.max(1))
        .zip(&count)
        .flat_map(|(s, &c)| {
            s.iter().map(move |v| {
                if c == 0 {
                    0.0
                } else {
                    (v / f64::from(c)) as f32
                }
            })
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small() -> &'static Scene {
        &crate::testutil::small(1).scene
    }

    #[test]
    fn eq3_is_the_mean_of_each_leafs_locations_on_a_hand_made_case() {
        // Leaf 0: two locations; leaf 1: none; leaf 2: three. Two actions.
        let leaf_of = [2, 0, 2, 0, 2];
        let values = [
            0.3, 0.0, // leaf 2
            1.0, 0.5, // leaf 0
            0.6, 0.25, // leaf 2
            0.0, 0.25, // leaf 0
            0.9, 1.0, // leaf 2
        ];
        let z = average_per_leaf(3, 2, &leaf_of, &values).unwrap();
        let want = [0.5, 0.375, 0.0, 0.0, 0.6, 1.25 / 3.0];
        for (a, b) in z.iter().zip(want) {
            assert!((a - b).abs() < 1e-7, "{z:?} vs {want:?}");
        }
    }

    #[test]
    fn eq3_rejects_bad_sizes_leaves_and_values() {
        assert!(average_per_leaf(3, 2, &[0], &[0.1]).is_err());
        assert!(average_per_leaf(3, 1, &[3], &[0.1]).is_err());
        assert!(average_per_leaf(3, 1, &[0], &[1.5]).is_err());
        assert!(average_per_leaf(3, 1, &[0], &[f32::NAN]).is_err());
    }

    #[test]
    fn locations_lie_in_their_leaf_on_geometry_never_at_the_centre() {
        let scene = small();
        let o = scene.octree();
        let s = sample_locations(scene, 2).unwrap();
        assert_eq!(s.len(), sample_count(scene, 2));
        let surfaces = (0..o.leaf_count() as LeafId)
            .filter(|&i| is_sampled(scene, i))
            .count();
        assert!(s.len() >= 2 * surfaces);
        for l in &s {
            let (min, max) = o.leaf_bounds(l.leaf);
            let c = o.leaf_center(l.leaf);
            assert!(
                l.point.x > min.x && l.point.x < max.x && l.point.z > min.z && l.point.z < max.z
            );
            assert!(
                (l.point.x - c.x).abs() + (l.point.z - c.z).abs() > 1e-3,
                "a location at the centre of leaf {}",
                l.leaf
            );
            // On the geometry: within the leaf's height plus the solid cell below.
            assert!(l.point.y <= max.y && l.point.y >= min.y - 1.5 * o.min_voxel());
            assert!((l.forward.length() - 1.0).abs() < 1e-4);
            // The camera sees its location.
            assert!(
                !scene.segment_occluded_exact(l.eye, l.point + Vec3::Y * 0.05),
                "{l:?}"
            );
        }
        // Within a leaf, locations differ.
        for w in s.windows(2) {
            if w[0].leaf == w[1].leaf {
                assert_ne!(w[0].point, w[1].point);
            }
        }
    }

    #[test]
    fn larger_leaves_get_more_locations() {
        let scene = small();
        let o = scene.octree();
        let s = sample_locations(scene, 1).unwrap();
        let mut per_leaf = std::collections::HashMap::new();
        for l in &s {
            *per_leaf.entry(l.leaf).or_insert(0usize) += 1;
        }
        assert!(
            per_leaf.values().any(|&n| n > 1),
            "no large surface leaf in the scene"
        );
        for (&leaf, &n) in &per_leaf {
            let k = 1usize << o.leaf_level(leaf);
            assert_eq!(n, (k * k).min(MAX_FOOTPRINTS_PER_LEAF));
        }
    }

    #[test]
    fn per_voxel_out_of_range_is_an_error() {
        let scene = small();
        assert!(sample_locations(scene, 0).is_err());
        assert!(sample_locations(scene, MAX_PER_VOXEL + 1).is_err());
    }
}
