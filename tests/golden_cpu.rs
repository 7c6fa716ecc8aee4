//! The CPU reference against the golden fixtures of docs/MODEL.md §8.
//!
//! Expected: every intermediate and output of every `tests/fixtures/case_*.safetensors`
//! (and of every `aligned_*.safetensors`, for the same tensors read as a depth-aligning
//! version-2 checkpoint; those cases also store the fit of §2 step 3b) matches `dgor_gpu::cpu::trace` to max abs error ≤ 1e-4
//! (MODEL.md §8). The fixtures are
//! float64 computations stored as float32, so the floor is float32 rounding (≈ 1e-6 here).
//!
//! Reporting: there is one test that walks every case file on disk (so a new fixture is
//! covered without editing this file) and fails if `weights.safetensors` is missing or there
//! are fewer than 3 cases — it never skips. It writes one line per fixture and tensor, plus a
//! summary line per fixture, directly to the process's stderr (`common::report`), which
//! libtest does not capture, so a plain `cargo test --release --test golden_cpu` shows the
//! measured errors whether the test passes or fails. A failure lists every tensor over
//! tolerance in the panic message.

mod common;

use common::{compare, report, Case, Comparison, INTERMEDIATES};
use dgor_gpu::cpu::{trace, Tensor, Trace};
use dgor_gpu::model::canvas_size;
use dgor_gpu::Weights;

/// MODEL.md §8: the Rust CPU reference must match every tensor to this max abs error.
const TOLERANCE: f64 = 1e-4;
/// Fewer case files than this means the fixtures were not generated (or got lost).
const MIN_CASES: usize = 3;

/// Our value of the §8 tensor `name`, with the shape the golden file must have.
fn ours<'t>(t: &'t Trace, name: &str, scalar: &'t mut [f32; 2]) -> (Vec<usize>, &'t [f32]) {
    let plane = |x: &'t Tensor| (vec![x.height, x.width], &x.data[..]);
    let planes = |x: &'t Tensor| (vec![x.channels, x.height, x.width], &x.data[..]);
    let (h, w) = (t.refined.height, t.refined.width);
    match name {
        "mu_s" | "mu_d" => {
            scalar[0] = if name == "mu_s" {
                t.stats.mu_s
            } else {
                t.stats.mu_d
            } as f32;
            (vec![1], &scalar[..1])
        }
        "depth_alignment" => {
            *scalar = [t.depth_fit.slope as f32, t.depth_fit.offset as f32];
            (vec![2], &scalar[..])
        }
        "fill_alignment" => {
            *scalar = [t.fill_fit.slope as f32, t.fill_fit.offset as f32];
            (vec![2], &scalar[..])
        }
        "image_normalized" => planes(&t.image_normalized),
        "position_map" => planes(&t.position_map),
        "s" => plane(&t.s),
        "d" => plane(&t.d),
        "mask_logit" => plane(&t.mask_logit),
        "mask" => plane(&t.mask),
        "stereo_weight" => plane(&t.stereo_weight),
        "drm_pre" => planes(&t.drm_pre),
        "drm_low" => planes(&t.drm_low),
        "drm_post" => planes(&t.drm_post),
        "drm_up" => planes(&t.drm_up),
        "scale" => plane(&t.scale),
        "shift" => plane(&t.shift),
        "refined_inverse_depth_normalized" => plane(&t.refined_inverse_depth_normalized),
        "refined_disparity_normalized" => plane(&t.refined_disparity_normalized),
        "refined_disparity" => (vec![h, w], &t.refined.refined_disparity[..]),
        "occlusion" => (vec![h, w], &t.refined.occlusion[..]),
        "refined_inverse_depth" => (vec![h, w], &t.refined.refined_inverse_depth[..]),
        other => panic!("unknown §8 tensor {other}"),
    }
}

/// Runs one case; returns the per-tensor comparisons or the reasons it could not compare.
fn check_case(weights: &Weights, case: &Case, extra: &[&str]) -> Vec<Result<Comparison, String>> {
    let frame = case.frame();
    let t = trace(weights, &frame)
        .unwrap_or_else(|e| panic!("cpu::trace failed on {}: {e}", case.path.display()));
    let canvas = canvas_size(frame.size());
    let (hp, wp) = (canvas.height, canvas.width);
    assert_eq!(
        (t.s.height, t.s.width),
        (hp, wp),
        "{}: canvas size",
        case.name
    );
    INTERMEDIATES
        .iter()
        .chain(extra)
        .map(|&name| {
            let mut scalar = [0.0f32; 2];
            let (shape, data) = ours(&t, name, &mut scalar);
            compare(case, name, Some(&shape), data)
        })
        .collect()
}

#[test]
fn cpu_reference_matches_every_golden_fixture() {
    let mut failures = Vec::new();
    for (name, weights, cases, extra) in common::fixture_sets(MIN_CASES) {
        report(&format!("golden_cpu: {name}"));
        failures.extend(check_set(&weights, &cases, extra));
    }
    assert!(
        failures.is_empty(),
        "{} tensor(s) over tolerance:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

/// One checkpoint and its cases; returns the failures.
fn check_set(weights: &Weights, cases: &[std::path::PathBuf], extra: &[&str]) -> Vec<String> {
    assert_eq!(
        weights.config().position_channels_per_axis,
        4,
        "fixture weights use N = 4"
    );
    for w in weights.warnings() {
        report(&format!("golden_cpu: weights warning: {w}"));
    }
    assert!(
        weights.warnings().is_empty(),
        "the fixture checkpoint follows §6 exactly and should load without warnings: {:?}",
        weights.warnings()
    );

    let mut failures = Vec::new();
    for path in cases {
        let case = Case::load(path);
        let (h, w) = case.size();
        let mut worst: Option<Comparison> = None;
        for result in check_case(weights, &case, extra) {
            match result {
                Err(msg) => {
                    report(&format!("golden_cpu {:>14} ERROR {msg}", case.name));
                    failures.push(format!("{}: {msg}", case.name));
                }
                Ok(c) => {
                    let ok = c.max_abs_error <= TOLERANCE;
                    report(&format!(
                        "golden_cpu {:>14} {:<34} max_abs_err {:.3e} {}",
                        case.name,
                        c.name,
                        c.max_abs_error,
                        if ok { "ok" } else { "FAIL" }
                    ));
                    if !ok {
                        failures.push(format!(
                            "{}: {} max abs error {:.3e} > {TOLERANCE:e} at flat index {} \
                             (ours {}, golden {})",
                            case.name, c.name, c.max_abs_error, c.worst_index, c.ours, c.golden
                        ));
                    }
                    if worst
                        .as_ref()
                        .is_none_or(|w| c.max_abs_error > w.max_abs_error)
                    {
                        worst = Some(c);
                    }
                }
            }
        }
        if let Some(wst) = worst {
            report(&format!(
                "golden_cpu SUMMARY {} ({h}x{w}, {:?}): max abs error over all {} tensors \
                 {:.3e} (in {}), tolerance {TOLERANCE:e}",
                case.name,
                case.depth_kind(),
                INTERMEDIATES.len() + extra.len(),
                wst.max_abs_error,
                wst.name
            ));
        }
    }
    failures
}
