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
    BandOptions, ConvAlgorithm, DepthKind, ModelConfig, Refiner, RefinerOptions, Size, Weights,
};

fn refiner(bands: BandOptions, weights: &Weights) -> Option<Refiner> {
    let ctx = gpu()?;
    let conv_algorithm = if supports_tiled(&ctx.device) {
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
