//! Every kernel variant (each convolution variant, and Winograd with 64-bit storage words too)
//! against the golden fixtures and the CPU reference, the two word sizes against each other
//! (the same bits), the half-resolution mode against its CPU definition (`cpu::refine_half`), and
//! "no per-frame setup".
//!
//! Tolerances as for the default engine: ≤ 1e-3 px on refined disparity and refined inverse
//! depth, ≤ 1e-4 on occlusion; banded output equals whole-frame output to ≤ 1e-4.

mod common;

use common::random_frame::{max_abs, max_abs_diff, random_tolerance, RandomFrame, DEFAULT_ULPS};
use common::{case_paths, check_golden_outputs, gpu, report, Case};
use dgor_gpu::low_level::{supports_tiled, Subgroups};
use dgor_gpu::{
    cpu, BandOptions, ConvAlgorithm, DepthAlignment, DepthKind, ModelConfig, Refined, Refiner,
    RefinerOptions, Resolution, StorageWords, Weights,
};

/// One kernel variant: a convolution variant and the word size of the subgroup kernels' storage
/// accesses (the direct kernels always use vec4<f32>).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Variant {
    conv: ConvAlgorithm,
    words: StorageWords,
}

impl Variant {
    fn options(self) -> RefinerOptions {
        RefinerOptions {
            conv_algorithm: self.conv,
            storage_words: self.words,
            ..Default::default()
        }
    }
}

impl std::fmt::Display for Variant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.words {
            StorageWords::U64 => write!(f, "{:?} (u64 words)", self.conv),
            _ => write!(f, "{:?}", self.conv),
        }
    }
}

/// The explicit variants this device runs (Auto resolves to one of them).
fn variants(device: &wgpu::Device, queue: &wgpu::Queue) -> Vec<Variant> {
    let f32 = |conv| Variant {
        conv,
        words: StorageWords::F32,
    };
    let mut v = vec![f32(ConvAlgorithm::Direct)];
    if supports_tiled(device, queue) {
        v.push(f32(ConvAlgorithm::Tiled));
        v.push(f32(ConvAlgorithm::Winograd));
        if device.features().contains(wgpu::Features::SHADER_INT64) {
            v.push(Variant {
                conv: ConvAlgorithm::Winograd,
                words: StorageWords::U64,
            });
        } else {
            report("device lacks SHADER_INT64: Winograd with u64 storage words not tested");
        }
    } else {
        report("device lacks subgroups ≥ 8: ConvAlgorithm::Tiled and Winograd not tested");
    }
    v
}

fn refiner(weights: &Weights, options: RefinerOptions) -> Option<Refiner> {
    let ctx = gpu()?;
    Some(Refiner::new(&ctx.device, &ctx.queue, weights, options).expect("refiner"))
}

/// Largest finite |value|.
fn errors(a: &Refined, b: &Refined) -> (f64, f64, f64) {
    (
        max_abs_diff(&a.refined_disparity, &b.refined_disparity),
        max_abs_diff(&a.occlusion, &b.occlusion),
        max_abs_diff(&a.refined_inverse_depth, &b.refined_inverse_depth),
    )
}

#[test]
fn every_variant_matches_golden_fixtures() {
    let Some(ctx) = gpu() else { return };
    let weights = Weights::from_file(common::weights_path()).expect("fixture weights load");
    let mut failures = Vec::new();
    for variant in variants(&ctx.device, &ctx.queue) {
        let mut r = refiner(&weights, variant.options()).unwrap();
        for path in case_paths(3) {
            let case = Case::load(&path);
            let out = r.refine(&case.frame()).expect("refine");
            let plan = r.plan().unwrap();
            assert_eq!(plan.conv_algorithm, variant.conv);
            assert_eq!(plan.storage_words, variant.words);
            report(&check_golden_outputs(
                &case,
                &out,
                &variant.to_string(),
                &mut failures,
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn every_variant_matches_cpu_whole_and_banded() {
    let Some(ctx) = gpu() else { return };
    for variant in variants(&ctx.device, &ctx.queue) {
        let conv = variant.conv;
        // 80×72 has 360 Winograd tiles: more than one GEMM workgroup (256 tiles) per chunk.
        for (i, &(w, h)) in [(1, 1), (9, 5), (37, 50), (64, 17), (23, 61), (80, 72)]
            .iter()
            .enumerate()
        {
            let seed = 100 + i as u64;
            // The depth-kind sizes with the depth alignment of MODEL.md §2 step 3b, whose
            // full-frame fit the bands' packing reads.
            let aligned = i % 2 == 0;
            let config = ModelConfig {
                depth_alignment: if aligned {
                    DepthAlignment::RobustAffine
                } else {
                    DepthAlignment::None
                },
                ..ModelConfig::default()
            };
            let weights = Weights::random(config, seed);
            let data = RandomFrame::new(w, h, seed);
            let data = if aligned {
                data.with_correlated_depth(0.02, 0.1, seed)
            } else {
                data
            };
            let kind = if i % 2 == 0 {
                DepthKind::Depth
            } else {
                DepthKind::InverseDepth
            };
            let frame = data.frame(kind);
            let reference = cpu::refine(&weights, &frame).expect("cpu");
            let options = variant.options();
            let whole = refiner(&weights, options).unwrap().refine(&frame).unwrap();
            let banded_options = RefinerOptions {
                bands: BandOptions {
                    max_band_rows: Some(3),
                    // Several Winograd chunks per band (ignored by the other variants).
                    max_winograd_tile_rows: Some(1),
                    ..Default::default()
                },
                ..options
            };
            let banded = refiner(&weights, banded_options)
                .unwrap()
                .refine(&frame)
                .unwrap();
            let (ed, eo, ei) = errors(&whole, &reference);
            let (bd, bo, bi) = errors(&banded, &whole);
            let (rd, ro, ri) = errors(&banded, &reference);
            report(&format!(
                "{variant} {w}×{h} vs cpu: disparity {ed:.2e} occlusion {eo:.2e} inverse depth {ei:.2e}; 3-row bands vs cpu {:.2e} / {ro:.2e}, vs whole {:.2e} (largest disparity {:.0} px)",
                rd.max(ri),
                bd.max(bo).max(bi),
                max_abs(&reference.refined_disparity)
            ));
            // `random_tolerance`: 1e-3 px, or f32 ulps of the largest refined value where random
            // weights push outputs into the hundreds; 32 ulps (4e-6) for the direct sums, 128
            // (1.5e-5) for Winograd F(6×6, 3×3), whose transforms round about four times as
            // much (the golden fixtures above hold 1e-3 px for every variant).
            let ulps = if conv == ConvAlgorithm::Winograd {
                DEFAULT_ULPS
            } else {
                32.0
            };
            let tol_d = random_tolerance(&reference.refined_disparity, ulps);
            let tol_i = random_tolerance(&reference.refined_inverse_depth, ulps);
            for (what, d, o, i) in [("whole", ed, eo, ei), ("3-row bands", rd, ro, ri)] {
                assert!(
                    d <= tol_d && i <= tol_i,
                    "{variant} {w}×{h} {what}: {d:e} / {i:e} > {tol_d:e} / {tol_i:e}"
                );
                assert!(
                    o <= 1e-4,
                    "{variant} {w}×{h} {what}: occlusion {o:e} > 1e-4"
                );
            }
            // Direct and Tiled compute each pixel the same way in any band (bit-identical so
            // far). Winograd tiles start where a band's rows start, so bands change its rounding,
            // not its arithmetic: both runs are held to the reference above instead.
            if conv != ConvAlgorithm::Winograd {
                assert!(
                    bd.max(bo).max(bi) <= 1e-4,
                    "{variant} {w}×{h}: banded differs by {:e}",
                    bd.max(bo).max(bi)
                );
            }
        }
    }
}

/// Block 1 reads block 0's output in pixel pairs when block 0 runs tiled
/// (`conv3x3_tiled16_opm_input_paired`, position channels per axis a multiple of 4) and in
/// single pixels when it runs direct (per axis 2 or 6: a position group would straddle the two
/// tables). Winograd plans of both, whole and in 3-row bands, against the CPU reference
/// (tolerance as in `every_variant_matches_cpu_whole_and_banded`: `DEFAULT_ULPS`).
#[test]
fn winograd_block_one_reads_either_block_zero() {
    let Some(ctx) = gpu() else { return };
    let winograd: Vec<Variant> = variants(&ctx.device, &ctx.queue)
        .into_iter()
        .filter(|v| v.conv == ConvAlgorithm::Winograd)
        .collect();
    for (i, per_axis) in [6usize, 4, 2].into_iter().enumerate() {
        let seed = 300 + i as u64;
        let config = ModelConfig {
            position_channels_per_axis: per_axis,
            ..ModelConfig::default()
        };
        let weights = Weights::random(config, seed);
        let frame_data = RandomFrame::new(37, 50, seed);
        let frame = frame_data.frame(DepthKind::Depth);
        let reference = cpu::refine(&weights, &frame).expect("cpu");
        let tol_d = random_tolerance(&reference.refined_disparity, DEFAULT_ULPS);
        let tol_i = random_tolerance(&reference.refined_inverse_depth, DEFAULT_ULPS);
        for variant in &winograd {
            let banded = RefinerOptions {
                bands: BandOptions {
                    max_band_rows: Some(3),
                    max_winograd_tile_rows: Some(1),
                    ..Default::default()
                },
                ..variant.options()
            };
            for (what, options) in [("whole", variant.options()), ("3-row bands", banded)] {
                let out = refiner(&weights, options).unwrap().refine(&frame).unwrap();
                let (d, o, inv) = errors(&out, &reference);
                report(&format!(
                    "{variant} {per_axis} position channels per axis, {what} vs cpu: disparity {d:.2e} occlusion {o:.2e} inverse depth {inv:.2e}"
                ));
                assert!(
                    d <= tol_d && inv <= tol_i && o <= 1e-4,
                    "{variant} per axis {per_axis} {what}: {d:e} / {inv:e} / {o:e} > {tol_d:e} / {tol_i:e} / 1e-4"
                );
            }
        }
    }
}

/// 64-bit storage words move the same bytes as vec4<f32> (shaders/storage_u64.wgsl), so the
/// subgroup families (tiled, tiled deconvolution, Winograd) give the same bits with either word
/// size: whole frames and 3-row bands with several Winograd chunks, at sizes with one and with
/// several GEMM workgroups per chunk.
#[test]
fn storage_words_give_the_same_bits() {
    let Some(ctx) = gpu() else { return };
    if !supports_tiled(&ctx.device, &ctx.queue)
        || !ctx.device.features().contains(wgpu::Features::SHADER_INT64)
    {
        report("device lacks subgroups ≥ 8 or SHADER_INT64: storage words not compared");
        return;
    }
    let options = |conv, words, banded: bool| RefinerOptions {
        conv_algorithm: conv,
        storage_words: words,
        bands: if banded {
            BandOptions {
                max_band_rows: Some(3),
                max_winograd_tile_rows: Some(1),
                ..Default::default()
            }
        } else {
            BandOptions::default()
        },
        ..Default::default()
    };
    for (i, &(w, h)) in [(9, 5), (37, 50), (80, 72)].iter().enumerate() {
        let seed = 300 + i as u64;
        let weights = Weights::random(ModelConfig::default(), seed);
        let data = RandomFrame::new(w, h, seed);
        let frame = data.frame(DepthKind::Depth);
        for (conv, banded) in [
            (ConvAlgorithm::Tiled, false),
            (ConvAlgorithm::Winograd, false),
            (ConvAlgorithm::Winograd, true),
        ] {
            let f32 = refiner(&weights, options(conv, StorageWords::F32, banded))
                .unwrap()
                .refine(&frame)
                .unwrap();
            let u64 = refiner(&weights, options(conv, StorageWords::U64, banded))
                .unwrap()
                .refine(&frame)
                .unwrap();
            let bits = |r: &Refined| {
                [&r.refined_disparity, &r.occlusion, &r.refined_inverse_depth]
                    .iter()
                    .flat_map(|m| m.iter().map(|v| v.to_bits()))
                    .collect::<Vec<u32>>()
            };
            let (a, b) = (bits(&f32), bits(&u64));
            let differing = a.iter().zip(&b).filter(|(x, y)| x != y).count();
            report(&format!(
                "{conv:?} {w}×{h} (banded: {banded}): u64 words vs f32, {differing} of {} values differ",
                a.len()
            ));
            assert_eq!(
                differing, 0,
                "{conv:?} {w}×{h} banded {banded}: u64 words changed the output"
            );
        }
    }
}

#[test]
fn frames_after_the_first_create_nothing() {
    let weights = Weights::random(ModelConfig::default(), 5);
    if gpu().is_none() {
        return;
    }
    for resolution in [Resolution::Full, Resolution::Half] {
        let options = RefinerOptions {
            resolution,
            ..Default::default()
        };
        let mut r = refiner(&weights, options).unwrap();
        let data = RandomFrame::new(40, 28, 3);
        let frame = data.frame(DepthKind::Depth);
        r.refine(&frame).expect("first frame");
        let after_first = r.resources_created();
        for _ in 0..3 {
            r.refine(&frame).expect("later frame");
        }
        assert_eq!(
            r.resources_created(),
            after_first,
            "{resolution:?}: frames after the first created {} objects",
            r.resources_created() - after_first
        );
        report(&format!(
            "{resolution:?}: {after_first} objects for the first frame, 0 after"
        ));
    }
}

/// `RefinerOptions::resolution` cannot hold anything but full or half any more (it was a
/// `scale: u32` that had to be 1 or 2); what remains to check is the text form.
#[test]
fn scale_must_be_1_or_2() {
    for (text, want) in [
        ("1", Resolution::Full),
        ("full", Resolution::Full),
        ("2", Resolution::Half),
        ("Half", Resolution::Half),
    ] {
        assert_eq!(text.parse::<Resolution>().unwrap(), want, "{text:?}");
    }
    for bad in ["3", "0", "quarter", ""] {
        assert!(bad.parse::<Resolution>().is_err(), "{bad:?} was accepted");
    }
}

#[test]
fn half_resolution_matches_its_cpu_definition() {
    let Some(ctx) = gpu() else { return };
    for (i, &(w, h)) in [(1, 1), (13, 7), (37, 50), (64, 40)].iter().enumerate() {
        let seed = 40 + i as u64;
        let weights = Weights::random(ModelConfig::default(), seed);
        let data = RandomFrame::new(w, h, seed);
        let frame = data.frame(DepthKind::Depth);
        let reference = cpu::refine_half(&weights, &frame).unwrap();
        let full_cpu = cpu::refine(&weights, &frame).unwrap();
        for variant in variants(&ctx.device, &ctx.queue) {
            let options = RefinerOptions {
                resolution: Resolution::Half,
                ..variant.options()
            };
            let mut r = refiner(&weights, options).unwrap();
            let out = r.refine(&frame).expect("half-resolution refine");
            assert_eq!(r.plan().unwrap().resolution, Resolution::Half);
            let (ed, eo, ei) = errors(&out, &reference);
            let (fd, _, _) = errors(&out, &full_cpu);
            report(&format!(
                "half resolution {variant} {w}×{h} vs its cpu definition: disparity {ed:.2e} occlusion {eo:.2e} inverse depth {ei:.2e} (vs full resolution: disparity {fd:.2e})"
            ));
            assert!(ed <= 1e-3 && ei <= 1e-3, "{w}×{h}: {ed:e} / {ei:e} > 1e-3");
            assert!(eo <= 1e-4, "{w}×{h}: occlusion {eo:e} > 1e-4");
        }
    }
}

/// Half mode with a fill-aligning checkpoint (MODEL.md §4.4 over the upsampled W and d̂): the
/// GPU's fill fit over the upsampled maps equals the CPU definition's, on dense frames where it
/// runs (it must move the output: checked against the same tensors without the fill fit).
#[test]
fn half_resolution_fill_fit_matches_its_cpu_definition() {
    let Some(ctx) = gpu() else { return };
    let (filled, aligned) = (common::filled_weights(), common::aligned_weights());
    for (i, &(w, h)) in [(37, 50), (64, 40)].iter().enumerate() {
        let mut data = RandomFrame::new(w, h, 70 + i as u64).with_correlated_depth(0.02, 0.3, 80);
        for v in data.disparity.iter_mut() {
            if !(v.is_finite() && *v > 0.0) {
                *v = 20.0; // dense stereo: the fit's gate opens
            }
        }
        let frame = data.frame(DepthKind::Depth);
        let reference = cpu::refine_half(&filled, &frame).unwrap();
        let without = cpu::refine_half(&aligned, &frame).unwrap();
        let (moved, _, _) = errors(&reference, &without);
        assert!(
            moved > 1e-2,
            "{w}×{h}: the fill fit must change the output ({moved:e})"
        );
        for variant in variants(&ctx.device, &ctx.queue) {
            let options = RefinerOptions {
                resolution: Resolution::Half,
                ..variant.options()
            };
            let out = refiner(&filled, options).unwrap().refine(&frame).unwrap();
            let (ed, eo, ei) = errors(&out, &reference);
            report(&format!(
                "half resolution, fill fit, {variant} {w}×{h} vs its cpu definition: disparity {ed:.2e} occlusion {eo:.2e} inverse depth {ei:.2e} (the fit moves it {moved:.2e})"
            ));
            assert!(ed <= 1e-3 && ei <= 1e-3, "{w}×{h}: {ed:e} / {ei:e} > 1e-3");
            assert!(eo <= 1e-4, "{w}×{h}: occlusion {eo:e} > 1e-4");
        }
    }
}

/// The shaders run at a subgroup size the adapter reports (measured by the engine's own probe,
/// `Subgroups::probe`, from lane ids). On lavapipe a shader cache filled at another vector width
/// would break this (Mesa's cache key leaves `LP_NATIVE_VECTOR_WIDTH` out, src/gpu/lavapipe.rs):
/// scripts/test.sh's 512-bit pass would then test 8-lane code, or a default run would be slowed
/// by 16-lane code. The subgroup families need this to hold.
#[test]
fn shaders_run_at_the_adapters_subgroup_size() {
    let Some(ctx) = gpu() else { return };
    if !supports_tiled(&ctx.device, &ctx.queue) {
        report("device lacks subgroups ≥ 8: subgroup size not checked");
        return;
    }
    let subgroups = Subgroups::probe(&ctx.device, &ctx.queue);
    let size = subgroups
        .measured
        .expect("probed where the report allows it")
        .size;
    assert!(
        (subgroups.reported_min..=subgroups.reported_max).contains(&size),
        "shaders ran at subgroup size {size}, the adapter reports {}–{} (on lavapipe: a shader \
         cache compiled at another LP_NATIVE_VECTOR_WIDTH; see src/gpu/lavapipe.rs)",
        subgroups.reported_min,
        subgroups.reported_max
    );
    report(&format!(
        "shaders run at subgroup size {size} (adapter {}–{})",
        subgroups.reported_min, subgroups.reported_max
    ));
}
