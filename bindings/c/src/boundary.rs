//! What every entry point shares at the C boundary: the thread-local last error, the status codes
//! chosen from `dgor_gpu::Error` as the CLI chooses its exit codes, and the panic guard.

use std::cell::RefCell;
use std::ffi::{c_char, c_int, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

use dgor_gpu::Error;

use crate::{DGOR_ERROR_DEVICE, DGOR_ERROR_INPUT, DGOR_OK};

/// The hint that ends every "no adapter" message (the CLI says the same).
const INSTALL_HINT: &str = "without a GPU driver, install the CPU one: \
     `apt-get install mesa-vulkan-drivers libvulkan1`";

thread_local! {
    /// The status and message of the last call on this thread: `DGOR_OK` and an empty message
    /// after a call that succeeded.
    static LAST_ERROR: RefCell<(c_int, CString)> = RefCell::new((DGOR_OK, CString::default()));
}

/// Why a call failed, with the status it returns.
#[derive(Debug)]
pub struct Failure {
    /// [`DGOR_ERROR_INPUT`] or [`DGOR_ERROR_DEVICE`].
    pub status: c_int,
    /// One line for `dgor_last_error`.
    pub message: String,
}

impl Failure {
    /// A caller error: a NULL or misaligned pointer, a bad size or argument (status 2).
    pub fn input(message: impl Into<String>) -> Self {
        Self {
            status: DGOR_ERROR_INPUT,
            message: message.into(),
        }
    }

    /// An engine error, prefixed with what was being done.
    pub fn engine(doing: &str, error: Error) -> Self {
        let status = if is_device_error(&error) {
            DGOR_ERROR_DEVICE
        } else {
            DGOR_ERROR_INPUT
        };
        let message = match error {
            Error::NoAdapter(_) => format!("{doing}: {error}; {INSTALL_HINT}"),
            other => format!("{doing}: {other}"),
        };
        Self { status, message }
    }
}

/// True for the errors that come from the device rather than from the caller's input: the same
/// split as the CLI's exit codes 1 and 2 (src/bin/dgor-gpu/common.rs).
pub fn is_device_error(error: &Error) -> bool {
    matches!(
        error,
        Error::NoAdapter(_) | Error::DeviceLimit(_) | Error::Gpu { .. }
    )
}

/// Replaces this thread's last status and message (an interior NUL would cut the C string, so
/// it is escaped).
pub fn set_last_error(status: c_int, message: &str) {
    let text = CString::new(message.replace('\0', "\\0")).expect("NULs were escaped");
    LAST_ERROR.with(|last| *last.borrow_mut() = (status, text));
}

/// Points at this thread's last message; valid until the next call that replaces it.
pub fn last_error_ptr() -> *const c_char {
    LAST_ERROR.with(|last| last.borrow().1.as_ptr())
}

/// This thread's last status.
pub fn last_status() -> c_int {
    LAST_ERROR.with(|last| last.borrow().0)
}

/// Runs one entry point's body: clears the last error, catches panics (a panic never unwinds
/// into C; it becomes a device-class failure), and records the failure's message.
///
/// `name` prefixes every message, so a log line says which call failed.
pub fn guard<T>(name: &str, body: impl FnOnce() -> Result<T, Failure>) -> Result<T, c_int> {
    set_last_error(DGOR_OK, "");
    // The body only touches the caller's buffers and a refiner that `dgor_refine` marks unusable
    // after a panic, so observing state a panic left half-updated is ruled out.
    let outcome = catch_unwind(AssertUnwindSafe(body)).unwrap_or_else(|payload| {
        let what = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "a panic without a message".to_string());
        Err(Failure {
            status: DGOR_ERROR_DEVICE,
            message: format!("internal error (panic): {what}"),
        })
    });
    outcome.map_err(|failure| {
        set_last_error(failure.status, &format!("{name}: {}", failure.message));
        failure.status
    })
}

/// Reads an optional path argument: NULL is `None`; on Unix any bytes, elsewhere UTF-8.
///
/// # Safety
/// `text` is NULL or points at a NUL-terminated string that stays valid for the call.
pub unsafe fn optional_path<'a>(
    text: *const c_char,
    what: &str,
) -> Result<Option<&'a std::path::Path>, Failure> {
    if text.is_null() {
        return Ok(None);
    }
    // SAFETY: non-NULL, and the caller promises a NUL-terminated string valid for the call.
    let bytes = unsafe { CStr::from_ptr(text) };
    #[cfg(unix)]
    {
        use std::os::unix::ffi::OsStrExt;
        let _ = what; // any bytes are a path here
        Ok(Some(std::path::Path::new(std::ffi::OsStr::from_bytes(
            bytes.to_bytes(),
        ))))
    }
    #[cfg(not(unix))]
    {
        bytes
            .to_str()
            .map(|s| Some(std::path::Path::new(s)))
            .map_err(|_| Failure::input(format!("{what} is not valid UTF-8")))
    }
}

/// Reads an optional C string argument: NULL is `None`, anything else must be UTF-8.
///
/// # Safety
/// `text` is NULL or points at a NUL-terminated string that stays valid for the call.
pub unsafe fn optional_str<'a>(
    text: *const c_char,
    what: &str,
) -> Result<Option<&'a str>, Failure> {
    if text.is_null() {
        return Ok(None);
    }
    // SAFETY: non-NULL, and the caller promises a NUL-terminated string valid for the call.
    let bytes = unsafe { CStr::from_ptr(text) };
    bytes
        .to_str()
        .map(Some)
        .map_err(|_| Failure::input(format!("{what} is not valid UTF-8")))
}
