//! Library-wide calls: versions, status strings, the last error, the log callback.

use super::DP_ABI_VERSION;
use super::boundary::{boundary, last_error, quiet, set_log, status_name, write_str};
use super::types::*;
use std::ffi::{c_char, c_void};

/// The ABI version this library implements (`DP_ABI_VERSION` when the header was made).
/// Thread-safe.
#[unsafe(no_mangle)]
pub extern "C" fn dp_abi_version() -> u32 {
    DP_ABI_VERSION
}

/// The library version as a static NUL-terminated string ("dragonpath 0.1.0"). Never free it.
#[unsafe(no_mangle)]
pub extern "C" fn dp_version_string() -> *const c_char {
    concat!("dragonpath ", env!("CARGO_PKG_VERSION"), "\0").as_ptr() as *const c_char
}

/// A static NUL-terminated description of a status value (unknown values included).
#[unsafe(no_mangle)]
pub extern "C" fn dp_status_string(status: u32) -> *const c_char {
    quiet(c"unknown status".as_ptr(), || {
        status_name(status).as_ptr() as *const c_char
    })
}

/// Copies the calling thread's last error message (UTF-8) into `buf` with a NUL.
/// `*out_len` receives its length without the NUL; with `cap` too small it still receives the
/// length and `DP_STATUS_ERR_BUFFER_TOO_SMALL` is returned. Does not change the last error,
/// not even on its own errors (`out_len` NULL is `DP_STATUS_ERR_NULL_ARGUMENT`, unrecorded).
///
/// # Safety
/// `buf` is NULL or valid for `cap` bytes; `out_len` is NULL or valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_last_error_message(
    buf: *mut c_char,
    cap: usize,
    out_len: *mut usize,
) -> DpStatus {
    quiet(DpStatus::ErrPanic, || {
        // Checked here, not by `write_str`, which would record it over the error asked for.
        if out_len.is_null() {
            return DpStatus::ErrNullArgument;
        }
        // SAFETY: forwarded contract.
        match unsafe { write_str(&last_error(), buf, cap, out_len) } {
            Ok(()) => DpStatus::Ok,
            Err(s) => s,
        }
    })
}

/// Sets (or clears, with NULL) the log callback. It may be called on any thread, including
/// planner worker threads, so it must be thread-safe and must not unwind (no C++ exception out
/// of it); `userdata` is passed back unchanged. Once this returns, no thread is still in the
/// old callback. From inside the callback it is `DP_STATUS_ERR_INVALID_ARGUMENT`, and what a
/// DragonPath call made there logs is dropped (either would otherwise wait on itself).
///
/// # Safety
/// `callback` must stay callable with `userdata` until replaced.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dp_set_log_callback(
    callback: DpLogCallback,
    userdata: *mut c_void,
) -> DpStatus {
    boundary(|| set_log(callback, userdata))
}

/// 1 if this library has the learned predictor (`dp_predictor_*`, built with the `onnx`
/// feature), else 0; scenes and their semantic prior work either way. Thread-safe.
#[unsafe(no_mangle)]
pub extern "C" fn dp_has_predictor() -> u32 {
    u32::from(cfg!(feature = "onnx"))
}
