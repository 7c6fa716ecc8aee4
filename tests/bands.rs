//! Row-band processing of the OPM equals whole-frame processing, and plans stay within the
//! documented memory bound.
//!
//! The exactness checks run a per-pixel kernel (`Tiled`, or `Direct` without subgroups): a
//! Winograd tile starts at its band's first row, so bands change its rounding; Winograd bands
//! are held to the engine tolerance in tests/variants.rs.

mod common;

use common::random_frame::{max_abs_diff, RandomFrame};
use common::{gpu, report};
use dgor_gpu::low_level::supports_tiled;
use dgor_gpu::{
    cpu, BandOptions, ConvAlgorithm, DepthKind, ModelConfig, Refiner, RefinerOptions, Size, Weights,
};

fn refiner(bands: BandOptions, weights: &Weights) -> Option<Refiner> {
    let ctx = gpu()?;
    let conv_algorithm = if supports_tiled(&ctx.device, &ctx.queue) {
        ConvAlgorithm::Tiled
    } else {
        ConvAlgorithm::Direct
    };
    let options = RefinerOptions {
        bands,
        conv_algorithm,
        ..Default::default()
    };
    Some(Refiner::new(&ctx.device, &ctx.queue, weights, options).expect("refiner"))
}

#[test]
fn small_bands_equal_whole_frame() {
    let weights = Weights::random(ModelConfig::default(), 11);
    let Some(mut whole) = refiner(BandOptions::default(), &weights) else {
        return;
    };
    for (w, h) in [(37, 50), (23, 61), (16, 9)] {
        let data = RandomFrame::new(w, h, (w * h) as u64);
        let frame = data.frame(DepthKind::Depth);
        let reference = whole.refine(&frame).expect("whole frame");
        assert_eq!(
            whole.plan().unwrap().band_count,
            1,
            "reference must be one band"
        );
        for rows in [1, 3, 5, 8] {
            let mut banded = refiner(
                BandOptions {
                    max_band_rows: Some(rows),
                    ..Default::default()
                },
                &weights,
            )
            .unwrap();
            let out = banded.refine(&frame).expect("banded");
            let plan = banded.plan().unwrap();
            let e_disp = max_abs_diff(&out.refined_disparity, &reference.refined_disparity);
            let e_occ = max_abs_diff(&out.occlusion, &reference.occlusion);
            let e_inv = max_abs_diff(&out.refined_inverse_depth, &reference.refined_inverse_depth);
            report(&format!(
                "bands {w}×{h}, {rows} rows/band ({} bands): disparity {e_disp:.2e} occlusion {e_occ:.2e} inverse depth {e_inv:.2e}",
                plan.band_count
            ));
            assert!(plan.band_count > 1);
            let worst = e_disp.max(e_occ).max(e_inv);
            assert!(
                worst <= 1e-4,
                "{w}×{h} with {rows}-row bands differs by {worst:e} > 1e-4"
            );
        }
    }
}

#[test]
fn band_size_follows_the_byte_limit() {
    let weights = Weights::random(ModelConfig::default(), 1);
    // 128 channels × 16 canvas columns × 4 bytes = 8 KiB per row; 20 rows fit 160 KiB, and the
    // 2 × 6 halo rows leave 8 output rows per band.
    let Some(mut r) = refiner(
        BandOptions {
            max_band_bytes: Some(160 * 1024),
            ..Default::default()
        },
        &weights,
    ) else {
        return;
    };
    let data = RandomFrame::new(16, 40, 3);
    r.refine(&data.frame(DepthKind::Depth)).expect("refine");
    let plan = r.plan().unwrap();
    assert_eq!((plan.band_rows, plan.band_count), (8, 5));
}

/// Row windows of the whole-canvas buffers (the packed frame, the DRM's activations, K/B; forced
/// here by `max_window_bytes`, at 4K by the 128 MiB binding limit) change no bit of the output,
/// and the output stays within the engine tolerance of the CPU reference (1e-3 px, 1e-4
/// occlusion).
#[test]
fn row_windows_equal_whole_buffers_bit_for_bit() {
    let weights = Weights::random(ModelConfig::default(), 12);
    let Some(mut whole) = refiner(BandOptions::default(), &weights) else {
        return;
    };
    for (w, h) in [(37, 50), (23, 61), (64, 20)] {
        let data = RandomFrame::new(w, h, (w * h) as u64 + 1);
        let frame = data.frame(DepthKind::Depth);
        let reference = whole.refine(&frame).expect("whole buffers");
        let whole_dispatches = whole.plan().unwrap().dispatches;
        let oracle = cpu::refine(&weights, &frame).expect("cpu refine");
        let canvas_row = 32 * w.next_multiple_of(4) as u64;
        // A band of 2 rows makes block 0 read 2 + 2·6 + 2 rows of the packed frame.
        for (window_rows, band_rows) in [(16, 2), (23, 3)] {
            let options = BandOptions {
                max_band_rows: Some(band_rows),
                max_window_bytes: Some(window_rows * canvas_row),
                ..Default::default()
            };
            let banded = refiner(
                BandOptions {
                    max_window_bytes: None,
                    ..options
                },
                &weights,
            )
            .unwrap()
            .prepare(Size::new(w, h), DepthKind::Depth)
            .expect("bands only");
            let mut windowed = refiner(options, &weights).unwrap();
            let out = windowed.refine(&frame).expect("row windows");
            let plan = windowed.plan().unwrap();
            let same = [
                max_abs_diff(&out.refined_disparity, &reference.refined_disparity),
                max_abs_diff(&out.occlusion, &reference.occlusion),
                max_abs_diff(&out.refined_inverse_depth, &reference.refined_inverse_depth),
            ];
            let e_disp = max_abs_diff(&out.refined_disparity, &oracle.refined_disparity);
            let e_occ = max_abs_diff(&out.occlusion, &oracle.occlusion);
            let e_inv = max_abs_diff(&out.refined_inverse_depth, &oracle.refined_inverse_depth);
            report(&format!(
                "windows {w}×{h}, ≤ {window_rows} canvas rows a binding, {band_rows}-row bands: {} dispatches (bands only: {}, whole: {whole_dispatches}); vs whole {same:?}; vs cpu disparity {e_disp:.2e} occlusion {e_occ:.2e} inverse depth {e_inv:.2e}",
                plan.dispatches, banded.dispatches
            ));
            // Windows split the whole-canvas stages when the canvas is taller than a window
            // (64×20 fits 23 rows whole: there the plan must be the bands-only one).
            if h.next_multiple_of(4) > window_rows as usize {
                assert!(
                    plan.dispatches > banded.dispatches,
                    "windows must split the whole-canvas stages"
                );
            } else {
                assert_eq!(
                    plan.dispatches, banded.dispatches,
                    "a canvas that fits is bound whole"
                );
            }
            assert_eq!(same, [0.0; 3], "{w}×{h}: windows changed the output");
            assert!(e_disp <= 1e-3, "{w}×{h}: disparity {e_disp:e} > 1e-3");
            assert!(e_occ <= 1e-4, "{w}×{h}: occlusion {e_occ:e} > 1e-4");
            assert!(e_inv <= 1e-3, "{w}×{h}: inverse depth {e_inv:e} > 1e-3");
        }
    }
}

/// The bound stated in ARCHITECTURE.md: 2 band buffers + the 2 Winograd scratch buffers +
/// 144 bytes per canvas pixel + 64 KiB.
fn memory_bound(band_limit: u64, canvas_pixels: u64) -> u64 {
    let scratch = band_limit.min(dgor_gpu::low_level::WINOGRAD_SCRATCH_BYTES);
    2 * band_limit + 2 * scratch + 144 * canvas_pixels + 64 * 1024
}

#[test]
fn full_hd_plan_stays_within_the_memory_bound() {
    let weights = Weights::random(ModelConfig::default(), 2);
    let Some(ctx) = gpu() else { return };
    let mut r = Refiner::new(&ctx.device, &ctx.queue, &weights, RefinerOptions::default()).unwrap();
    let plan = r
        .prepare(Size::new(1920, 1080), DepthKind::Depth)
        .expect("plan");
    let limits = ctx.device.limits();
    let band_limit = limits
        .max_storage_buffer_binding_size
        .min(limits.max_buffer_size);
    let bound = memory_bound(band_limit, plan.canvas.pixels());
    report(&format!(
        "1920×1080 plan: {} bands of {} rows, {:.1} MiB on the device (bound {:.1} MiB)",
        plan.band_count,
        plan.band_rows,
        plan.device_bytes as f64 / 1048576.0,
        bound as f64 / 1048576.0
    ));
    assert!(
        plan.band_count > 1,
        "a 1080p frame must not fit one 128 MiB band"
    );
    assert!(
        plan.device_bytes <= bound,
        "{} > {bound}",
        plan.device_bytes
    );
}

/// A full 1280×1024 frame on lavapipe's default limits (slow: ~1 min). `cargo test -- --ignored`.
#[test]
#[ignore]
fn full_resolution_frame_runs() {
    let weights = Weights::random(ModelConfig::default(), 3);
    let Some(mut r) = refiner(BandOptions::default(), &weights) else {
        return;
    };
    let data = RandomFrame::new(1280, 1024, 9);
    let t = std::time::Instant::now();
    let out = r
        .refine(&data.frame(DepthKind::Depth))
        .expect("1280×1024 refine");
    let plan = r.plan().unwrap();
    report(&format!(
        "1280×1024: {} bands of {} rows, {:.1} MiB, {:.1} s",
        plan.band_count,
        plan.band_rows,
        plan.device_bytes as f64 / 1048576.0,
        t.elapsed().as_secs_f64()
    ));
    assert!(out.refined_disparity.iter().all(|v| v.is_finite()));
}

/// A 3840×2160 frame on lavapipe's 128 MiB bindings: the packed frame (253 MiB) and conv6's
/// output (253 MiB) are bound in row windows (slow: minutes). `cargo test --release --test bands
/// -- --ignored a_4k_frame_refines`.
#[test]
#[ignore]
fn a_4k_frame_refines() {
    let weights = Weights::random(ModelConfig::default(), 4);
    let Some(ctx) = gpu() else { return };
    let mut r = Refiner::new(&ctx.device, &ctx.queue, &weights, RefinerOptions::default())
        .expect("refiner");
    let data = RandomFrame::new(3840, 2160, 10);
    let frame = data.frame(DepthKind::Depth);
    let t = std::time::Instant::now();
    let out = r.refine(&frame).expect("3840×2160 refine");
    let first = t.elapsed().as_secs_f64();
    let plan = r.plan().unwrap();
    let limits = ctx.device.limits();
    report(&format!(
        "3840×2160 ({:?}): {} bands of {} rows, {} dispatches, {:.1} MiB on the device (bound {:.1} MiB), bindings ≤ {} B; first frame {first:.1} s",
        plan.conv_algorithm,
        plan.band_count,
        plan.band_rows,
        plan.dispatches,
        plan.device_bytes as f64 / 1048576.0,
        memory_bound(limits.max_storage_buffer_binding_size.min(limits.max_buffer_size), plan.canvas.pixels()) as f64 / 1048576.0,
        limits.max_storage_buffer_binding_size,
    ));
    assert!(out.refined_disparity.iter().all(|v| v.is_finite()));
    assert!(out.occlusion.iter().all(|v| (0.0..=1.0).contains(v)));
}

/// The fill fit (MODEL.md §4.4) sums its moments per fusion chunk: with row windows that
/// split the fusion, the fit and the outputs must still match the CPU reference (and the whole
/// frame, up to the order of the f32 sums), on a dense frame where the fit runs.
#[test]
fn row_windows_keep_the_fill_fit() {
    let weights = common::filled_weights();
    let Some(mut whole) = refiner(BandOptions::default(), &weights) else {
        return;
    };
    let (w, h) = (41, 57);
    let mut data = RandomFrame::new(w, h, 57).with_correlated_depth(0.02, 0.3, 58);
    for v in data.disparity.iter_mut() {
        if !(v.is_finite() && *v > 0.0) {
            *v = 20.0; // dense stereo: the fit's gate opens
        }
    }
    let frame = data.frame(DepthKind::Depth);
    let oracle = cpu::trace(&weights, &frame).expect("cpu trace");
    assert_ne!(
        oracle.fill_fit,
        dgor_gpu::preprocess::DepthFit::IDENTITY,
        "the fill fit must run on this frame"
    );
    let reference = whole.refine(&frame).expect("whole frame");
    let canvas_row = 32 * w.next_multiple_of(4) as u64;
    let options = BandOptions {
        max_band_rows: Some(2),
        max_window_bytes: Some(16 * canvas_row),
        ..Default::default()
    };
    let mut windowed = refiner(options, &weights).unwrap();
    let out = windowed.refine(&frame).expect("row windows");
    // ALIGN_PASSES × (a moments dispatch per fusion chunk + one solve) more than without §4.4
    let without = refiner(options, &common::aligned_weights())
        .unwrap()
        .prepare(Size::new(w, h), DepthKind::Depth)
        .expect("plan without the fill fit");
    let fill_dispatches = windowed.plan().unwrap().dispatches - without.dispatches;
    report(&format!(
        "fill fit {w}×{h}, 16-row windows: {fill_dispatches} fill-fit dispatches"
    ));
    assert!(
        fill_dispatches > 4 * 2,
        "the windows must split the fill fit into chunks"
    );
    for (name, got, whole_frame, cpu) in [
        (
            "disparity",
            &out.refined_disparity,
            &reference.refined_disparity,
            &oracle.refined.refined_disparity,
        ),
        (
            "inverse depth",
            &out.refined_inverse_depth,
            &reference.refined_inverse_depth,
            &oracle.refined.refined_inverse_depth,
        ),
    ] {
        let (e_whole, e_cpu) = (max_abs_diff(got, whole_frame), max_abs_diff(got, cpu));
        let e_ref = max_abs_diff(whole_frame, cpu);
        report(&format!(
            "fill fit {w}×{h}, 16-row windows: {name} vs whole {e_whole:.2e}, vs cpu {e_cpu:.2e} (whole vs cpu {e_ref:.2e})"
        ));
        assert!(
            e_cpu <= 1e-3 && e_ref <= 1e-3,
            "{name}: {e_cpu:e} / {e_ref:e} > 1e-3"
        );
        assert!(
            e_whole <= 1e-4,
            "{name}: windows moved the fit by {e_whole:e}"
        );
    }
}
