//! Errors of the scene layer.

use std::path::PathBuf;

/// Why a scene could not be loaded, saved or assembled (the bake half has its own
/// [`BakeError`](crate::bake::BakeError), which wraps this one).
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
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
    /// The data is shorter than its header says or than a header.
    #[error("truncated scene data: need {need} bytes, have {have}")]
    Truncated {
        /// Bytes needed.
        need: u64,
        /// Bytes present.
        have: u64,
    },
    /// The first four bytes are not `DPSC`.
    #[error("not a .dpscene file (magic {found:02x?}, expected \"DPSC\")")]
    BadMagic {
        /// The bytes found.
        found: [u8; 4],
    },
    /// A format version this build cannot read.
    #[error("unsupported .dpscene version {found} (this build reads versions 1 to {supported})")]
    UnsupportedVersion {
        /// Version in the file.
        found: u32,
        /// Newest version this build reads and writes (it reads every version from 1).
        supported: u32,
    },
    /// The stored checksum does not match the data.
    #[error("checksum mismatch: stored {stored:#010x}, computed {computed:#010x} (file corrupt)")]
    Checksum {
        /// CRC-32 in the header.
        stored: u32,
        /// CRC-32 of the data.
        computed: u32,
    },
    /// The header or a section is malformed.
    #[error("malformed scene data: {0}")]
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
    /// The OS refused a thread (`DP_STATUS_ERR_INTERNAL` through the C ABI, as for a planner).
    #[error("cannot start the {what} thread: {source}")]
    Thread {
        /// Which thread.
        what: &'static str,
        /// The OS error.
        source: std::io::Error,
    },
}
