//! The C entry points called as C calls them: status codes and messages of every input error,
//! the thread-locality of `dgor_last_error`, the panic guard, and (with an adapter) frames
//! refined through the API equal to the engine's own result.

use std::ffi::{c_int, CStr, CString};
use std::ptr::{null, null_mut};
use std::sync::{Mutex, OnceLock};

use dgor_gpu::{
    create_device, AdapterSelection, DepthKind, Frame, Precision, Refined, Refiner, RefinerOptions,
};

use crate::boundary::{guard, Failure};
use crate::*;

fn last_error() -> String {
    // SAFETY: `dgor_last_error` never returns NULL and the string lives until the next call.
    unsafe { CStr::from_ptr(dgor_last_error()) }
        .to_str()
        .expect("messages are UTF-8")
        .to_owned()
}

/// A small frame with a few invalid pixels, from a fixed-seed generator.
struct TestFrame {
    width: u32,
    height: u32,
    rgb: Vec<f32>,
    disparity: Vec<f32>,
    depth: Vec<f32>,
}

impl TestFrame {
    /// The same frame as the engine takes it.
    fn engine_frame(&self, depth_kind: DepthKind) -> Frame<'_> {
        Frame {
            width: self.width as usize,
            height: self.height as usize,
            rgb: &self.rgb,
            disparity: &self.disparity,
            depth: &self.depth,
            depth_kind,
        }
    }

    fn new(width: u32, height: u32) -> Self {
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        let mut uniform = move || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        let pixels = (width * height) as usize;
        let rgb = (0..pixels * 3).map(|_| uniform()).collect();
        let disparity = (0..pixels)
            .map(|i| {
                if i % 17 == 3 {
                    f32::NAN
                } else {
                    5.0 + 35.0 * uniform()
                }
            })
            .collect();
        let depth = (0..pixels)
            .map(|i| {
                if i % 23 == 5 {
                    0.0
                } else {
                    50.0 + 50.0 * uniform()
                }
            })
            .collect();
        Self {
            width,
            height,
            rgb,
            disparity,
            depth,
        }
    }

    fn pixels(&self) -> usize {
        (self.width * self.height) as usize
    }

    /// Calls `dgor_refine` with this frame and the given refiner and depth kind.
    fn refine(&self, r: *mut DgorRefiner, depth_kind: c_int, outputs: [*mut f32; 3]) -> c_int {
        // SAFETY: the arrays have the lengths `dgor_refine` reads; outputs are the caller's.
        unsafe {
            dgor_refine(
                r,
                self.width,
                self.height,
                self.rgb.as_ptr(),
                self.disparity.as_ptr(),
                self.depth.as_ptr(),
                depth_kind,
                outputs[0],
                outputs[1],
                outputs[2],
            )
        }
    }
}

/// Calls `dgor_refine` on a NULL refiner with one argument changed; returns status and message.
fn refine_args_error(
    width: u32,
    height: u32,
    change: impl FnOnce(&mut [*const f32; 3], &mut [*mut f32; 3], &mut c_int),
) -> (c_int, String) {
    let frame = TestFrame::new(4, 3);
    let mut out = vec![0.0f32; frame.pixels() * 3];
    let mut inputs = [
        frame.rgb.as_ptr(),
        frame.disparity.as_ptr(),
        frame.depth.as_ptr(),
    ];
    let base = out.as_mut_ptr();
    // SAFETY: offsets within `out`, which holds three maps.
    let mut outputs = unsafe { [base, base.add(frame.pixels()), base.add(2 * frame.pixels())] };
    let mut depth_kind = DGOR_DEPTH;
    change(&mut inputs, &mut outputs, &mut depth_kind);
    // SAFETY: every pointer is NULL, misaligned on purpose, or valid for a 4×3 frame; the
    // argument checks run before any is dereferenced.
    let status = unsafe {
        dgor_refine(
            null_mut(),
            width,
            height,
            inputs[0],
            inputs[1],
            inputs[2],
            depth_kind,
            outputs[0],
            outputs[1],
            outputs[2],
        )
    };
    (status, last_error())
}

#[test]
fn version_is_the_crates() {
    // SAFETY: a static NUL-terminated string.
    let version = unsafe { CStr::from_ptr(dgor_version()) };
    assert_eq!(version.to_str(), Ok(env!("CARGO_PKG_VERSION")));
}

#[test]
fn bad_refine_arguments_are_input_errors_with_a_message() {
    type Change = Box<dyn FnOnce(&mut [*const f32; 3], &mut [*mut f32; 3], &mut c_int)>;
    let cases: Vec<(&str, u32, u32, Change, &str)> = vec![
        (
            "NULL refiner",
            4,
            3,
            Box::new(|_, _, _| {}),
            "dgor_refine: r is NULL",
        ),
        (
            "zero width",
            0,
            3,
            Box::new(|_, _, _| {}),
            "0x3; both sides must be at least 1",
        ),
        (
            "zero height",
            4,
            0,
            Box::new(|_, _, _| {}),
            "4x0; both sides must be at least 1",
        ),
        (
            "overflowing size",
            u32::MAX,
            u32::MAX,
            Box::new(|_, _, _| {}),
            "overflows the address space",
        ),
        (
            "NULL rgb",
            4,
            3,
            Box::new(|i, _, _| i[0] = null()),
            "rgb is NULL",
        ),
        (
            "NULL disparity",
            4,
            3,
            Box::new(|i, _, _| i[1] = null()),
            "disparity is NULL",
        ),
        (
            "NULL depth",
            4,
            3,
            Box::new(|i, _, _| i[2] = null()),
            "depth is NULL",
        ),
        (
            "NULL out_disparity",
            4,
            3,
            Box::new(|_, o, _| o[0] = null_mut()),
            "out_disparity is NULL",
        ),
        (
            "misaligned rgb",
            4,
            3,
            Box::new(|i, _, _| i[0] = i[0].cast::<u8>().wrapping_add(1).cast()),
            "rgb (0x",
        ),
        (
            "misaligned out_occlusion",
            4,
            3,
            Box::new(|_, o, _| o[1] = o[1].cast::<u8>().wrapping_add(2).cast()),
            "not aligned for float",
        ),
        (
            "depth_kind 2",
            4,
            3,
            Box::new(|_, _, k| *k = 2),
            "depth_kind is 2; expected 0 (DGOR_DEPTH) or 1 (DGOR_INVERSE_DEPTH)",
        ),
        (
            "depth_kind -1",
            4,
            3,
            Box::new(|_, _, k| *k = -1),
            "depth_kind is -1",
        ),
    ];
    for (name, width, height, change, expected) in cases {
        let (status, message) = refine_args_error(width, height, change);
        assert_eq!(
            status, DGOR_ERROR_INPUT,
            "{name}: status (message: {message})"
        );
        assert!(
            message.contains(expected) && message.starts_with("dgor_refine: "),
            "{name}: message {message:?} should contain {expected:?}"
        );
    }
}

#[test]
fn nullable_outputs_may_be_null() {
    // With NULL occlusion and inverse depth only the refiner is missing.
    let (status, message) = refine_args_error(4, 3, |_, o, _| {
        o[1] = null_mut();
        o[2] = null_mut();
    });
    assert_eq!(
        (status, message.as_str()),
        (DGOR_ERROR_INPUT, "dgor_refine: r is NULL")
    );
}

#[test]
fn a_missing_weights_file_gives_null_and_names_the_file() {
    let path = CString::new("/nonexistent/dgor-weights.safetensors").unwrap();
    // SAFETY: a valid C string and NULL.
    let r = unsafe { dgor_refiner_new(path.as_ptr(), null()) };
    assert!(r.is_null());
    assert_eq!(
        dgor_last_status(),
        DGOR_ERROR_INPUT,
        "a bad checkpoint is an input error"
    );
    let message = last_error();
    assert!(
        message.starts_with("dgor_refiner_new: loading the weights")
            && message.contains("/nonexistent/dgor-weights.safetensors"),
        "{message}"
    );
}

#[test]
fn a_corrupt_weights_file_gives_null_and_says_why() {
    let file = tempfile::NamedTempFile::new().unwrap();
    std::fs::write(file.path(), b"not a checkpoint at all").unwrap();
    let path = CString::new(file.path().to_str().unwrap()).unwrap();
    // SAFETY: a valid C string and NULL.
    let r = unsafe { dgor_refiner_new(path.as_ptr(), null()) };
    assert!(r.is_null());
    assert_eq!(dgor_last_status(), DGOR_ERROR_INPUT);
    let message = last_error();
    assert!(
        message.contains(file.path().to_str().unwrap()) && message.contains("safetensors"),
        "{message}"
    );
}

#[test]
fn a_non_utf8_adapter_name_is_an_input_error() {
    let adapter = CString::new(vec![0xffu8, 0xfe]).unwrap();
    // SAFETY: NULL and a valid (non-UTF-8) C string.
    let r = unsafe { dgor_refiner_new(null(), adapter.as_ptr()) };
    assert!(r.is_null());
    assert_eq!(last_error(), "dgor_refiner_new: adapter is not valid UTF-8");
}

#[test]
fn a_bad_precision_gives_null_and_an_input_error_before_the_weights_are_read() {
    let path = CString::new("/nonexistent/dgor-weights.safetensors").unwrap();
    for precision in [2, -1, c_int::MAX] {
        // SAFETY: a valid C string and NULL.
        let r = unsafe { dgor_refiner_new_with_precision(path.as_ptr(), null(), precision) };
        assert!(r.is_null());
        assert_eq!(dgor_last_status(), DGOR_ERROR_INPUT);
        assert_eq!(
            last_error(),
            format!(
                "dgor_refiner_new_with_precision: precision is {precision}; expected 0 \
                 (DGOR_PRECISION_F32) or 1 (DGOR_PRECISION_F16)"
            )
        );
    }
    // A good precision goes on to the weights, which name the function that failed.
    // SAFETY: as above.
    let r = unsafe { dgor_refiner_new_with_precision(path.as_ptr(), null(), DGOR_PRECISION_F16) };
    assert!(r.is_null());
    let message = last_error();
    assert!(
        message.starts_with("dgor_refiner_new_with_precision: loading the weights"),
        "{message}"
    );
}

#[test]
fn null_refiner_in_the_other_calls() {
    // SAFETY: NULL is allowed and answered with an error (adapter, precision, fallback) or
    // nothing (free).
    unsafe {
        assert!(dgor_refiner_adapter(null()).is_null());
        assert_eq!(last_error(), "dgor_refiner_adapter: r is NULL");
        assert_eq!(dgor_refiner_precision(null()), -1);
        assert_eq!(last_error(), "dgor_refiner_precision: r is NULL");
        assert_eq!(dgor_last_status(), DGOR_ERROR_INPUT);
        assert!(dgor_refiner_precision_fallback(null()).is_null());
        assert_eq!(last_error(), "dgor_refiner_precision_fallback: r is NULL");
        dgor_refiner_free(null_mut());
    }
    assert_eq!(
        last_error(),
        "",
        "a call that succeeds clears the last error"
    );
    assert_eq!(dgor_last_status(), DGOR_OK);
}

#[test]
fn last_error_is_thread_local() {
    let (status, main_message) = refine_args_error(0, 3, |_, _, _| {});
    assert_eq!(status, DGOR_ERROR_INPUT);
    let other = std::thread::spawn(|| {
        let fresh = (last_error(), dgor_last_status());
        let (_, own) = refine_args_error(4, 3, |_, _, k| *k = 9);
        (fresh, own)
    })
    .join()
    .unwrap();
    assert_eq!(
        other.0,
        (String::new(), DGOR_OK),
        "a new thread starts without an error"
    );
    assert!(other.1.contains("depth_kind is 9"), "{}", other.1);
    assert_eq!(
        last_error(),
        main_message,
        "the other thread's failure stays there"
    );
    assert_eq!(dgor_last_status(), DGOR_ERROR_INPUT);
}

#[test]
fn a_panic_becomes_a_device_error_with_a_message() {
    let status = guard("dgor_test", || -> Result<(), Failure> { panic!("boom") });
    assert_eq!(status, Err(DGOR_ERROR_DEVICE));
    assert_eq!(dgor_last_status(), DGOR_ERROR_DEVICE);
    assert_eq!(last_error(), "dgor_test: internal error (panic): boom");
    let status = guard("dgor_test", || -> Result<(), Failure> {
        panic!("{} formatted", 42)
    });
    assert_eq!(status, Err(DGOR_ERROR_DEVICE));
    assert_eq!(
        last_error(),
        "dgor_test: internal error (panic): 42 formatted"
    );
}

#[test]
fn a_refiner_is_busy_during_a_call_and_poisoned_after_a_panic() {
    let state = AtomicU8::new(IDLE);
    {
        let _busy = Busy::acquire(&state).unwrap();
        let second = Busy::acquire(&state)
            .err()
            .expect("a second user is refused");
        assert_eq!(second.status, DGOR_ERROR_INPUT);
        assert!(
            second.message.contains("in use by another thread"),
            "{}",
            second.message
        );
    }
    assert_eq!(state.load(Ordering::Relaxed), IDLE);
    let _ = std::panic::catch_unwind(|| {
        let _busy = Busy::acquire(&state).unwrap();
        panic!("inside a call");
    });
    let after = Busy::acquire(&state).err().expect("poisoned");
    assert_eq!(after.status, DGOR_ERROR_DEVICE);
    assert!(after.message.contains("free it"), "{}", after.message);
}

/// A refiner pointer shared by the GPU tests (one pipeline compile per test binary).
struct Shared(*mut DgorRefiner);
// SAFETY: a DgorRefiner may move between threads; the Mutex gives one thread at a time.
unsafe impl Send for Shared {}

/// The API's refiner on the default adapter, or `None` (skip) without one unless
/// `DGOR_REQUIRE_GPU=1` (CI), where a missing adapter fails the test.
fn shared_refiner() -> Option<&'static Mutex<Shared>> {
    static REFINER: OnceLock<Option<Mutex<Shared>>> = OnceLock::new();
    REFINER
        .get_or_init(|| {
            // SAFETY: NULL weights and adapter select the defaults.
            let r = unsafe { dgor_refiner_new(null(), null()) };
            if r.is_null() {
                let message = last_error();
                if std::env::var("DGOR_REQUIRE_GPU").is_ok_and(|v| v == "1") {
                    panic!("DGOR_REQUIRE_GPU=1 but dgor_refiner_new failed: {message}");
                }
                eprintln!("SKIPPING GPU test: {message}");
                return None;
            }
            Some(Mutex::new(Shared(r)))
        })
        .as_ref()
}

#[test]
fn api_output_equals_the_engine_bit_for_bit() {
    let Some(shared) = shared_refiner() else {
        return;
    };
    // Held to the end: the refiner serves one call at a time, so the GPU tests take turns.
    let held = shared.lock().unwrap();
    let r = held.0;
    // SAFETY: a live refiner; its name lives as long.
    let adapter = unsafe { CStr::from_ptr(dgor_refiner_adapter(r)) };
    assert!(!adapter.to_bytes().is_empty());
    assert_eq!(last_error(), "");

    let context = create_device(&AdapterSelection::Auto).expect("the API found an adapter");
    let weights = dgor_gpu::default_weights::default_weights().unwrap();
    let mut engine = Refiner::new(
        &context.device,
        &context.queue,
        &weights,
        RefinerOptions::default(),
    )
    .unwrap();
    for (frame, kind, engine_kind) in [
        (TestFrame::new(19, 11), DGOR_DEPTH, DepthKind::Depth),
        (
            TestFrame::new(8, 5),
            DGOR_INVERSE_DEPTH,
            DepthKind::InverseDepth,
        ),
    ] {
        let n = frame.pixels();
        let expected = engine.refine(&frame.engine_frame(engine_kind)).unwrap();
        let mut out = [vec![f32::NAN; n], vec![f32::NAN; n], vec![f32::NAN; n]];
        let pointers = out.each_mut().map(|o| o.as_mut_ptr());
        let status = frame.refine(r, kind, pointers);
        assert_eq!(status, DGOR_OK, "{}", last_error());
        assert_eq!(last_error(), "");
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(
            bits(&out[0]),
            bits(&expected.refined_disparity),
            "refined disparity"
        );
        assert_eq!(bits(&out[1]), bits(&expected.occlusion), "occlusion");
        assert_eq!(
            bits(&out[2]),
            bits(&expected.refined_inverse_depth),
            "inverse depth"
        );

        // NULL optional outputs: the disparity alone, unchanged.
        let mut alone = vec![f32::NAN; n];
        let status = frame.refine(r, kind, [alone.as_mut_ptr(), null_mut(), null_mut()]);
        assert_eq!(status, DGOR_OK, "{}", last_error());
        assert_eq!(
            bits(&alone),
            bits(&expected.refined_disparity),
            "disparity alone"
        );

        // In place: the refined disparity over the input disparity.
        let mut in_place = TestFrame::new(frame.width, frame.height);
        assert_eq!(bits(&in_place.disparity), bits(&frame.disparity));
        let target = in_place.disparity.as_mut_ptr();
        let status = in_place.refine(r, kind, [target, null_mut(), null_mut()]);
        assert_eq!(status, DGOR_OK, "{}", last_error());
        assert_eq!(
            bits(&in_place.disparity),
            bits(&expected.refined_disparity),
            "in place"
        );
    }
}

#[test]
fn engine_input_errors_keep_their_status() {
    let Some(shared) = shared_refiner() else {
        return;
    };
    // Held to the end: the refiner serves one call at a time, so the GPU tests take turns.
    let held = shared.lock().unwrap();
    let r = held.0;
    let mut frame = TestFrame::new(6, 4);
    frame.disparity.fill(f32::NAN);
    let mut out = vec![0.0f32; frame.pixels()];
    let status = frame.refine(r, DGOR_DEPTH, [out.as_mut_ptr(), null_mut(), null_mut()]);
    let message = last_error();
    assert_eq!(status, DGOR_ERROR_INPUT, "{message}");
    assert!(
        message.starts_with("dgor_refine: refining: ") && message.contains("no valid pixel"),
        "{message}"
    );
    assert!(
        out.iter().all(|&v| v == 0.0),
        "a failed call writes no output"
    );
}

#[test]
fn an_unknown_adapter_gives_null_and_a_device_error_message() {
    let adapter = CString::new("no-such-adapter-anywhere").unwrap();
    // SAFETY: NULL and a valid C string.
    let r = unsafe { dgor_refiner_new(null(), adapter.as_ptr()) };
    assert!(r.is_null());
    assert_eq!(
        dgor_last_status(),
        DGOR_ERROR_DEVICE,
        "no adapter is a device error"
    );
    let message = last_error();
    assert!(
        message.starts_with("dgor_refiner_new: opening the device: no usable Vulkan adapter"),
        "{message}"
    );
}

/// Max |Δ| allowed between the f16 and the f32 refined disparity and inverse depth (px): the
/// tolerance of tests/precision_f16.rs on the golden fixtures, with a mean a tenth of it.
const F16_MAX: f64 = 0.1;
/// Max |Δ| allowed between f16's and f32's occlusion (1 − W, in [0, 1]).
const F16_OCCLUSION_MAX: f64 = 5e-3;

/// Max and mean |a − b| over the pixels where both are finite.
fn errors(a: &[f32], b: &[f32]) -> (f64, f64) {
    let (mut max, mut sum, mut n) = (0.0f64, 0.0, 0usize);
    for (&x, &y) in a.iter().zip(b) {
        if x.is_finite() && y.is_finite() {
            let e = (f64::from(x) - f64::from(y)).abs();
            max = max.max(e);
            sum += e;
            n += 1;
        }
    }
    (max, sum / n.max(1) as f64)
}

/// The three maps of `dgor_refine` on `r`.
fn refine_through_the_api(r: *mut DgorRefiner, frame: &TestFrame, kind: c_int) -> [Vec<f32>; 3] {
    let n = frame.pixels();
    let mut out = [vec![f32::NAN; n], vec![f32::NAN; n], vec![f32::NAN; n]];
    let status = frame.refine(r, kind, out.each_mut().map(|o| o.as_mut_ptr()));
    assert_eq!(status, DGOR_OK, "{}", last_error());
    out
}

/// The precision and the fallback reason the API reports for `r`.
fn reported_precision(r: *mut DgorRefiner) -> (c_int, String) {
    // SAFETY: a live refiner; the reason lives as long.
    unsafe {
        let precision = dgor_refiner_precision(r);
        let why = CStr::from_ptr(dgor_refiner_precision_fallback(r));
        (precision, why.to_str().expect("UTF-8").to_owned())
    }
}

#[test]
fn f16_runs_as_the_engine_runs_it_and_close_to_f32() {
    let Some(shared) = shared_refiner() else {
        return;
    };
    let held = shared.lock().unwrap();
    let r32 = held.0;
    assert_eq!(reported_precision(r32), (DGOR_PRECISION_F32, String::new()));
    // SAFETY: NULL weights and adapter select the defaults.
    let r16 = unsafe { dgor_refiner_new_with_precision(null(), null(), DGOR_PRECISION_F16) };
    assert!(!r16.is_null(), "{}", last_error());

    let context = create_device(&AdapterSelection::Auto).expect("the API found an adapter");
    let weights = dgor_gpu::default_weights::default_weights().unwrap();
    let options = RefinerOptions {
        precision: Precision::F16,
        ..RefinerOptions::default()
    };
    let mut engine = Refiner::new(&context.device, &context.queue, &weights, options).unwrap();
    let runs_f16 = engine.precision() == Precision::F16;
    let expected = if runs_f16 {
        DGOR_PRECISION_F16
    } else {
        DGOR_PRECISION_F32
    };
    let why = engine.precision_fallback().unwrap_or_default().to_owned();
    assert_eq!(reported_precision(r16), (expected, why.clone()));
    assert_eq!(why.is_empty(), runs_f16, "a reason exactly where f32 runs");
    eprintln!("f16 asked, {} runs (fallback: {why:?})", engine.precision());

    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    for (frame, kind, engine_kind) in [
        (TestFrame::new(19, 11), DGOR_DEPTH, DepthKind::Depth),
        (
            TestFrame::new(48, 32),
            DGOR_INVERSE_DEPTH,
            DepthKind::InverseDepth,
        ),
    ] {
        let f16 = refine_through_the_api(r16, &frame, kind);
        let f32 = refine_through_the_api(r32, &frame, kind);
        let reference: Refined = engine.refine(&frame.engine_frame(engine_kind)).unwrap();
        let engine_maps = [
            &reference.refined_disparity,
            &reference.occlusion,
            &reference.refined_inverse_depth,
        ];
        let names = ["refined disparity", "occlusion", "inverse depth"];
        let size = format!("{}x{}", frame.width, frame.height);
        for ((name, ours), (theirs, engine_map)) in
            names.iter().zip(&f16).zip(f32.iter().zip(engine_maps))
        {
            assert_eq!(
                bits(ours),
                bits(engine_map),
                "{size} {name}: the engine's f16"
            );
            let (max, mean) = errors(ours, theirs);
            eprintln!("{size} {name}: f16 vs f32 max |Δ| {max:.3e} mean {mean:.3e}");
            let tol = if *name == "occlusion" {
                F16_OCCLUSION_MAX
            } else {
                F16_MAX
            };
            assert!(
                max <= tol && mean <= tol / 10.0,
                "{size} {name}: f16 vs f32 max {max:e} mean {mean:e}, tolerance {tol:e}"
            );
        }
        assert_eq!(
            bits(&f16[0]) != bits(&f32[0]),
            runs_f16,
            "{size}: f16's bits differ from f32's exactly where f16 runs"
        );
    }
    // SAFETY: created above, freed once.
    unsafe { dgor_refiner_free(r16) };
}
