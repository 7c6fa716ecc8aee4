//! The GPU engine against the CPU reference on random sizes (1..=97 per side) and random weights.
//!
//! Tolerances: ≤ 1e-4 on occlusion; ≤ 1e-3 px on refined disparity and refined inverse depth,
//! or 128 f32 ulps of the largest refined value where random weights push it into the hundreds
//! (`random_frame::random_tolerance`).
//! `PROPTEST_CASES` raises the number of cases (default 10 here, to keep CI short).

mod common;

use common::random_frame::{max_abs_diff, random_tolerance, RandomFrame, DEFAULT_ULPS};
use common::{gpu, report};
use dgor_gpu::preprocess::DepthFit;
use dgor_gpu::{cpu, DepthAlignment, DepthKind, ModelConfig, Refiner, RefinerOptions, Weights};
use proptest::prelude::*;

fn check(
    refiner: &mut Refiner,
    width: usize,
    height: usize,
    seed: u64,
    inverse: bool,
) -> Result<(), TestCaseError> {
    let weights = Weights::random(ModelConfig::default(), seed);
    refiner.set_weights(&weights).expect("upload weights");
    let data = RandomFrame::new(width, height, seed);
    let kind = if inverse {
        DepthKind::InverseDepth
    } else {
        DepthKind::Depth
    };
    let frame = data.frame(kind);
    let gpu = refiner.refine(&frame).expect("gpu refine");
    let reference = cpu::refine(&weights, &frame).expect("cpu refine");
    let e_disp = max_abs_diff(&gpu.refined_disparity, &reference.refined_disparity);
    let e_occ = max_abs_diff(&gpu.occlusion, &reference.occlusion);
    let e_inv = max_abs_diff(&gpu.refined_inverse_depth, &reference.refined_inverse_depth);
    let tol_disp = random_tolerance(&reference.refined_disparity, DEFAULT_ULPS);
    let tol_inv = random_tolerance(&reference.refined_inverse_depth, DEFAULT_ULPS);
    report(&format!(
        "gpu vs cpu {width}×{height} seed {seed} {kind:?}: disparity {e_disp:.2e} (tol {tol_disp:.1e}) occlusion {e_occ:.2e} inverse depth {e_inv:.2e} (tol {tol_inv:.1e})"
    ));
    prop_assert!(
        e_disp <= tol_disp,
        "refined disparity max|err| {e_disp:e} > {tol_disp:e} at {width}×{height}"
    );
    prop_assert!(
        e_occ <= 1e-4,
        "occlusion max|err| {e_occ:e} > 1e-4 at {width}×{height}"
    );
    prop_assert!(
        e_inv <= tol_inv,
        "refined inverse depth max|err| {e_inv:e} > {tol_inv:e} at {width}×{height}"
    );
    Ok(())
}

#[test]
fn gpu_matches_cpu_on_random_sizes_and_weights() {
    let Some(ctx) = gpu() else { return };
    let weights = Weights::random(ModelConfig::default(), 0);
    let refiner = std::cell::RefCell::new(
        Refiner::new(&ctx.device, &ctx.queue, &weights, RefinerOptions::default())
            .expect("refiner"),
    );
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(10);
    // A fixed seed keeps CI reproducible; PROPTEST_RNG_SEED explores other cases.
    let seed: u64 = std::env::var("PROPTEST_RNG_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20261212);
    let mut seed_bytes = [0u8; 32];
    seed_bytes[..8].copy_from_slice(&seed.to_le_bytes());
    let mut runner = proptest::test_runner::TestRunner::new_with_rng(
        ProptestConfig {
            cases,
            failure_persistence: None,
            ..ProptestConfig::default()
        },
        proptest::test_runner::TestRng::from_seed(
            proptest::test_runner::RngAlgorithm::ChaCha,
            &seed_bytes,
        ),
    );
    // The corners of the range always run; proptest picks the rest.
    for (w, h) in [(1, 1), (97, 97), (1, 97), (97, 2)] {
        check(
            &mut refiner.borrow_mut(),
            w,
            h,
            (w * 1000 + h) as u64,
            false,
        )
        .expect("corner case");
    }
    runner
        .run(
            &(1usize..=97, 1usize..=97, any::<u64>(), any::<bool>()),
            |(w, h, seed, inverse)| check(&mut refiner.borrow_mut(), w, h, seed, inverse),
        )
        .unwrap();
}

/// docs/MODEL.md §2 step 3b on the GPU (the six-moment reductions over several workgroups and
/// the fit in f32) against the CPU reference's f64 fit, through the whole network, on frames
/// of 1 to 3 reduction workgroups whose depth follows the disparity with outliers, and on a
/// frame whose depth is unrelated noise. Tolerances as above.
#[test]
fn depth_alignment_matches_cpu() {
    let Some(ctx) = gpu() else { return };
    let config = ModelConfig {
        depth_alignment: DepthAlignment::RobustAffine,
        ..ModelConfig::default()
    };
    let weights = Weights::random(config, 9);
    let mut refiner = Refiner::new(&ctx.device, &ctx.queue, &weights, RefinerOptions::default())
        .expect("refiner");
    let frames = [
        RandomFrame::new(64, 48, 1).with_correlated_depth(0.02, 0.1, 1),
        RandomFrame::new(131, 67, 2).with_correlated_depth(0.005, 0.3, 2),
        RandomFrame::new(33, 250, 3).with_correlated_depth(1.0, -1.0, 3),
        RandomFrame::new(50, 40, 4),
    ];
    for (n, data) in frames.iter().enumerate() {
        for kind in [DepthKind::Depth, DepthKind::InverseDepth] {
            let frame = data.frame(kind);
            let trace = cpu::trace(&weights, &frame).expect("cpu");
            let gpu = refiner.refine(&frame).expect("gpu");
            let reference = &trace.refined;
            let e_disp = max_abs_diff(&gpu.refined_disparity, &reference.refined_disparity);
            let e_occ = max_abs_diff(&gpu.occlusion, &reference.occlusion);
            let e_inv = max_abs_diff(&gpu.refined_inverse_depth, &reference.refined_inverse_depth);
            let fit = trace.depth_fit;
            let tol_disp = random_tolerance(&reference.refined_disparity, DEFAULT_ULPS);
            let tol_inv = random_tolerance(&reference.refined_inverse_depth, DEFAULT_ULPS);
            report(&format!(
                "aligned gpu vs cpu frame {n} {}×{} {kind:?}: fit a {:.4} c {:.4}, disparity \
                 {e_disp:.2e} (tol {tol_disp:.1e}) occlusion {e_occ:.2e} inverse depth \
                 {e_inv:.2e} (tol {tol_inv:.1e})",
                data.width, data.height, fit.slope, fit.offset
            ));
            if n < 3 && kind == DepthKind::Depth {
                assert_ne!(
                    fit,
                    DepthFit::IDENTITY,
                    "frame {n}: a correlated depth is fitted"
                );
            }
            assert!(
                e_disp <= tol_disp && e_inv <= tol_inv && e_occ <= 1e-4,
                "frame {n} {kind:?}"
            );
        }
    }
}

#[test]
fn position_map_can_be_disabled() {
    let Some(ctx) = gpu() else { return };
    let config = ModelConfig {
        position_channels_per_axis: 0,
        ..ModelConfig::default()
    };
    let weights = Weights::random(config, 7);
    let mut refiner = Refiner::new(&ctx.device, &ctx.queue, &weights, RefinerOptions::default())
        .expect("refiner");
    let data = RandomFrame::new(21, 30, 7);
    let frame = data.frame(DepthKind::Depth);
    let gpu = refiner.refine(&frame).expect("gpu");
    let reference = cpu::refine(&weights, &frame).expect("cpu");
    let e = max_abs_diff(&gpu.refined_disparity, &reference.refined_disparity);
    let tol = random_tolerance(&reference.refined_disparity, DEFAULT_ULPS);
    report(&format!(
        "gpu vs cpu without position map: disparity {e:.2e} (tol {tol:.1e})"
    ));
    assert!(e <= tol, "max|err| {e:e} > {tol:e}");
}

/// MODEL.md §4.3: where the stereo input is invalid (NaN, ±Inf, ≤ 0) the fusion weight is 0, so
/// the refined disparity is the refined inverse depth and the occlusion is 1 — on the GPU and
/// in the CPU reference. Tolerance: 1e-5 relative on the disparity, 1e-6 on the occlusion.
#[test]
fn pixels_without_stereo_are_never_trusted() {
    let Some(ctx) = gpu() else { return };
    let weights = Weights::random(ModelConfig::default(), 3);
    let mut refiner = Refiner::new(&ctx.device, &ctx.queue, &weights, RefinerOptions::default())
        .expect("refiner");
    let data = RandomFrame::new(37, 29, 11);
    let frame = data.frame(DepthKind::Depth);
    let holes: Vec<usize> = (0..data.disparity.len())
        .filter(|&i| !(data.disparity[i].is_finite() && data.disparity[i] > 0.0))
        .collect();
    assert!(
        holes.len() > 20,
        "the random frame has holes ({})",
        holes.len()
    );
    let gpu_out = refiner.refine(&frame).expect("gpu refine");
    let cpu_out = cpu::refine(&weights, &frame).expect("cpu refine");
    for (name, out) in [("gpu", &gpu_out), ("cpu", &cpu_out)] {
        let mut worst = (0.0f64, 0.0f64);
        for &i in &holes {
            let (s, d) = (
                out.refined_disparity[i] as f64,
                out.refined_inverse_depth[i] as f64,
            );
            worst.0 = worst.0.max((s - d).abs() / d.abs().max(1.0));
            worst.1 = worst.1.max((out.occlusion[i] as f64 - 1.0).abs());
        }
        report(&format!(
            "{name}: {} holes, max |ŝ − d̂| / |d̂| {:.2e}, max |occlusion − 1| {:.2e}",
            holes.len(),
            worst.0,
            worst.1
        ));
        assert!(worst.0 <= 1e-5 && worst.1 <= 1e-6, "{name}: {worst:?}");
    }
}
