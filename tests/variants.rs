//! Every kernel variant (each convolution variant, and Winograd with 64-bit storage words too)
//! against the golden fixtures and the CPU reference, the two word sizes against each other
//! (the same bits), the half-resolution mode against a CPU implementation of its definition, and
//! "no per-frame setup".
//!
//! Tolerances as for the default engine: ≤ 1e-3 px on refined disparity and refined inverse
//! depth, ≤ 1e-4 on occlusion; banded output equals whole-frame output to ≤ 1e-4.

mod common;

use common::random_frame::{max_abs, max_abs_diff, random_tolerance, RandomFrame, DEFAULT_ULPS};
use common::{case_paths, check_golden_outputs, gpu, report, Case};
use dgor_gpu::low_level::{supports_tiled, Subgroups};
use dgor_gpu::model::{canvas_size, LayerKind, LEAKY_SLOPE};
use dgor_gpu::preprocess::position_map;
use dgor_gpu::weights::FoldedLayer;
use dgor_gpu::{
    cpu, BandOptions, ConvAlgorithm, DepthAlignment, DepthKind, Frame, ModelConfig, Refined,
    Refiner, RefinerOptions, Resolution, Size, StorageWords, Weights,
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

// ---- The half-resolution definition on the CPU (ARCHITECTURE.md "Half-resolution mode") ----

/// Channels-first planes.
struct Planes {
    channels: usize,
    height: usize,
    width: usize,
    data: Vec<f64>,
}

impl Planes {
    fn zeros(channels: usize, height: usize, width: usize) -> Self {
        Self {
            channels,
            height,
            width,
            data: vec![0.0; channels * height * width],
        }
    }
    fn at(&self, c: usize, y: usize, x: usize) -> f64 {
        self.data[(c * self.height + y) * self.width + x]
    }
    fn concat(parts: &[&Planes]) -> Self {
        let mut out = Planes::zeros(0, parts[0].height, parts[0].width);
        for p in parts {
            out.channels += p.channels;
            out.data.extend_from_slice(&p.data);
        }
        out
    }
}

fn apply(layer: &FoldedLayer, x: &Planes) -> Planes {
    let (cin, cout) = (layer.spec.cin, layer.spec.cout);
    assert_eq!(x.channels, cin);
    let (ih, iw) = (x.height, x.width);
    let mut out = match layer.spec.kind {
        LayerKind::Conv3x3 { stride } => {
            let (oh, ow) = (ih.div_ceil(stride), iw.div_ceil(stride));
            let mut out = Planes::zeros(cout, oh, ow);
            for o in 0..cout {
                for y in 0..oh {
                    for xx in 0..ow {
                        let mut acc = layer.bias[o] as f64;
                        for c in 0..cin {
                            for k in 0..9 {
                                let (iy, ix) = (stride * y + k / 3, stride * xx + k % 3);
                                if iy >= 1 && ix >= 1 && iy - 1 < ih && ix - 1 < iw {
                                    acc += x.at(c, iy - 1, ix - 1)
                                        * layer.weight[(o * cin + c) * 9 + k] as f64;
                                }
                            }
                        }
                        out.data[(o * oh + y) * ow + xx] = acc;
                    }
                }
            }
            out
        }
        LayerKind::Deconv4x4 => {
            let (oh, ow) = (2 * ih, 2 * iw);
            let mut out = Planes::zeros(cout, oh, ow);
            for o in 0..cout {
                out.data[o * oh * ow..(o + 1) * oh * ow].fill(layer.bias[o] as f64);
            }
            for c in 0..cin {
                for iy in 0..ih {
                    for ix in 0..iw {
                        for k in 0..16 {
                            let (y, xx) = (2 * iy + k / 4, 2 * ix + k % 4);
                            if y >= 1 && xx >= 1 && y - 1 < oh && xx - 1 < ow {
                                for o in 0..cout {
                                    out.data[(o * oh + y - 1) * ow + xx - 1] += x.at(c, iy, ix)
                                        * layer.weight[(c * cout + o) * 16 + k] as f64;
                                }
                            }
                        }
                    }
                }
            }
            out
        }
    };
    if layer.spec.leaky_relu {
        out.data.iter_mut().for_each(|v| {
            *v = if *v >= 0.0 {
                *v
            } else {
                LEAKY_SLOPE as f64 * *v
            }
        });
    }
    out
}

/// (M, K, B) of the network on a canvas of normalised image, d and s.
fn network(weights: &Weights, image: &Planes, d: &Planes, s: &Planes) -> [Planes; 3] {
    let (h, w) = (image.height, image.width);
    let n = weights.config().position_channels_per_axis;
    let pos = Planes {
        channels: 2 * n,
        height: h,
        width: w,
        data: position_map(h, w, n).into_iter().map(f64::from).collect(),
    };
    let mut x = Planes::concat(&[image, &pos, d, s]);
    for layer in weights.opm() {
        x = apply(layer, &x);
    }
    x.data
        .iter_mut()
        .for_each(|v| *v = 1.0 / (1.0 + (-*v).exp()));
    let mask = x;
    let drm = weights.drm();
    let input = Planes::concat(&[image, &mask, d, s]);
    let pre = apply(&drm[1], &apply(&drm[0], &input));
    let low = apply(&drm[3], &apply(&drm[2], &pre));
    let mut post = apply(&drm[4], &low);
    for (p, k) in post.data.iter_mut().zip(&pre.data) {
        let v = *p + k;
        *p = if v >= 0.0 { v } else { LEAKY_SLOPE as f64 * v };
    }
    let kb = apply(&drm[6], &apply(&drm[5], &post));
    let plane = |c: usize| Planes {
        channels: 1,
        height: h,
        width: w,
        data: kb.data[c * h * w..(c + 1) * h * w].to_vec(),
    };
    [mask, plane(0), plane(1)]
}

/// The half-resolution mode, written out: 2×2 box filter of the full canvas, replicate padding
/// to a multiple of 4, the network, bilinear (half-pixel centres, clamped) upsampling of M, K,
/// B over the Hp/2 × Wp/2 half frame, fusion with the full-resolution s and d.
fn refine_half(weights: &Weights, frame: &Frame<'_>) -> Refined {
    let t = cpu::trace(weights, frame).expect("cpu trace");
    let (hp, wp) = (t.s.height, t.s.width);
    let full = |p: &cpu::Tensor| Planes {
        channels: p.channels,
        height: p.height,
        width: p.width,
        data: p.data.iter().map(|&v| v as f64).collect(),
    };
    let (image, s, d) = (full(&t.image_normalized), full(&t.s), full(&t.d));
    let (h2, w2) = (hp / 2, wp / 2);
    let canvas = canvas_size(Size::new(w2, h2));
    let (nh, nw) = (canvas.height, canvas.width);
    let down = |p: &Planes| {
        let mut out = Planes::zeros(p.channels, nh, nw);
        for c in 0..p.channels {
            for i in 0..nh {
                for j in 0..nw {
                    let (y, x) = (2 * i.min(h2 - 1), 2 * j.min(w2 - 1));
                    out.data[(c * nh + i) * nw + j] = (p.at(c, y, x)
                        + p.at(c, y, x + 1)
                        + p.at(c, y + 1, x)
                        + p.at(c, y + 1, x + 1))
                        / 4.0;
                }
            }
        }
        out
    };
    let [m, k, b] = network(weights, &down(&image), &down(&d), &down(&s));
    let axis = |o: usize, n: usize| {
        let f = (o as f64 * 0.5 - 0.25).clamp(0.0, (n - 1) as f64);
        let i0 = f.floor();
        (i0 as usize, ((i0 + 1.0) as usize).min(n - 1), f - i0)
    };
    let up = |p: &Planes, y: usize, x: usize| {
        let (y0, y1, wy) = axis(y, h2);
        let (x0, x1, wx) = axis(x, w2);
        let top = p.at(0, y0, x0) * (1.0 - wx) + p.at(0, y0, x1) * wx;
        let bottom = p.at(0, y1, x0) * (1.0 - wx) + p.at(0, y1, x1) * wx;
        top * (1.0 - wy) + bottom * wy
    };
    let (h, w) = (frame.height, frame.width);
    let mu_s = t.stats.mu_s;
    let mut out = Refined {
        width: w,
        height: h,
        refined_disparity: Vec::new(),
        occlusion: Vec::new(),
        refined_inverse_depth: Vec::new(),
    };
    for y in 0..h {
        for x in 0..w {
            let (mm, kk, bb) = (up(&m, y, x), up(&k, y, x), up(&b, y, x));
            // MODEL.md §4.3: a pixel without a stereo value is never trusted
            let mm = if s.at(0, y, x) > 0.0 { mm } else { 0.0 };
            let dh = kk * d.at(0, y, x) + bb;
            let sh = mm * s.at(0, y, x) + (1.0 - mm) * dh;
            out.refined_disparity.push((mu_s * sh) as f32);
            out.occlusion.push((1.0 - mm) as f32);
            out.refined_inverse_depth.push((mu_s * dh) as f32);
        }
    }
    out
}

#[test]
fn half_resolution_matches_its_cpu_definition() {
    let Some(ctx) = gpu() else { return };
    for (i, &(w, h)) in [(1, 1), (13, 7), (37, 50), (64, 40)].iter().enumerate() {
        let seed = 40 + i as u64;
        let weights = Weights::random(ModelConfig::default(), seed);
        let data = RandomFrame::new(w, h, seed);
        let frame = data.frame(DepthKind::Depth);
        let reference = refine_half(&weights, &frame);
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
