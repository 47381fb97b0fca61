//! Errors of the bake half: importers, the voxelizer, the location renderer, the prototype head
//! and the predictor. Scene errors met on the way (a save, a label set) pass through as
//! [`BakeError::Scene`].

use crate::scene::SceneError;
use std::path::PathBuf;

/// Why a bake, an import or a prediction failed.
#[derive(Debug, thiserror::Error)]
pub enum BakeError {
    /// Reading or writing a file failed.
    #[error("{op} {path}: {source}")]
    Io {
        /// What was being done ("reading", "writing", "renaming").
        op: &'static str,
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// An input file (mesh, OpenStreetMap extract, head, model) is malformed.
    #[error("malformed input: {0}")]
    Malformed(String),
    /// An input exceeds a documented limit.
    #[error("{what} is {value}, the limit is {max}")]
    Limit {
        /// What is too large.
        what: &'static str,
        /// Its value.
        value: u64,
        /// The limit.
        max: u64,
    },
    /// Invalid parameters or input geometry.
    #[error("invalid input: {0}")]
    Invalid(String),
    /// The operation was cancelled by the caller.
    #[error("cancelled")]
    Cancelled,
    /// A component the operation needs is missing or incompatible (the ONNX Runtime library).
    #[error("unavailable: {0}")]
    Unavailable(String),
    /// A scene operation inside the bake failed.
    #[error(transparent)]
    Scene(#[from] SceneError),
}
