//! # DragonPath
//!
//! User-centred flight paths for a virtual flying creature in outdoor AR, after the paper
//! "Dragon's Path". The user's surroundings become an adaptive voxel octree ([`scene`]);
//! places get a compatibility per story action; the planner ([`plan`]) picks where each action
//! happens and a visible, near and smooth path between them.
//!
//! This crate is the plugin an engine links (`cdylib`, `staticlib`, `rlib`); the `dragonpath`
//! command-line tool is the workspace member `cli/`. It is split as Recast/Detour are (see
//! `docs/ARCHITECTURE.md`):
//!
//! * [`scene`] — run-time scene data: the octree, labels, per-leaf compatibility, occlusion
//!   queries and the `.dpscene` file format. Everything a headset needs to *play* a baked scene.
//! * [`plan`] — the planner: pure functions of (scene, user pose, story, parameters).
//! * [`runtime`] — the replan service: a worker thread per planner, non-blocking polls.
//! * [`ffi`] — the C ABI (`include/dragonpath.h` is generated from it).
//! * [`bake`] (cargo feature `bake`, on by default) — build-time: voxelizing labelled triangles,
//!   importers (OBJ, glTF, OpenStreetMap), procedural scenes, virtual objects, the prior and,
//!   with feature `onnx`, the learned predictor.
//!
//! Without default features only the run half is built (no importer, no ONNX Runtime, no serde).
//!
//! Units are metres. The frame is right-handed with +Y up (glTF's); Unity callers negate z.
//!
//! ```
//! use dragonpath::bake::{procedural::{Preset, generate}, BakeParams, bake};
//! let soup = generate(Preset::Small, 7);
//! let scene = bake(&soup, &BakeParams::default(), None).unwrap();
//! // Leaves tile the root cube exactly.
//! let root = scene.octree().root_size();
//! let sum: f64 = (0..scene.octree().leaf_count() as u32)
//!     .map(|i| (scene.octree().leaf_size(i) as f64).powi(3))
//!     .sum();
//! assert!((sum - (root as f64).powi(3)).abs() < 1e-6 * sum);
//! ```
#![deny(unsafe_op_in_unsafe_fn)]
#![warn(missing_docs)]
#![warn(clippy::all)]

// A Windows MSVC build with a dynamic C runtime needs vcruntime140.dll, which a HoloLens 2 (UWP)
// app does not have: the DLL then fails to load on the device. `.cargo/config.toml` sets
// `+crt-static` for these targets; a build that bypasses it (RUSTFLAGS set, another workspace)
// stops here instead of producing a DLL that loads only on a developer's desktop.
#[cfg(all(windows, target_env = "msvc", not(target_feature = "crt-static")))]
compile_error!(
    "dragonpath on Windows MSVC must link the C runtime statically: build from this repository \
     (its .cargo/config.toml sets -C target-feature=+crt-static) or add that flag to RUSTFLAGS"
);

#[cfg(feature = "live")]
pub mod bake;
pub mod ffi;
#[cfg(feature = "live")]
pub mod live;
pub mod plan;
pub mod runtime;
pub mod scene;
#[cfg(all(test, feature = "bake"))]
mod testutil;
