//! The Rust engine on the shipped weights reproduces the PyTorch evaluation numbers
//! (`tests/data/synthetic_eval/manifest.json`) to 0.01 px EPE, on the GPU and on the CPU reference;
//! on the GPU with `Precision::F16` its EPE is within 0.5 % of f32's (docs/MODEL.md §8).

mod common;

use std::path::Path;

use common::{gpu, report};
use dgor_gpu::{cpu, DepthKind, Frame, Precision, Refiner, RefinerOptions, Weights};
use safetensors::SafeTensors;

struct EvalFrame {
    width: usize,
    height: usize,
    rgb: Vec<f32>,
    disparity: Vec<f32>,
    depth: Vec<f32>,
    gt: Vec<f32>,
    occluded: Vec<bool>,
}

fn floats(t: &SafeTensors<'_>, name: &str) -> Vec<f32> {
    let v = t
        .tensor(name)
        .unwrap_or_else(|_| panic!("eval frame lacks `{name}`"));
    assert_eq!(v.dtype(), safetensors::Dtype::F32, "{name}");
    v.data()
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect()
}

fn load(path: &Path) -> EvalFrame {
    let bytes = std::fs::read(path).unwrap();
    let t = SafeTensors::deserialize(&bytes).unwrap();
    let shape = t.tensor("disparity").unwrap().shape().to_vec();
    let occlusion = t.tensor("occlusion").unwrap();
    assert_eq!(occlusion.dtype(), safetensors::Dtype::U8);
    EvalFrame {
        height: shape[0],
        width: shape[1],
        rgb: floats(&t, "rgb"),
        disparity: floats(&t, "disparity"),
        depth: floats(&t, "depth"),
        gt: floats(&t, "gt_disparity"),
        occluded: occlusion.data().iter().map(|&b| b == 1).collect(),
    }
}

/// (Σ|err|, n) over all, occluded and non-occluded labelled pixels.
fn epe_sums(refined: &[f32], f: &EvalFrame) -> [(f64, usize); 3] {
    let mut sums = [(0.0, 0); 3];
    for ((&r, &g), &occluded) in refined.iter().zip(&f.gt).zip(&f.occluded) {
        if g > 0.0 {
            let e = (r as f64 - g as f64).abs();
            let region = if occluded { 1 } else { 2 };
            for k in [0, region] {
                sums[k].0 += e;
                sums[k].1 += 1;
            }
        }
    }
    sums
}

#[test]
fn engine_reproduces_pytorch_epe_on_the_eval_subset() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/synthetic_eval");
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap();
    let weights_path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join(manifest["weights"].as_str().unwrap());
    let weights = Weights::from_file(&weights_path).expect("shipped weights load");
    assert!(!weights.is_placeholder());
    let tolerance = manifest["tolerance_px"].as_f64().unwrap();
    assert!(tolerance <= 0.01);
    let mut refiner = gpu().map(|ctx| {
        Refiner::new(&ctx.device, &ctx.queue, &weights, RefinerOptions::default()).unwrap()
    });
    // Precision::F16 where the device runs it (docs/MODEL.md §8): its EPE within 0.5 % of f32's.
    let mut half = gpu().and_then(|ctx| {
        let options = RefinerOptions {
            precision: Precision::F16,
            ..Default::default()
        };
        let r = Refiner::new(&ctx.device, &ctx.queue, &weights, options).unwrap();
        match r.precision_fallback() {
            Some(why) => {
                report(&format!("f16 not tested: {why}"));
                None
            }
            None => Some(r),
        }
    });
    let frames = manifest["frames"].as_array().unwrap();
    assert!(frames.len() >= 3);
    let mut failures = Vec::new();
    for entry in frames {
        let name = entry["file"].as_str().unwrap();
        let f = load(&dir.join(name));
        let frame = Frame {
            width: f.width,
            height: f.height,
            rgb: &f.rgb,
            disparity: &f.disparity,
            depth: &f.depth,
            depth_kind: DepthKind::Depth,
        };
        let mut outputs = vec![(
            "cpu",
            cpu::refine(&weights, &frame).unwrap().refined_disparity,
        )];
        if let Some(r) = refiner.as_mut() {
            outputs.push(("gpu", r.refine(&frame).unwrap().refined_disparity));
        }
        if let (Some(r), Some(f32)) = (half.as_mut(), outputs.get(1)) {
            let f16 = r.refine(&frame).unwrap().refined_disparity;
            let (s16, s32) = (epe_sums(&f16, &f), epe_sums(&f32.1, &f));
            for (k, region) in ["all", "occluded", "non_occluded"].iter().enumerate() {
                let (e16, e32) = (s16[k].0 / s16[k].1 as f64, s32[k].0 / s32[k].1 as f64);
                let relative = (e16 - e32).abs() / e32;
                report(&format!(
                    "{name} gpu f16 EPE {region}: {e16:.4} px (f32 {e32:.4}, {:.3} %)",
                    100.0 * relative
                ));
                if relative > 0.005 {
                    failures.push(format!("{name} f16 {region}: {e16} vs f32 {e32}"));
                }
            }
        }
        for (engine, refined) in outputs {
            let sums = epe_sums(&refined, &f);
            for (k, region) in ["all", "occluded", "non_occluded"].iter().enumerate() {
                let ours = sums[k].0 / sums[k].1 as f64;
                let torch = entry["refined_epe"][region].as_f64().unwrap();
                let diff = (ours - torch).abs();
                report(&format!("{name} {engine} EPE {region}: {ours:.4} px (PyTorch {torch:.4}, |diff| {diff:.1e})"));
                if diff > tolerance {
                    failures.push(format!("{name} {engine} {region}: {ours} vs {torch}"));
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "EPE differs from PyTorch by more than {tolerance} px:\n{}",
        failures.join("\n")
    );
}
