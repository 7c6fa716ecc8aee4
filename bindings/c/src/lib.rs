//! The C API of dgor-gpu: `include/dgor_gpu.h` (generated from this file by cbindgen) over
//! `libdgor_gpu_c.so` / `libdgor_gpu_c.a`.
//!
//! The library is named `dgor_gpu_c`, not `dgor_gpu`: the engine's rlib is `libdgor_gpu.rlib` in
//! the same target directory, and two `dgor_gpu` libs collide there (`cargo doc --workspace`
//! refuses them, and both write `libdgor_gpu.d`). The header and the CMake package keep the
//! name `dgor_gpu` (`find_package(dgor_gpu)`, target `dgor_gpu::dgor_gpu`).
//!
//! Every entry point runs inside [`boundary::guard`]: the thread-local last error is cleared,
//! a panic is caught (it never unwinds into C) and a failure's message is stored for
//! `dgor_last_error`. Status codes follow the CLI's exit codes.

#![warn(missing_docs)]

mod boundary;
#[cfg(test)]
mod tests;

use std::ffi::{c_char, c_int, CString};
use std::sync::atomic::{AtomicU8, Ordering};

use dgor_gpu::{
    create_device, AdapterSelection, DepthKind, Frame, GpuContext, Precision, Refiner,
    RefinerOptions, Weights,
};

use boundary::{guard, optional_path, optional_str, Failure};

/// Returned by `dgor_refine` on success.
pub const DGOR_OK: c_int = 0;
/// A device error, as the CLI's exit code 1: no adapter, a device limit or missing feature, a
/// GPU failure, or an internal error (a panic inside the library).
pub const DGOR_ERROR_DEVICE: c_int = 1;
/// An input error, as the CLI's exit code 2: a NULL or misaligned pointer, a zero or overflowing
/// size, a bad `depth_kind`, unreadable or invalid weights, a map with no valid pixel.
pub const DGOR_ERROR_INPUT: c_int = 2;
/// `depth_kind`: `depth` holds depth up to scale and shift (the network uses 1/depth).
pub const DGOR_DEPTH: c_int = 0;
/// `depth_kind`: `depth` holds inverse depth already (larger is nearer).
pub const DGOR_INVERSE_DEPTH: c_int = 1;
/// `precision`: the whole network in f32 (the default, the model's contract).
pub const DGOR_PRECISION_F32: c_int = 0;
/// `precision`: the OPM's activations between layers and its weights in f16, every sum in f32;
/// the rest of the network stays f32 and the refined disparity differs from f32's by well under
/// 0.1 px. Needs the subgroup kernels (subgroups of at least 8 lanes) and weights whose position
/// map has a multiple of 4 channels per axis; elsewhere the refiner runs f32 and
/// `dgor_refiner_precision_fallback` says why.
pub const DGOR_PRECISION_F16: c_int = 1;

const IDLE: u8 = 0;
const BUSY: u8 = 1;
const POISONED: u8 = 2;

/// A DGORNet refiner on its own GPU device: the compiled kernels, the uploaded weights and the
/// plan of the last frame size. Opaque; create it with `dgor_refiner_new` (or
/// `dgor_refiner_new_with_precision`, meant too wherever a refiner "from `dgor_refiner_new`" is
/// asked for), free it with `dgor_refiner_free`.
///
/// A refiner may be used from any thread, but from one thread at a time; distinct refiners
/// may be used concurrently.
pub struct DgorRefiner {
    /// Holds its own handles on the device and queue, so the `GpuContext` is not kept.
    refiner: Refiner,
    adapter: CString,
    /// The precision that runs, `DGOR_PRECISION_F32` or `DGOR_PRECISION_F16` (fixed at creation,
    /// so it is read without touching the engine a `dgor_refine` may be using).
    precision: c_int,
    /// Why f32 runs although f16 was asked for; empty where the refiner runs what was asked.
    precision_fallback: CString,
    /// `IDLE`, `BUSY` during `dgor_refine`, `POISONED` after a panic inside it.
    state: AtomicU8,
}

/// Marks a refiner busy for one `dgor_refine`; leaves it poisoned if the call panics.
struct Busy<'a>(&'a AtomicU8);

impl<'a> Busy<'a> {
    fn acquire(state: &'a AtomicU8) -> Result<Self, Failure> {
        match state.compare_exchange(IDLE, BUSY, Ordering::Acquire, Ordering::Relaxed) {
            Ok(_) => Ok(Self(state)),
            Err(POISONED) => Err(Failure {
                status: DGOR_ERROR_DEVICE,
                message: "the refiner is unusable after an internal error in an earlier call; \
                          free it and create a new one"
                    .into(),
            }),
            Err(_) => Err(Failure::input(
                "the refiner is in use by another thread (use a refiner from one thread at a time)",
            )),
        }
    }
}

impl Drop for Busy<'_> {
    fn drop(&mut self) {
        let next = if std::thread::panicking() {
            POISONED
        } else {
            IDLE
        };
        self.0.store(next, Ordering::Release);
    }
}

/// The library's version, e.g. `"0.1.0"`: a static string, never NULL, never freed.
///
/// Thread-safe.
#[no_mangle]
pub extern "C" fn dgor_version() -> *const c_char {
    const VERSION: &str = concat!(env!("CARGO_PKG_VERSION"), "\0");
    VERSION.as_ptr().cast()
}

/// Gives Mesa's on-disk shader cache a directory per lavapipe vector width
/// (`~/.cache/dgor-gpu/mesa-shader-cache-<width>`, or under `XDG_CACHE_HOME`): Mesa's cache key
/// leaves `LP_NATIVE_VECTOR_WIDTH` out, so code compiled at one width would be reused at the
/// other (16-lane code runs the kernels ~5× slower). Sets `MESA_SHADER_CACHE_DIR` unless the user
/// set it or `MESA_SHADER_CACHE_DISABLE`; returns 1 when it set it, 0 otherwise.
///
/// Optional, and only useful before the first `dgor_refiner_new` (or any other Vulkan instance)
/// in the process, since Mesa reads the variable when the driver loads; call it at the start of
/// `main`, before other threads start, as it changes the process environment. The `dgor-gpu`
/// CLI does the same.
#[no_mangle]
pub extern "C" fn dgor_isolate_shader_cache() -> c_int {
    c_int::from(dgor_gpu::lavapipe::isolate_shader_cache().is_some())
}

/// The message of the last failed call on the calling thread, as one line naming the function
/// and the problem; an empty string when that call succeeded. Never NULL.
///
/// The message is thread-local: a failure on one thread never shows on another. The pointer is
/// valid until the calling thread's next call into this library (other than `dgor_last_error`,
/// `dgor_last_status` and `dgor_version`); copy the text to keep it.
#[no_mangle]
pub extern "C" fn dgor_last_error() -> *const c_char {
    boundary::last_error_ptr()
}

/// The status of the last call on the calling thread: `DGOR_OK` (0) when it succeeded,
/// `DGOR_ERROR_INPUT` (2) or `DGOR_ERROR_DEVICE` (1) when it failed. This is how a NULL from
/// `dgor_refiner_new` tells a bad checkpoint (2) from a missing adapter or device failure (1),
/// as the CLI's exit codes do. Thread-local, like `dgor_last_error`.
#[no_mangle]
pub extern "C" fn dgor_last_status() -> c_int {
    boundary::last_status()
}

/// Creates a refiner: loads the weights, opens a GPU device and compiles the kernels (seconds
/// on a CPU Vulkan driver).
///
/// - `weights_path`: a DGORNet safetensors checkpoint (docs/MODEL.md), or NULL for the weights
///   built into the library.
/// - `adapter`: which Vulkan adapter, as the CLI's `--adapter`: all digits is an index into the
///   adapter list, anything else a case-insensitive name substring (e.g. `"llvmpipe"`); NULL
///   picks the best (the `DGOR_ADAPTER` environment variable if set, else discrete, integrated,
///   virtual, then CPU).
///
/// The network runs in f32; `dgor_refiner_new_with_precision` chooses f16.
///
/// Returns NULL on failure, with the reason in `dgor_last_error()` and the status in
/// `dgor_last_status()`: 2 for an unreadable or invalid checkpoint or a non-UTF-8 `adapter`,
/// 1 for no (matching) adapter or a device failure. Free the result with
/// `dgor_refiner_free`.
///
/// Thread-safe: any thread may create refiners.
///
/// # Safety
/// `weights_path` and `adapter` are NULL or NUL-terminated strings valid for the call.
#[no_mangle]
pub unsafe extern "C" fn dgor_refiner_new(
    weights_path: *const c_char,
    adapter: *const c_char,
) -> *mut DgorRefiner {
    let created = guard("dgor_refiner_new", || {
        // SAFETY: the caller's promise on both strings is passed on.
        unsafe { create(weights_path, adapter, Precision::F32) }
    });
    created.map_or(std::ptr::null_mut(), Box::into_raw)
}

/// Creates a refiner as `dgor_refiner_new` does, running the network at `precision`:
/// `DGOR_PRECISION_F32` (0, what `dgor_refiner_new` runs) or `DGOR_PRECISION_F16` (1). Where
/// f16 cannot run on this adapter or these weights, the refiner runs f32:
/// `dgor_refiner_precision` says which runs and `dgor_refiner_precision_fallback` why.
///
/// Returns NULL on failure, as `dgor_refiner_new` does; any other `precision` is status 2,
/// checked before the weights are read.
///
/// Thread-safe: any thread may create refiners.
///
/// # Safety
/// `weights_path` and `adapter` are NULL or NUL-terminated strings valid for the call.
#[no_mangle]
pub unsafe extern "C" fn dgor_refiner_new_with_precision(
    weights_path: *const c_char,
    adapter: *const c_char,
    precision: c_int,
) -> *mut DgorRefiner {
    let created = guard("dgor_refiner_new_with_precision", || {
        let precision = match precision {
            DGOR_PRECISION_F32 => Precision::F32,
            DGOR_PRECISION_F16 => Precision::F16,
            other => {
                return Err(Failure::input(format!(
                    "precision is {other}; expected 0 (DGOR_PRECISION_F32) or 1 \
                     (DGOR_PRECISION_F16)"
                )))
            }
        };
        // SAFETY: the caller's promise on both strings is passed on.
        unsafe { create(weights_path, adapter, precision) }
    });
    created.map_or(std::ptr::null_mut(), Box::into_raw)
}

/// The body of `dgor_refiner_new` and `dgor_refiner_new_with_precision`.
///
/// # Safety
/// `weights_path` and `adapter` are NULL or NUL-terminated strings valid for the call.
unsafe fn create(
    weights_path: *const c_char,
    adapter: *const c_char,
    precision: Precision,
) -> Result<Box<DgorRefiner>, Failure> {
    // SAFETY: the caller promises NULL or a NUL-terminated string for each.
    let weights_path = unsafe { optional_path(weights_path, "weights_path") }?;
    // SAFETY: as above.
    let adapter = unsafe { optional_str(adapter, "adapter") }?;
    // The checkpoint is checked before a device is opened, so a bad path fails fast.
    let weights = match weights_path {
        Some(path) => Weights::from_file(path).map_err(|e| {
            let doing = match e {
                // These name the file already.
                dgor_gpu::Error::Io { .. } | dgor_gpu::Error::Format { .. } => {
                    "loading the weights".to_string()
                }
                _ => format!("loading the weights {}", path.display()),
            };
            Failure::engine(&doing, e)
        })?,
        None => Weights::from_bytes(dgor_gpu::default_weights::DEFAULT_WEIGHTS)
            .map_err(|e| Failure::engine("loading the built-in weights", e))?,
    };
    let selection = adapter.map(AdapterSelection::parse).unwrap_or_default();
    let context: GpuContext =
        create_device(&selection).map_err(|e| Failure::engine("opening the device", e))?;
    let options = RefinerOptions {
        precision,
        cooperative_tile: context.cooperative_tile,
        ..RefinerOptions::default()
    };
    let refiner = Refiner::new(&context.device, &context.queue, &weights, options)
        .map_err(|e| Failure::engine("creating the refiner", e))?;
    let adapter = CString::new(context.info.name.replace('\0', " ")).expect("NULs were replaced");
    let precision = match refiner.precision() {
        Precision::F32 => DGOR_PRECISION_F32,
        Precision::F16 => DGOR_PRECISION_F16,
    };
    let fallback = refiner.precision_fallback().unwrap_or_default();
    let precision_fallback = CString::new(fallback.replace('\0', " ")).expect("NULs were replaced");
    Ok(Box::new(DgorRefiner {
        refiner,
        adapter,
        precision,
        precision_fallback,
        state: AtomicU8::new(IDLE),
    }))
}

/// The name of the adapter the refiner runs on (e.g. `"llvmpipe (LLVM 15.0.6, 256 bits)"`),
/// owned by the refiner and valid until `dgor_refiner_free`. NULL when `r` is NULL (and
/// `dgor_last_error()` says so).
///
/// May be called from any thread, also while another thread runs `dgor_refine` on `r`.
///
/// # Safety
/// `r` is NULL or a live refiner from `dgor_refiner_new`.
#[no_mangle]
pub unsafe extern "C" fn dgor_refiner_adapter(r: *const DgorRefiner) -> *const c_char {
    let name = guard("dgor_refiner_adapter", || {
        // SAFETY: the caller promises NULL or a live refiner; only its immutable name is read.
        let refiner = unsafe { r.as_ref() }.ok_or_else(|| Failure::input("r is NULL"))?;
        Ok(refiner.adapter.as_ptr())
    });
    name.unwrap_or(std::ptr::null())
}

/// The precision the refiner runs: `DGOR_PRECISION_F32` (0) or `DGOR_PRECISION_F16` (1), the
/// one it was created with or 0 where f16 cannot run here (`dgor_refiner_precision_fallback`
/// says why). -1 when `r` is NULL (and `dgor_last_error()` says so).
///
/// May be called from any thread, also while another thread runs `dgor_refine` on `r`.
///
/// # Safety
/// `r` is NULL or a live refiner from `dgor_refiner_new`.
#[no_mangle]
pub unsafe extern "C" fn dgor_refiner_precision(r: *const DgorRefiner) -> c_int {
    let precision = guard("dgor_refiner_precision", || {
        // SAFETY: the caller promises NULL or a live refiner; only its immutable precision is
        // read.
        let refiner = unsafe { r.as_ref() }.ok_or_else(|| Failure::input("r is NULL"))?;
        Ok(refiner.precision)
    });
    precision.unwrap_or(-1)
}

/// Why the refiner runs f32 although `DGOR_PRECISION_F16` was asked for, as one line (what the
/// CLI prints after `warning: --precision f16 runs as f32 here: `); an empty string where it
/// runs the precision it was created with. Owned by the refiner and valid until `dgor_refiner_free`.
/// NULL when `r` is NULL (and `dgor_last_error()` says so).
///
/// May be called from any thread, also while another thread runs `dgor_refine` on `r`.
///
/// # Safety
/// `r` is NULL or a live refiner from `dgor_refiner_new`.
#[no_mangle]
pub unsafe extern "C" fn dgor_refiner_precision_fallback(r: *const DgorRefiner) -> *const c_char {
    let why = guard("dgor_refiner_precision_fallback", || {
        // SAFETY: the caller promises NULL or a live refiner; only its immutable text is read.
        let refiner = unsafe { r.as_ref() }.ok_or_else(|| Failure::input("r is NULL"))?;
        Ok(refiner.precision_fallback.as_ptr())
    });
    why.unwrap_or(std::ptr::null())
}

/// Checks one caller buffer and returns it as a typed pointer: not NULL (unless `optional`)
/// and aligned for `f32`.
fn check_buffer<T>(ptr: *const T, name: &str, optional: bool) -> Result<Option<*const T>, Failure> {
    if ptr.is_null() {
        return if optional {
            Ok(None)
        } else {
            Err(Failure::input(format!("{name} is NULL")))
        };
    }
    if !ptr.is_aligned() {
        return Err(Failure::input(format!(
            "{name} ({ptr:p}) is not aligned for float ({} bytes)",
            std::mem::align_of::<T>()
        )));
    }
    Ok(Some(ptr))
}

/// Refines one frame held in CPU memory and writes the results into the caller's buffers.
///
/// All arrays are row-major `height x width` float arrays (`rgb` interleaved, 3 floats a
/// pixel), C-contiguous and aligned for `float`:
/// - `rgb`: `width*height*3` values in [0, 1];
/// - `disparity`: the coarse disparity in pixels, `width*height` values; NaN, +-Inf and values
///   <= 0 mark invalid pixels;
/// - `depth`: the monocular depth, `width*height` values, same validity rule;
/// - `depth_kind`: `DGOR_DEPTH` (0) when `depth` holds depth up to scale and shift,
///   `DGOR_INVERSE_DEPTH` (1) when it holds inverse depth;
/// - `out_disparity`: receives the refined disparity in pixels (`width*height` values);
/// - `out_occlusion`: receives "stereo not trusted", `1 - W` in [0, 1] (`1 - M`, and 1 where the
///   stereo input is invalid; high at occlusions, not a calibrated occlusion probability), or NULL;
/// - `out_inverse_depth`: receives the refined inverse depth in disparity units, or NULL.
///
/// The outputs are written only when the call succeeds, after the inputs have been read, so an
/// output may be the same buffer as an input. The first frame of a size plans buffers for it
/// (slow); later frames of that size reuse them.
///
/// Returns `DGOR_OK` (0), `DGOR_ERROR_INPUT` (2: a NULL or misaligned pointer, a zero size,
/// `width*height` overflowing, a bad `depth_kind`, a map with no valid pixel) or
/// `DGOR_ERROR_DEVICE` (1: the frame exceeds the device's limits, a GPU failure, an internal
/// error), as the CLI's exit codes; `dgor_last_error()` says why. After an internal error the
/// refiner answers 1 to every further `dgor_refine`: free it.
///
/// A refiner may be used from one thread at a time; a concurrent call on the same refiner
/// fails with 2 rather than racing.
///
/// # Safety
/// `r` is NULL or a live refiner from `dgor_refiner_new`. Each non-NULL array points at at
/// least as many floats as listed above, valid for reading (inputs) or writing (outputs) for
/// the duration of the call.
#[no_mangle]
#[allow(clippy::too_many_arguments)] // one pointer per array keeps the C signature plain
pub unsafe extern "C" fn dgor_refine(
    r: *mut DgorRefiner,
    width: u32,
    height: u32,
    rgb: *const f32,
    disparity: *const f32,
    depth: *const f32,
    depth_kind: c_int,
    out_disparity: *mut f32,
    out_occlusion: *mut f32,
    out_inverse_depth: *mut f32,
) -> c_int {
    let done = guard("dgor_refine", || {
        if width == 0 || height == 0 {
            return Err(Failure::input(format!(
                "the frame is {width}x{height}; both sides must be at least 1"
            )));
        }
        // Checked arithmetic: the byte size of the largest array must fit an allocation
        // (isize::MAX), the precondition of `slice::from_raw_parts`.
        let too_large = || {
            Failure::input(format!(
                "a {width}x{height} frame overflows the address space (width*height*3 floats)"
            ))
        };
        let pixels =
            usize::try_from(u64::from(width) * u64::from(height)).map_err(|_| too_large())?;
        let rgb_len = pixels.checked_mul(3).ok_or_else(too_large)?;
        let rgb_bytes = rgb_len
            .checked_mul(std::mem::size_of::<f32>())
            .ok_or_else(too_large)?;
        if rgb_bytes > isize::MAX as usize {
            return Err(too_large());
        }
        let depth_kind = match depth_kind {
            DGOR_DEPTH => DepthKind::Depth,
            DGOR_INVERSE_DEPTH => DepthKind::InverseDepth,
            other => {
                return Err(Failure::input(format!(
                    "depth_kind is {other}; expected 0 (DGOR_DEPTH) or 1 (DGOR_INVERSE_DEPTH)"
                )))
            }
        };
        let rgb = check_buffer(rgb, "rgb", false)?.expect("required");
        let disparity = check_buffer(disparity, "disparity", false)?.expect("required");
        let depth = check_buffer(depth, "depth", false)?.expect("required");
        let out_disparity =
            check_buffer(out_disparity.cast_const(), "out_disparity", false)?.expect("required");
        let out_occlusion = check_buffer(out_occlusion.cast_const(), "out_occlusion", true)?;
        let out_inverse_depth =
            check_buffer(out_inverse_depth.cast_const(), "out_inverse_depth", true)?;
        if r.is_null() {
            return Err(Failure::input("r is NULL"));
        }
        // SAFETY: non-NULL and, by the caller's promise, a live refiner. Only the atomic state is
        // touched through this shared reference until the refiner is acquired.
        let state = unsafe { &(*r).state };
        let _busy = Busy::acquire(state)?;
        // SAFETY: `Busy` makes this the only call using the refiner, so the exclusive borrow of
        // its engine does not alias (the state is an atomic, read through its own field).
        let engine = unsafe { &mut (*r).refiner };

        let refined = {
            // SAFETY: each pointer is non-NULL and aligned (checked above), and the caller
            // promises `rgb_len` / `pixels` readable floats; the byte sizes fit isize (checked
            // above). The slices are dropped before any output is written.
            let frame = unsafe {
                Frame {
                    width: width as usize,
                    height: height as usize,
                    rgb: std::slice::from_raw_parts(rgb, rgb_len),
                    disparity: std::slice::from_raw_parts(disparity, pixels),
                    depth: std::slice::from_raw_parts(depth, pixels),
                    depth_kind,
                }
            };
            engine
                .refine(&frame)
                .map_err(|e| Failure::engine("refining", e))?
        };
        let outputs = [
            (Some(out_disparity), &refined.refined_disparity),
            (out_occlusion, &refined.occlusion),
            (out_inverse_depth, &refined.refined_inverse_depth),
        ];
        for (target, values) in outputs {
            let Some(target) = target else { continue };
            assert_eq!(
                values.len(),
                pixels,
                "the engine returns width*height values"
            );
            // SAFETY: the target is non-NULL and aligned (checked above) and the caller promises
            // `pixels` writable floats; `values` is our own allocation, so the two do not
            // overlap, and no slice of the caller's memory is alive any more.
            unsafe { std::ptr::copy_nonoverlapping(values.as_ptr(), target.cast_mut(), pixels) };
        }
        Ok(())
    });
    match done {
        Ok(()) => DGOR_OK,
        Err(status) => status,
    }
}

/// Frees a refiner and its device. NULL is a no-op.
///
/// Must not run while another thread uses `r`; `r` is invalid afterwards.
///
/// # Safety
/// `r` is NULL or a live refiner from `dgor_refiner_new`, freed at most once.
#[no_mangle]
pub unsafe extern "C" fn dgor_refiner_free(r: *mut DgorRefiner) {
    let _ = guard("dgor_refiner_free", || {
        if !r.is_null() {
            // SAFETY: `r` came from `Box::into_raw` in `dgor_refiner_new` and the caller frees
            // it once.
            drop(unsafe { Box::from_raw(r) });
        }
        Ok(())
    });
}
