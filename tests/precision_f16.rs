//! `Precision::F16` (docs/MODEL.md §8): every f16 kernel variant (Tiled, Winograd, Winograd on
//! 64-bit words, and the cooperative-matrix kernels at tile edges 8 and 16 where the device has
//! them) against the golden fixtures (computed in float64) and the Rust CPU reference, on
//! fixture and on random weights, whole and in 3-row bands; the f16 run is checked to be f16
//! (its plan says so and its bits differ from f32's), and F16 falls back to f32 with a reason
//! where it cannot run.
//!
//! Without cooperative matrices (Mesa 25 lavapipe) their variants are skipped, saying why;
//! `DGOR_REQUIRE_COOP=1` makes that a failure (scripts/test.sh sets it in the Mesa 26 chroot).
//!
//! Tolerances (MODEL.md §8, "Half precision"): on the golden fixtures ≤ 0.1 px max and
//! ≤ 0.01 px mean on refined disparity and refined inverse depth, ≤ 5e-3 max on occlusion; on
//! random weights, whose outputs reach the hundreds, max |Δ| ≤ 2e-3 × the largest |reference|
//! value (1e-3 of occlusion) and mean |Δ| a tenth of that.

mod common;

use common::random_frame::{max_abs, max_abs_diff, RandomFrame};
use common::{case_paths, compare, gpu, report, Case};
use dgor_gpu::low_level::supports_tiled;
use dgor_gpu::{
    cpu, BandOptions, ConvAlgorithm, DepthKind, ModelConfig, Precision, Refined, Refiner,
    RefinerOptions, StorageWords, Weights,
};

/// Max |Δ| allowed on the golden fixtures' disparity and inverse depth (px, normalised units).
const GOLDEN_MAX: f64 = 0.1;
/// Mean |Δ| allowed there.
const GOLDEN_MEAN: f64 = 0.01;
/// Max |Δ| allowed on occlusion (1 − W, in [0, 1]) everywhere.
const OCCLUSION_MAX: f64 = 5e-3;
/// Random weights: max |Δ| as a fraction of the largest |reference value|.
const RANDOM_RELATIVE_MAX: f64 = 2e-3;

/// One f16 kernel variant.
#[derive(Clone, Copy, Debug)]
struct Variant {
    conv: ConvAlgorithm,
    words: StorageWords,
    /// The cooperative tile edge (`Cooperative` only).
    tile: Option<u32>,
}

impl std::fmt::Display for Variant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.tile {
            Some(edge) => write!(f, "{:?} {edge}×{edge}", self.conv),
            None => write!(f, "{:?} {:?} words", self.conv, self.words),
        }
    }
}

impl Variant {
    fn options(self, precision: Precision) -> RefinerOptions {
        RefinerOptions {
            conv_algorithm: self.conv,
            storage_words: self.words,
            precision,
            cooperative_tile: self.tile,
            ..Default::default()
        }
    }

    /// The f32 plan to compare with (`Cooperative` is f16 only: `Tiled` there).
    fn f32_options(self) -> RefinerOptions {
        let conv = match self.conv {
            ConvAlgorithm::Cooperative => ConvAlgorithm::Tiled,
            other => other,
        };
        Variant { conv, ..self }.options(Precision::F32)
    }
}

/// The f16 variants this device runs: every subgroup convolution variant, Winograd on 64-bit
/// words where the device has them, and the cooperative kernels at each edge the device runs.
fn variants(ctx: &dgor_gpu::GpuContext) -> Vec<Variant> {
    if !supports_tiled(&ctx.device, &ctx.queue) {
        report("device lacks subgroups ≥ 8: the f16 kernels are not tested");
        return Vec::new();
    }
    let plain = |conv, words| Variant {
        conv,
        words,
        tile: None,
    };
    let mut v = vec![
        plain(ConvAlgorithm::Tiled, StorageWords::F32),
        plain(ConvAlgorithm::Winograd, StorageWords::F32),
    ];
    if ctx.device.features().contains(wgpu::Features::SHADER_INT64) {
        v.push(plain(ConvAlgorithm::Winograd, StorageWords::U64));
    }
    let require = std::env::var("DGOR_REQUIRE_COOP").is_ok_and(|v| v == "1");
    let weights = Weights::random(ModelConfig::default(), 1);
    for edge in [8, 16] {
        let variant = Variant {
            conv: ConvAlgorithm::Cooperative,
            words: StorageWords::Auto,
            tile: Some(edge),
        };
        match Refiner::new(
            &ctx.device,
            &ctx.queue,
            &weights,
            variant.options(Precision::F16),
        ) {
            Ok(_) => v.push(variant),
            Err(e) if require => panic!("DGOR_REQUIRE_COOP=1 but {variant}: {e}"),
            Err(e) => report(&format!("{variant} not tested: {e}")),
        }
    }
    v
}

fn options(conv: ConvAlgorithm, words: StorageWords, precision: Precision) -> RefinerOptions {
    Variant {
        conv,
        words,
        tile: None,
    }
    .options(precision)
}

fn refiner(weights: &Weights, options: RefinerOptions) -> Refiner {
    let ctx = gpu().expect("checked by the caller");
    Refiner::new(&ctx.device, &ctx.queue, weights, options).expect("refiner")
}

/// Max and mean |a − b| over the pixels where both are finite.
fn errors(a: &[f32], b: &[f32]) -> (f64, f64) {
    let (mut max, mut sum, mut n) = (0.0f64, 0.0, 0usize);
    for (&x, &y) in a.iter().zip(b) {
        if x.is_finite() && y.is_finite() {
            let e = (x as f64 - y as f64).abs();
            max = max.max(e);
            sum += e;
            n += 1;
        }
    }
    (max, sum / n.max(1) as f64)
}

/// The three outputs of `out`, named.
fn outputs(out: &Refined) -> [(&'static str, &[f32]); 3] {
    [
        ("disparity", &out.refined_disparity),
        ("occlusion", &out.occlusion),
        ("inverse depth", &out.refined_inverse_depth),
    ]
}

/// A Refiner of `options` that runs the precision they ask for.
fn checked_refiner(weights: &Weights, options: RefinerOptions) -> Refiner {
    let r = refiner(weights, options);
    assert_eq!(
        r.precision(),
        options.precision,
        "{:?}",
        r.precision_fallback()
    );
    r
}

/// Refines `frame` and checks the plan ran `precision`.
fn run(r: &mut Refiner, precision: Precision, frame: &dgor_gpu::Frame<'_>) -> Refined {
    let out = r.refine(frame).expect("refine");
    assert_eq!(r.plan().unwrap().precision, precision);
    out
}

#[test]
fn f16_matches_golden_fixtures_within_its_tolerance() {
    let Some(ctx) = gpu() else { return };
    let weights = Weights::from_file(common::weights_path()).expect("fixture weights load");
    let mut failures = Vec::new();
    for variant in variants(ctx) {
        let mut r16 = checked_refiner(&weights, variant.options(Precision::F16));
        let mut r32 = checked_refiner(&weights, variant.f32_options());
        for path in case_paths(3) {
            let case = Case::load(&path);
            let f16 = run(&mut r16, Precision::F16, &case.frame());
            assert_eq!(r16.plan().unwrap().conv_algorithm, variant.conv);
            let f32 = run(&mut r32, Precision::F32, &case.frame());
            let mut line = format!("{variant} f16 golden {}:", case.name);
            let mut differs = false;
            for ((name, ours), (_, theirs)) in outputs(&f16).into_iter().zip(outputs(&f32)) {
                let golden_name = match name {
                    "disparity" => "refined_disparity",
                    "occlusion" => "occlusion",
                    _ => "refined_inverse_depth",
                };
                compare(&case, golden_name, None, ours).expect("comparable");
                let golden = &case.get(golden_name).data;
                let (max, mean) = errors(ours, golden);
                let (f32_max, _) = errors(theirs, golden);
                differs |= max_abs_diff(ours, theirs) > 0.0;
                line += &format!(" {name} max {max:.2e} mean {mean:.2e} (f32 {f32_max:.1e})");
                let (tol_max, tol_mean) = match name {
                    "occlusion" => (OCCLUSION_MAX, OCCLUSION_MAX / 10.0),
                    _ => (GOLDEN_MAX, GOLDEN_MEAN),
                };
                if max > tol_max || mean > tol_mean {
                    failures.push(format!(
                        "{variant} {} {name}: max {max:e} mean {mean:e} > {tol_max:e} / {tol_mean:e}",
                        case.name
                    ));
                }
            }
            report(&line);
            assert!(
                differs,
                "{variant} {}: the f16 run gave f32's bits",
                case.name
            );
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn f16_matches_cpu_on_random_weights_whole_and_banded() {
    let Some(ctx) = gpu() else { return };
    let sizes = [(9, 5), (37, 50), (80, 72)];
    let seeds = 500..500 + sizes.len() as u64;
    let cases: Vec<(Weights, RandomFrame)> = sizes
        .iter()
        .zip(seeds)
        .map(|(&(w, h), seed)| {
            let weights = Weights::random(ModelConfig::default(), seed);
            (weights, RandomFrame::new(w, h, seed))
        })
        .collect();
    let references: Vec<Refined> = cases
        .iter()
        .map(|(weights, data)| cpu::refine(weights, &data.frame(DepthKind::Depth)).expect("cpu"))
        .collect();
    for variant in variants(ctx) {
        let whole = variant.options(Precision::F16);
        let banded = RefinerOptions {
            bands: BandOptions {
                max_band_rows: Some(3),
                max_winograd_tile_rows: Some(1),
                ..Default::default()
            },
            ..whole
        };
        for (what, options) in [("whole", whole), ("3-row bands", banded)] {
            let mut r = checked_refiner(&cases[0].0, options);
            for ((weights, data), reference) in cases.iter().zip(&references) {
                let (w, h) = (data.width, data.height);
                r.set_weights(weights).expect("weights");
                let out = run(&mut r, Precision::F16, &data.frame(DepthKind::Depth));
                let mut line = format!("{variant} f16 {w}×{h} {what} vs cpu:");
                for ((name, ours), (_, theirs)) in outputs(&out).into_iter().zip(outputs(reference))
                {
                    let (max, mean) = errors(ours, theirs);
                    let scale = match name {
                        "occlusion" => 1.0,
                        _ => max_abs(theirs).max(1.0),
                    };
                    let tol = match name {
                        "occlusion" => OCCLUSION_MAX,
                        _ => RANDOM_RELATIVE_MAX * scale,
                    };
                    line += &format!(" {name} max {max:.2e} mean {mean:.2e} (of {scale:.0})");
                    assert!(
                        max <= tol && mean <= tol / 10.0,
                        "{variant} {w}×{h} {what} {name}: max {max:e} mean {mean:e}, tolerance {tol:e}"
                    );
                }
                report(&line);
            }
        }
    }
}

#[test]
fn f16_runs_as_f32_with_a_reason_where_it_cannot_run() {
    let Some(_) = gpu() else { return };
    let weights = Weights::random(ModelConfig::default(), 7);
    let data = RandomFrame::new(21, 13, 7);
    let frame = data.frame(DepthKind::Depth);
    let mut direct32 = checked_refiner(
        &weights,
        options(ConvAlgorithm::Direct, StorageWords::Auto, Precision::F32),
    );
    let f32 = run(&mut direct32, Precision::F32, &frame);
    // The direct kernels are f32 only.
    let mut direct = refiner(
        &weights,
        options(ConvAlgorithm::Direct, StorageWords::Auto, Precision::F16),
    );
    assert_eq!(direct.precision(), Precision::F32);
    let why = direct.precision_fallback().expect("a reason").to_string();
    report(&format!("Direct f16: {why}"));
    assert!(why.contains("direct"), "{why}");
    let out = direct.refine(&frame).unwrap();
    assert_eq!(direct.plan().unwrap().precision, Precision::F32);
    for ((name, a), (_, b)) in outputs(&out).into_iter().zip(outputs(&f32)) {
        assert_eq!(a, b, "{name}: the f32 fallback is not f32's bits");
    }
    // Block 0 runs direct where the position channels per axis are not a multiple of 4.
    let ctx = gpu().unwrap();
    if supports_tiled(&ctx.device, &ctx.queue) {
        let config = ModelConfig {
            position_channels_per_axis: 2,
            ..ModelConfig::default()
        };
        let weights = Weights::random(config, 8);
        let r = refiner(
            &weights,
            options(ConvAlgorithm::Tiled, StorageWords::Auto, Precision::F16),
        );
        assert_eq!(r.precision(), Precision::F32);
        let why = r.precision_fallback().expect("a reason");
        report(&format!("Tiled f16, N = 2: {why}"));
        assert!(why.contains("opm.blocks.0"), "{why}");
    }
}
