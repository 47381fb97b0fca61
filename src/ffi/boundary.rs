//! What every exported function shares: the panic-catching boundary, the thread's last error
//! and the log sink, argument checks (NULL pointers, `struct_size`, strings), caller buffers
//! and freeing handles. Bodies return [`Fallible`]; an `Err` carries the status to return,
//! whose message [`fail`] recorded when the error was made.

use super::types::DpLogCallback;
use super::types::DpStatus;
use crate::plan::PlanError;
use crate::scene::SceneError;
use std::cell::{Cell, RefCell};
use std::ffi::{CStr, CString, c_char, c_void};

/// What an API body returns: a value, or the status to return (its message already recorded).
pub(crate) type Fallible<T = ()> = Result<T, DpStatus>;

thread_local! {
    static LAST_ERROR: RefCell<String> = const { RefCell::new(String::new()) };
    /// This thread is inside the log callback: what it logs is dropped, and it may not replace
    /// the callback (the call holds the callback's lock, so either would wait on itself).
    static IN_LOG: Cell<bool> = const { Cell::new(false) };
}

/// Records `msg` as this thread's last error, logs it and returns `status` (to wrap in `Err`).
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

/// Sends a message to the log callback, if one is set, unless this thread is inside it (a
/// DragonPath call that fails in the callback is not logged again).
pub(crate) fn log(level: u32, msg: &str) {
    if IN_LOG.with(Cell::get) {
        return;
    }
    // Held through the call: once `set_log` returns, no thread is still in the old callback.
    let g = LOG.read();
    if let Some(sink) = g.as_ref() {
        let c = CString::new(msg.replace('\0', " ")).unwrap_or_default();
        /// Clears `IN_LOG` however the call ends.
        struct Inside;
        impl Drop for Inside {
            fn drop(&mut self) {
                IN_LOG.with(|f| f.set(false));
            }
        }
        IN_LOG.with(|f| f.set(true));
        let _inside = Inside;
        // The callback and its userdata were registered together by the caller, who promised
        // they stay valid until replaced; the message outlives the call.
        (sink.cb)(sink.userdata as *mut c_void, level, c.as_ptr());
    }
}

/// Replaces the log callback; `ErrInvalidArgument` from inside the callback itself.
pub(crate) fn set_log(cb: DpLogCallback, userdata: *mut c_void) -> Fallible {
    if IN_LOG.with(Cell::get) {
        return Err(fail(
            DpStatus::ErrInvalidArgument,
            "dp_set_log_callback called from inside the log callback",
        ));
    }
    *LOG.write() = cb.map(|cb| LogSink {
        cb,
        userdata: userdata as usize,
    });
    Ok(())
}

/// Runs an API body; `Ok` becomes `DP_STATUS_OK`, `Err(s)` becomes `s`, and a panic becomes
/// `DP_STATUS_ERR_PANIC` with its message.
pub(crate) fn boundary(f: impl FnOnce() -> Fallible) -> DpStatus {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(Ok(())) => DpStatus::Ok,
        Ok(Err(s)) => s,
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

/// `&*p` for a required input pointer, or `ErrNullArgument` ("`name` is NULL") from the body.
macro_rules! arg {
    ($p:expr, $name:literal) => {
        // SAFETY: the caller passes NULL or a valid pointer (documented per function).
        unsafe { $p.as_ref() }.ok_or_else(|| {
            $crate::ffi::boundary::fail(
                $crate::ffi::DpStatus::ErrNullArgument,
                concat!($name, " is NULL"),
            )
        })?
    };
}
pub(crate) use arg;

/// Returns `ErrNullArgument` from the body unless the out-pointer `p` is non-NULL.
macro_rules! out {
    ($p:expr, $name:literal) => {
        if $p.is_null() {
            return Err($crate::ffi::boundary::fail(
                $crate::ffi::DpStatus::ErrNullArgument,
                concat!($name, " is NULL"),
            ));
        }
    };
}
pub(crate) use out;

/// Checks a struct's `struct_size` against `sizeof(T)`; `name` is the argument's name.
pub(crate) fn sized<T>(struct_size: u32, name: &str) -> Fallible {
    let need = std::mem::size_of::<T>();
    if (struct_size as usize) < need {
        let t = std::any::type_name::<T>()
            .rsplit("::")
            .next()
            .unwrap_or("?");
        return Err(fail(
            DpStatus::ErrInvalidArgument,
            format!("{name}.struct_size is {struct_size}, need {need} (sizeof({t}))"),
        ));
    }
    Ok(())
}

/// The one rule for string arguments: NULL is `ErrNullArgument`, bytes that are not UTF-8 are
/// `ErrInvalidArgument`; `name` (e.g. `"path"`, `format_args!("names[{i}]")`) names it.
///
/// # Safety
/// `p` is NULL or a NUL-terminated string that outlives `'a`.
pub(crate) unsafe fn str_arg<'a>(
    p: *const c_char,
    name: impl std::fmt::Display,
) -> Fallible<&'a str> {
    if p.is_null() {
        return Err(fail(DpStatus::ErrNullArgument, format!("{name} is NULL")));
    }
    // SAFETY: non-NULL, NUL-terminated and live per the contract.
    unsafe { CStr::from_ptr(p) }
        .to_str()
        .map_err(|_| fail(DpStatus::ErrInvalidArgument, format!("{name} is not UTF-8")))
}

/// Like [`str_arg`] for an optional string: NULL is `None`.
///
/// # Safety
/// As [`str_arg`].
#[cfg_attr(not(feature = "bake"), allow(dead_code))] // used by the bake half
pub(crate) unsafe fn opt_str_arg<'a>(
    p: *const c_char,
    name: impl std::fmt::Display,
) -> Fallible<Option<&'a str>> {
    if p.is_null() {
        return Ok(None);
    }
    // SAFETY: forwarded contract.
    unsafe { str_arg(p, name) }.map(Some)
}

/// A file path argument ([`str_arg`]'s rule).
///
/// # Safety
/// As [`str_arg`].
pub(crate) unsafe fn path_arg(
    p: *const c_char,
    name: impl std::fmt::Display,
) -> Fallible<std::path::PathBuf> {
    // SAFETY: forwarded contract.
    unsafe { str_arg(p, name) }.map(std::path::PathBuf::from)
}

/// `len` elements at `p` as a slice; `len == 0` needs no pointer, a NULL `p` otherwise is
/// `ErrNullArgument`.
///
/// # Safety
/// `p` is NULL or valid for `len` elements that outlive `'a`.
#[cfg_attr(not(feature = "bake"), allow(dead_code))] // used by the bake half
pub(crate) unsafe fn slice_arg<'a, T>(p: *const T, len: usize, name: &str) -> Fallible<&'a [T]> {
    if len == 0 {
        return Ok(&[]);
    }
    if p.is_null() {
        return Err(fail(DpStatus::ErrNullArgument, format!("{name} is NULL")));
    }
    // SAFETY: non-NULL and valid for `len` elements per the contract.
    Ok(unsafe { std::slice::from_raw_parts(p, len) })
}

/// The capacity check of every caller buffer: with room for `need` elements it returns `Ok`;
/// otherwise `*out_count = need` and `ErrBufferTooSmall`. A NULL buffer is the documented size
/// probe: it neither logs nor touches the last error (bindings probe on every call). A non-NULL
/// buffer that is too small is a caller error and is recorded like any other.
///
/// # Safety
/// `out_count` is valid (checked non-NULL by the caller).
pub(crate) unsafe fn room(
    out_is_null: bool,
    cap: usize,
    need: usize,
    out_count: *mut usize,
) -> Fallible {
    if !out_is_null && cap >= need {
        return Ok(());
    }
    // SAFETY: valid per the contract.
    unsafe { *out_count = need };
    if out_is_null {
        Err(DpStatus::ErrBufferTooSmall)
    } else {
        Err(fail(
            DpStatus::ErrBufferTooSmall,
            format!("buffer holds {cap}, {need} needed"),
        ))
    }
}

/// Copies `items` into a caller buffer of `cap` elements and sets `*out_count` (see [`room`]).
///
/// # Safety
/// `out` is NULL or valid for `cap` elements; `out_count` is NULL or valid.
pub(crate) unsafe fn write_items<T: Copy>(
    items: &[T],
    out: *mut T,
    cap: usize,
    out_count: *mut usize,
) -> Fallible {
    out!(out_count, "out_count");
    // SAFETY: out_count checked non-NULL.
    unsafe { room(out.is_null(), cap, items.len(), out_count) }?;
    // SAFETY: out holds at least items.len() elements (checked), the regions do not overlap.
    unsafe {
        std::ptr::copy_nonoverlapping(items.as_ptr(), out, items.len());
        *out_count = items.len();
    }
    Ok(())
}

/// Copies `s` with a NUL into a caller buffer; `out_len` gets its length without the NUL. A
/// buffer too small (or NULL) is `ErrBufferTooSmall` with the length, and never touches the
/// last error (`dp_last_error_message` copies it through here).
///
/// # Safety
/// `buf` must be valid for `cap` bytes if non-NULL; `out_len` valid if non-NULL.
pub(crate) unsafe fn write_str(
    s: &str,
    buf: *mut c_char,
    cap: usize,
    out_len: *mut usize,
) -> Fallible {
    out!(out_len, "out_len");
    let n = s.len();
    if buf.is_null() || cap < n + 1 {
        // SAFETY: checked non-NULL above; the caller provides a valid pointer.
        unsafe { *out_len = n };
        return Err(DpStatus::ErrBufferTooSmall);
    }
    // SAFETY: buf holds at least n + 1 bytes (checked), the regions do not overlap.
    unsafe {
        std::ptr::copy_nonoverlapping(s.as_ptr(), buf as *mut u8, n);
        *buf.add(n) = 0;
        *out_len = n;
    }
    Ok(())
}

/// Moves `value` into a new handle for the caller (freed with [`free_box`]).
pub(crate) fn new_box<T>(value: T) -> *mut T {
    Box::into_raw(Box::new(value))
}

/// Frees a handle this library made with [`new_box`] (NULL is ignored); never unwinds.
///
/// # Safety
/// `p` is NULL or such a handle, not freed before.
pub(crate) unsafe fn free_box<T>(p: *mut T) {
    quiet((), || {
        if !p.is_null() {
            // SAFETY: per the contract above.
            drop(unsafe { Box::from_raw(p) });
        }
    })
}

/// The status of a scene error (its message goes with it through [`fail`]).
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
        SceneError::Thread { .. } => DpStatus::ErrInternal,
    }
}

/// Records a scene error: its status and message.
pub(crate) fn scene_fail(e: &SceneError) -> DpStatus {
    fail(scene_status(e), e.to_string())
}

/// The status of a bake-half error (importers, bake, renderer, head, predictor, live world).
#[cfg(feature = "live")]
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

/// Records a bake-half error: its status and message.
#[cfg(feature = "live")]
pub(crate) fn bake_fail(e: &crate::bake::BakeError) -> DpStatus {
    fail(bake_status(e), e.to_string())
}

/// The status of a planning error.
pub(crate) fn plan_status(e: &PlanError) -> DpStatus {
    match e {
        PlanError::Param(_)
        | PlanError::Invalid(_)
        | PlanError::UnknownAction { .. }
        | PlanError::BadPosition { .. } => DpStatus::ErrInvalidArgument,
        PlanError::NoCandidates { .. } | PlanError::NoCompatiblePlace { .. } => {
            DpStatus::ErrNoCandidates
        }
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
        16 => b"DP_STATUS_ERR_NOT_FOUND: the scene holds no such data (no geo frame)\0",
        _ => b"unknown status\0",
    }
}
