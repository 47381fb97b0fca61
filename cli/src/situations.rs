//! Where people stand: the sampler of user poses shared by `eval` (anywhere on a scene) and the
//! demo (near each scenario's intended location), so both meet the planner the same way.

use dragonpath::plan::pose::EYE_HEIGHT;
use dragonpath::plan::{Prepared, UserPose};
use dragonpath::scene::{LeafId, Scene};
use glam::Vec3;
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use std::ops::Range;

/// Labels people stand on.
const WALKABLE: [&str; 3] = ["ground", "grass", "road"];
/// Nothing solid this close to a standing user, metres.
const CLEAR_RADIUS: f32 = 4.0;
/// How far the view the user faces is open, metres.
pub const OPEN_VIEW: f32 = 30.0;

/// A user standing on walkable open ground anywhere on the scene, facing a view open for
/// [`OPEN_VIEW`] metres in any direction.
pub fn stand(scene: &Scene, prep: &Prepared, rng: &mut ChaCha8Rng) -> Option<UserPose> {
    stand_among(scene, &prep.surface, 0.0..360.0, rng)
}

/// A user standing on one of `leaves` (surface leaves; those not walkable are skipped) with
/// nothing solid within [`CLEAR_RADIUS`] at knee and eye height, facing (pitch 0) a yaw drawn
/// from `yaws` (degrees, 0 = −Z, 90 = −X) along which the view is open for [`OPEN_VIEW`]
/// metres at the centre and 15° to either side. `None` after 2000 tries.
pub fn stand_among(
    scene: &Scene,
    leaves: &[LeafId],
    yaws: Range<f32>,
    rng: &mut ChaCha8Rng,
) -> Option<UserPose> {
    if leaves.is_empty() {
        return None;
    }
    let o = scene.octree();
    let walkable: Vec<u8> = WALKABLE
        .iter()
        .filter_map(|n| scene.labels().id(n))
        .collect();
    for _ in 0..2000 {
        let l = leaves[rng.random_range(0..leaves.len())];
        if !o.leaf_label(l).is_some_and(|x| walkable.contains(&x)) {
            continue;
        }
        let (lo, hi) = o.leaf_bounds(l);
        // A random spot on the leaf's floor, not only its centre.
        let (x, z) = (
            rng.random_range(lo.x..hi.x.max(lo.x + 1e-3)),
            rng.random_range(lo.z..hi.z.max(lo.z + 1e-3)),
        );
        // The ground itself, not the leaf's floor: it lies in the solid leaf below.
        let top = Vec3::new(x, lo.y + 0.01, z);
        let Some(t) = scene.ray_hit_exact(top, Vec3::NEG_Y, 2.0 * o.min_voxel()) else {
            continue;
        };
        let ground = top.y - t;
        let eye = Vec3::new(x, ground + EYE_HEIGHT, z);
        if !o.locate(eye).is_some_and(|e| o.is_flyable(e)) {
            continue;
        }
        let knee = Vec3::new(x, ground + 0.5, z);
        let clear = (0..16).all(|k| {
            let a = k as f32 * std::f32::consts::TAU / 16.0;
            let d = Vec3::new(a.cos(), 0.0, a.sin()) * CLEAR_RADIUS;
            !scene.segment_occluded_exact(eye, eye + d)
                && !scene.segment_occluded_exact(knee, knee + d)
        });
        if !clear {
            continue;
        }
        for _ in 0..8 {
            let yaw: f32 = rng.random_range(yaws.clone());
            let pose = UserPose::looking(eye, yaw, 0.0);
            let open = [-15.0f32, 0.0, 15.0].iter().all(|&dy| {
                let p = UserPose::looking(eye, yaw + dy, 0.0);
                let end = eye + p.forward() * OPEN_VIEW;
                o.locate(end).is_some() && !scene.segment_occluded_exact(eye, end)
            });
            if open {
                return Some(pose);
            }
        }
    }
    None
}
