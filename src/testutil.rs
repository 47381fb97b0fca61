//! Shared test fixtures: procedural scenes baked once per test binary and shared by every
//! module's tests (instead of one `OnceLock` per module baking its own copy).

use crate::bake::procedural::{Layout, Preset, generate_with_layout};
use crate::bake::{BakeParams, bake};
use crate::scene::Scene;
use parking_lot::Mutex;

/// A baked procedural scene and the layout it was generated from.
pub(crate) struct Fixture {
    /// The baked scene.
    pub scene: Scene,
    /// Where the generator put terrain, lake, buildings and trees.
    pub layout: Layout,
}

type Key = (Preset, u64, u32, u32);

/// The `preset` scene of `seed` baked at `min_voxel` / `max_leaf` metres (other parameters the
/// defaults), baked on first use and kept for the rest of the test run.
pub(crate) fn fixture(
    preset: Preset,
    seed: u64,
    min_voxel: f32,
    max_leaf: f32,
) -> &'static Fixture {
    static CACHE: Mutex<Vec<(Key, &'static Fixture)>> = Mutex::new(Vec::new());
    let key = (preset, seed, min_voxel.to_bits(), max_leaf.to_bits());
    // Held while baking, so two tests asking for one fixture bake it once.
    let mut cache = CACHE.lock();
    if let Some((_, f)) = cache.iter().find(|(k, _)| *k == key) {
        return f;
    }
    let (soup, layout) = generate_with_layout(preset, seed);
    let params = BakeParams {
        min_voxel,
        max_leaf,
        ..Default::default()
    };
    let scene = bake(&soup, &params, None).expect("fixture bakes");
    let f: &'static Fixture = Box::leak(Box::new(Fixture { scene, layout }));
    cache.push((key, f));
    f
}

/// The small campus of `seed` at the default bake parameters (2 m voxels).
pub(crate) fn small(seed: u64) -> &'static Fixture {
    let d = BakeParams::default();
    fixture(Preset::Small, seed, d.min_voxel, d.max_leaf)
}

impl Fixture {
    /// `n` users standing on the layout's ground within `spread` × its size of the centre
    /// (x and z each in ±`spread · size`), eyes at [`EYE_HEIGHT`](crate::plan::pose::EYE_HEIGHT),
    /// each looking level at a random yaw; drawn from `rng`, so a test's later draws continue
    /// the same stream.
    pub(crate) fn standing_poses(
        &self,
        rng: &mut rand_chacha::ChaCha8Rng,
        n: usize,
        spread: f32,
    ) -> Vec<crate::plan::UserPose> {
        use rand::RngExt;
        let half = self.layout.size * spread;
        let mut poses = Vec::with_capacity(n);
        while poses.len() < n {
            let (x, z) = (rng.random_range(-half..half), rng.random_range(-half..half));
            if let Some(eye) =
                self.layout
                    .standing_eye(&self.scene, x, z, crate::plan::pose::EYE_HEIGHT)
            {
                poses.push(crate::plan::UserPose::looking(
                    eye,
                    rng.random_range(0.0..360.0),
                    0.0,
                ));
            }
        }
        poses
    }
}
