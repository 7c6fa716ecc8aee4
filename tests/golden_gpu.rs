//! The GPU engine against the PyTorch golden fixtures (both sets: `case_*` with
//! `weights.safetensors`, `aligned_*` with its tensors as a depth-aligning checkpoint).
//!
//! Tolerances (issue: GPU engine): max abs error ≤ 1e-3 px on refined disparity and refined
//! inverse depth, ≤ 1e-4 on the occlusion (1 − M).

mod common;

use common::{compare, fixture_sets, gpu, report, Case};
use dgor_gpu::{Refiner, RefinerOptions};

#[test]
fn gpu_matches_golden_fixtures() {
    let Some(ctx) = gpu() else { return };
    let mut failures = Vec::new();
    for (_, weights, cases, _) in fixture_sets(3) {
        let mut refiner =
            Refiner::new(&ctx.device, &ctx.queue, &weights, RefinerOptions::default())
                .expect("refiner");
        check_set(&mut refiner, &cases, &mut failures);
    }
    assert!(
        failures.is_empty(),
        "over tolerance:\n{}",
        failures.join("\n")
    );
}

fn check_set(refiner: &mut Refiner, cases: &[std::path::PathBuf], failures: &mut Vec<String>) {
    for path in cases {
        let case = Case::load(path);
        let frame = case.frame();
        let out = refiner.refine(&frame).expect("refine");
        let checks = [
            ("refined_disparity", &out.refined_disparity, 1e-3),
            ("occlusion", &out.occlusion, 1e-4),
            ("refined_inverse_depth", &out.refined_inverse_depth, 1e-3),
        ];
        let mut line = format!(
            "GPU golden {}:",
            path.file_name().unwrap().to_string_lossy()
        );
        for (name, ours, tol) in checks {
            let c = compare(&case, name, None, ours).expect("comparable");
            line += &format!(" {name} max|err| {:.3e} (tol {tol:.0e})", c.max_abs_error);
            if c.max_abs_error > tol {
                failures.push(format!("{}: {c:?}", path.display()));
            }
        }
        report(&line);
    }
}
