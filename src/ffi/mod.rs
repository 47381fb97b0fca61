//! The C ABI: the only place with `extern "C"`. Conventions (DESIGN §5): `dp_<object>_<verb>`,
//! one status type, out-parameters written only on success, every pointer checked for NULL,
//! enums taken as `uint32_t` and validated, floats checked for NaN, caller-owned buffers with
//! capacity and count, and every body inside a panic-catching boundary.

mod api;
pub mod types;

pub use api::*;
pub use types::*;

use crate::plan::PlanError;
use crate::scene::SceneError;
use std::cell::RefCell;
use std::ffi::{CString, c_char, c_void};

/// Version of the C ABI: bumped whenever a signature or struct layout changes.
pub const DP_ABI_VERSION: u32 = 1;

thread_local! {
    static LAST_ERROR: RefCell<String> = const { RefCell::new(String::new()) };
}

/// Records `msg` as this thread's last error and returns `status`.
pub(crate) fn fail(status: DpStatus, msg: impl Into<String>) -> DpStatus {
    let m = msg.into();
    log(0, &m);
    LAST_ERROR.with(|e| *e.borrow_mut() = m);
    status
}

pub(crate) fn last_error() -> String {
    LAST_ERROR.with(|e| e.borrow().clone())
}

struct LogSink {
    cb: extern "C" fn(*mut c_void, u32, *const c_char),
    userdata: usize,
}

static LOG: parking_lot::RwLock<Option<LogSink>> = parking_lot::RwLock::new(None);

/// Sends a message to the log callback, if one is set.
pub(crate) fn log(level: u32, msg: &str) {
    let g = LOG.read();
    if let Some(sink) = g.as_ref() {
        let c = CString::new(msg.replace('\0', " ")).unwrap_or_default();
        // The callback and its userdata were registered together by the caller, who promised
        // they stay valid until replaced; the message outlives the call.
        (sink.cb)(sink.userdata as *mut c_void, level, c.as_ptr());
    }
}

pub(crate) fn set_log(cb: DpLogCallback, userdata: *mut c_void) {
    *LOG.write() = cb.map(|cb| LogSink {
        cb,
        userdata: userdata as usize,
    });
}

/// Runs an API body; a panic becomes `DP_STATUS_ERR_PANIC` with its message.
pub(crate) fn boundary(f: impl FnOnce() -> DpStatus) -> DpStatus {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(s) => s,
        Err(p) => fail(
            DpStatus::ErrPanic,
            format!(
                "internal error (caught panic): {}",
                crate::runtime::panic_message(&*p)
            ),
        ),
    }
}

/// Runs a body that cannot report a status; a panic yields `default`.
pub(crate) fn quiet<T>(default: T, f: impl FnOnce() -> T) -> T {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).unwrap_or(default)
}

pub(crate) fn scene_status(e: &SceneError) -> DpStatus {
    match e {
        SceneError::Io { .. } => DpStatus::ErrIo,
        SceneError::Truncated { .. }
        | SceneError::BadMagic { .. }
        | SceneError::Checksum { .. }
        | SceneError::Malformed(_) => DpStatus::ErrCorruptData,
        SceneError::UnsupportedVersion { .. } => DpStatus::ErrUnsupportedVersion,
        SceneError::Limit { .. } => DpStatus::ErrLimit,
        SceneError::Invalid(_) => DpStatus::ErrInvalidArgument,
    }
}

#[cfg(feature = "bake")]
pub(crate) fn bake_status(e: &crate::bake::BakeError) -> DpStatus {
    use crate::bake::BakeError;
    match e {
        BakeError::Io { .. } => DpStatus::ErrIo,
        BakeError::Malformed(_) => DpStatus::ErrCorruptData,
        BakeError::Limit { .. } => DpStatus::ErrLimit,
        BakeError::Invalid(_) => DpStatus::ErrInvalidArgument,
        BakeError::Cancelled => DpStatus::ErrCancelled,
        BakeError::Unavailable(_) => DpStatus::ErrUnavailable,
        BakeError::Scene(s) => scene_status(s),
    }
}

pub(crate) fn plan_status(e: &PlanError) -> DpStatus {
    match e {
        PlanError::Param(_)
        | PlanError::Invalid(_)
        | PlanError::UnknownAction { .. }
        | PlanError::BadPosition { .. } => DpStatus::ErrInvalidArgument,
        PlanError::NoCandidates { .. } => DpStatus::ErrNoCandidates,
        PlanError::Unreachable { .. } => DpStatus::ErrUnreachable,
        PlanError::Cancelled => DpStatus::ErrCancelled,
    }
}

/// Static NUL-terminated name of a status.
pub(crate) fn status_name(s: u32) -> &'static [u8] {
    match s {
        0 => b"DP_STATUS_OK: success\0",
        1 => b"DP_STATUS_ERR_NULL_ARGUMENT: a required pointer was NULL\0",
        2 => b"DP_STATUS_ERR_INVALID_ARGUMENT: an argument is out of range\0",
        3 => b"DP_STATUS_ERR_BUFFER_TOO_SMALL: the output buffer is too small\0",
        4 => b"DP_STATUS_ERR_IO: a file could not be read or written\0",
        5 => b"DP_STATUS_ERR_CORRUPT_DATA: the data is corrupt or malformed\0",
        6 => b"DP_STATUS_ERR_UNSUPPORTED_VERSION: unsupported scene format version\0",
        7 => b"DP_STATUS_ERR_LIMIT: an input exceeds a documented limit\0",
        8 => b"DP_STATUS_ERR_UNKNOWN_TICKET: unknown or expired ticket\0",
        9 => b"DP_STATUS_ERR_NOT_READY: the request has not finished\0",
        10 => b"DP_STATUS_ERR_CANCELLED: cancelled or superseded\0",
        11 => b"DP_STATUS_ERR_UNREACHABLE: no path reaches a story action\0",
        12 => b"DP_STATUS_ERR_NO_CANDIDATES: no place for a story action within reach\0",
        13 => b"DP_STATUS_ERR_PANIC: internal error caught at the boundary\0",
        14 => b"DP_STATUS_ERR_INTERNAL: internal error\0",
        15 => b"DP_STATUS_ERR_UNAVAILABLE: a needed component (ONNX Runtime) is missing or incompatible\0",
        _ => b"unknown status\0",
    }
}

/// Copies `s` with a NUL into a caller buffer; `out_len` gets its length without the NUL.
/// # Safety
/// `buf` must be valid for `cap` bytes if non-NULL; `out_len` valid if non-NULL.
pub(crate) unsafe fn write_str(
    s: &str,
    buf: *mut c_char,
    cap: usize,
    out_len: *mut usize,
) -> DpStatus {
    if out_len.is_null() {
        return fail(DpStatus::ErrNullArgument, "out_len is NULL");
    }
    let n = s.len();
    if buf.is_null() || cap < n + 1 {
        // SAFETY: checked non-NULL above; the caller provides a valid pointer.
        unsafe { *out_len = n };
        return DpStatus::ErrBufferTooSmall;
    }
    // SAFETY: buf holds at least n + 1 bytes (checked), the regions do not overlap.
    unsafe {
        std::ptr::copy_nonoverlapping(s.as_ptr(), buf as *mut u8, n);
        *buf.add(n) = 0;
        *out_len = n;
    }
    DpStatus::Ok
}

#[cfg(test)]
mod tests;
