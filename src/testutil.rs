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
