//! The C ABI: the only place with `extern "C"`. Conventions (docs/ARCHITECTURE.md §5):
//! `dp_<object>_<verb>`, one status type, out-parameters written only on success, every pointer checked for NULL,
//! enums taken as `uint32_t` and validated, floats checked to be finite, strings strictly UTF-8,
//! caller-owned buffers with capacity and count, and every body inside a panic-catching
//! boundary.
//!
//! Laid out as rustls-ffi is, one file per C handle: `scene` (`DpScene`), `bake` (the
//! bake half on scenes, feature `bake`), `geo` (a scene's geo frame and WGS84 conversions),
//! `planner` (`DpPlanner`), `stream` (`DpStream`, a scene streamed by region), `world`
//! (`DpWorld`, feature `live`), `result` (`DpResult`), `predictor` (`DpPredictor`, feature
//! `onnx`); plus `library` (versions, errors, logging), `boundary` (what every body shares),
//! `convert` (C struct ⇄ crate type conversions) and `types` (the `repr(C)` types).
//! The header is generated from this module alone (`tests/header.rs`).

mod boundary;
mod convert;
mod library;
pub mod types;

#[cfg(feature = "bake")]
mod bake;
mod geo;
mod planner;
#[cfg(feature = "onnx")]
mod predictor;
mod result;
mod scene;
mod stream;
#[cfg(feature = "live")]
mod world;

#[cfg(feature = "bake")]
pub use bake::*;
pub use geo::*;
pub use library::*;
pub use planner::*;
#[cfg(feature = "onnx")]
pub use predictor::*;
pub use result::*;
pub use scene::*;
pub use stream::*;
pub use types::*;
#[cfg(feature = "live")]
pub use world::*;

/// Version of the C ABI: bumped whenever a signature or struct layout changes.
pub const DP_ABI_VERSION: u32 = 4;

#[cfg(test)]
mod tests;
