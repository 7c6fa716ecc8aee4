//! The CPU reference forward pass: docs/MODEL.md implemented literally, clarity before speed.
//!
//! It is the oracle the GPU engine is tested against. Convolutions accumulate in f64 so that
//! its own rounding is far below the tolerances it is used to check.

use crate::frame::{is_valid_sample, Frame, Refined};
use crate::model::{canvas_size, DrmLayer, LayerKind, ModelConfig, LEAKY_SLOPE};
use crate::preprocess::{
    depth_fit, fill_fit, frame_stats, inverse_depth, position_map, DepthFit, FrameStats,
};
use crate::weights::{FoldedLayer, Weights};
use crate::Result;

mod half;

pub use half::refine_half;

/// A channels-first tensor `[channels, height, width]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Tensor {
    /// Planes.
    pub channels: usize,
    /// Rows.
    pub height: usize,
    /// Columns.
    pub width: usize,
    /// `channels·height·width` values, plane after plane.
    pub data: Vec<f32>,
}

impl Tensor {
    fn zeros(channels: usize, height: usize, width: usize) -> Self {
        Self {
            channels,
            height,
            width,
            data: vec![0.0; channels * height * width],
        }
    }

    fn plane(&self, c: usize) -> &[f32] {
        let n = self.height * self.width;
        &self.data[c * n..(c + 1) * n]
    }

    /// Stacks tensors of one size along the channel axis.
    fn concat(parts: &[&Tensor]) -> Self {
        let (h, w) = (parts[0].height, parts[0].width);
        let mut out = Tensor::zeros(0, h, w);
        for p in parts {
            assert_eq!((p.height, p.width), (h, w), "concat of mismatched planes");
            out.channels += p.channels;
            out.data.extend_from_slice(&p.data);
        }
        out
    }
}

/// Every intermediate of one forward pass, named as in docs/MODEL.md §8.
#[derive(Clone, Debug)]
pub struct Trace {
    /// μS, μD and the invalid counts.
    pub stats: FrameStats,
    /// §2 step 3b's affine map of `d` (identity without alignment).
    pub depth_fit: DepthFit,
    /// §4.4's fill fit (the identity unless the checkpoint aligns the fill on a dense frame).
    pub fill_fit: DepthFit,
    /// Padded normalised image `[3, Hp, Wp]`.
    pub image_normalized: Tensor,
    /// `[2N, Hp, Wp]`.
    pub position_map: Tensor,
    /// Padded normalised disparity `[1, Hp, Wp]`.
    pub s: Tensor,
    /// Padded normalised inverse depth `[1, Hp, Wp]`.
    pub d: Tensor,
    /// OPM logit.
    pub mask_logit: Tensor,
    /// M = σ(logit), the weight on the stereo disparity.
    pub mask: Tensor,
    /// The weight the fusion uses: M where the stereo input is valid, 0 where `s = 0` (§4.3).
    pub stereo_weight: Tensor,
    /// conv2(conv1(x)) `[12, Hp/2, Wp/2]`.
    pub drm_pre: Tensor,
    /// conv4(conv3(pre)) `[12, Hp/4, Wp/4]`.
    pub drm_low: Tensor,
    /// LReLU(conv5(low) + pre).
    pub drm_post: Tensor,
    /// LReLU(conv6(post)) `[6, Hp, Wp]`.
    pub drm_up: Tensor,
    /// K.
    pub scale: Tensor,
    /// B.
    pub shift: Tensor,
    /// d̂ = K·d + B.
    pub refined_inverse_depth_normalized: Tensor,
    /// ŝ = W·s + (1−W)·d̂ with W = `stereo_weight`.
    pub refined_disparity_normalized: Tensor,
    /// The cropped outputs.
    pub refined: Refined,
}

/// Runs the reference on one frame and returns only the outputs.
pub fn refine(weights: &Weights, frame: &Frame<'_>) -> Result<Refined> {
    Ok(trace(weights, frame)?.refined)
}

/// Runs the reference on one frame and keeps every intermediate.
pub fn trace(weights: &Weights, frame: &Frame<'_>) -> Result<Trace> {
    let Prepared {
        stats,
        fit,
        image_normalized,
        s,
        d,
    } = prepare(weights.config(), frame)?;
    let (h, w) = (frame.height, frame.width);
    let (hp, wp) = (s.height, s.width);
    let position_map = position_tensor(weights.config(), hp, wp);

    let net = network(weights, &image_normalized, &position_map, &d, &s);
    let kb = &net.drm[DrmLayer::Head.index()];
    let scale = Tensor {
        channels: 1,
        height: hp,
        width: wp,
        data: kb.plane(0).to_vec(),
    };
    let shift = Tensor {
        channels: 1,
        height: hp,
        width: wp,
        data: kb.plane(1).to_vec(),
    };

    let Fused {
        stereo_weight,
        refined_inverse_depth_normalized,
        refined_disparity_normalized,
        fill_fit,
    } = fuse(
        weights,
        &stats,
        (&s, &d, &net.mask),
        (&scale, &shift),
        (h, w),
    );

    // §5 crop and rescale.
    let crop = |t: &Tensor, f: &dyn Fn(f64) -> f64| -> Vec<f32> {
        (0..h)
            .flat_map(|i| (0..w).map(move |j| (i, j)))
            .map(|(i, j)| f(t.data[i * wp + j] as f64) as f32)
            .collect()
    };
    let mu_s = stats.mu_s;
    let refined = Refined {
        width: w,
        height: h,
        refined_disparity: crop(&refined_disparity_normalized, &|v| mu_s * v),
        occlusion: crop(&stereo_weight, &|m| 1.0 - m),
        refined_inverse_depth: crop(&refined_inverse_depth_normalized, &|v| mu_s * v),
    };
    Ok(Trace {
        stats,
        depth_fit: fit,
        fill_fit,
        image_normalized,
        position_map,
        s,
        d,
        stereo_weight,
        drm_pre: net.drm_output(DrmLayer::Conv2),
        drm_low: net.drm_output(DrmLayer::Conv4),
        drm_post: net.drm_output(DrmLayer::Conv5),
        drm_up: net.drm_output(DrmLayer::Conv6),
        mask_logit: net.mask_logit,
        mask: net.mask,
        scale,
        shift,
        refined_inverse_depth_normalized,
        refined_disparity_normalized,
        refined,
    })
}

/// §4.3's fusion on the canvas, with §4.4's fill fit.
struct Fused {
    stereo_weight: Tensor,
    refined_inverse_depth_normalized: Tensor,
    refined_disparity_normalized: Tensor,
    fill_fit: DepthFit,
}

/// §4.3 and §4.4 from the canvas's `s`, `d`, `M`, `K`, `B`; the fill fit over the cropped
/// `h×w` frame.
fn fuse(
    weights: &Weights,
    stats: &FrameStats,
    (s, d, mask): (&Tensor, &Tensor, &Tensor),
    (scale, shift): (&Tensor, &Tensor),
    (h, w): (usize, usize),
) -> Fused {
    let (hp, wp) = (s.height, s.width);
    // §4.3 fusion, with §4.4's fill fit (identity unless the checkpoint asks for it).
    let mut refined_inverse_depth_normalized = Tensor::zeros(1, hp, wp);
    let mut refined_disparity_normalized = Tensor::zeros(1, hp, wp);
    let mut stereo_weight = Tensor::zeros(1, hp, wp);
    let mut dhat = vec![0.0f64; hp * wp];
    for (p, dh) in dhat.iter_mut().enumerate() {
        *dh = scale.data[p] as f64 * d.data[p] as f64 + shift.data[p] as f64;
        // a pixel without a stereo value is never trusted
        let m = if s.data[p] > 0.0 {
            mask.data[p] as f64
        } else {
            0.0
        };
        stereo_weight.data[p] = m as f32;
    }
    let cropped: Vec<(f64, f64, f64)> = (0..h)
        .flat_map(|i| (0..w).map(move |j| i * wp + j))
        .map(|p| {
            let at = |t: &Tensor| t.data[p] as f64;
            (at(s), dhat[p], at(&stereo_weight))
        })
        .collect();
    let fill_fit = fill_fit(weights.config().fill_alignment, stats, &cropped);
    for (p, &dh) in dhat.iter().enumerate() {
        let fill = fill_fit.apply_fill(dh);
        let m = stereo_weight.data[p] as f64;
        refined_inverse_depth_normalized.data[p] = fill as f32;
        refined_disparity_normalized.data[p] = (m * s.data[p] as f64 + (1.0 - m) * fill) as f32;
    }
    Fused {
        stereo_weight,
        refined_inverse_depth_normalized,
        refined_disparity_normalized,
        fill_fit,
    }
}

/// §2: a frame's statistics, depth fit and padded network inputs.
struct Prepared {
    stats: FrameStats,
    fit: DepthFit,
    image_normalized: Tensor,
    s: Tensor,
    d: Tensor,
}

/// §2 steps 1–4 on a validated frame.
fn prepare(config: &ModelConfig, frame: &Frame<'_>) -> Result<Prepared> {
    frame.validate()?;
    let stats = frame_stats(frame)?;
    let canvas = canvas_size(frame.size());
    let fit = depth_fit(frame, &stats, config.depth_alignment);
    let (image_normalized, s, d) =
        normalise_and_pad(config, frame, &stats, fit, canvas.height, canvas.width);
    Ok(Prepared {
        stats,
        fit,
        image_normalized,
        s,
        d,
    })
}

/// §3 the position map of an `hp×wp` canvas, `[2N, hp, wp]`.
fn position_tensor(config: &ModelConfig, hp: usize, wp: usize) -> Tensor {
    Tensor {
        channels: 2 * config.position_channels_per_axis,
        height: hp,
        width: wp,
        data: position_map(hp, wp, config.position_channels_per_axis),
    }
}

/// What the network computes on a canvas: the OPM's logit and mask, each DRM layer's output.
struct NetworkOutputs {
    mask_logit: Tensor,
    mask: Tensor,
    /// In `model::drm_layers` order; the head's is K and B.
    drm: Vec<Tensor>,
}

impl NetworkOutputs {
    fn drm_output(&self, layer: DrmLayer) -> Tensor {
        self.drm[layer.index()].clone()
    }
}

/// §4.1 the OPM, then §4.2 the DRM, walking the layer lists (a layer with a skip adds that
/// layer's output before its LeakyReLU: conv5 adds conv2's).
fn network(
    weights: &Weights,
    image: &Tensor,
    position_map: &Tensor,
    d: &Tensor,
    s: &Tensor,
) -> NetworkOutputs {
    let mut x = Tensor::concat(&[image, position_map, d, s]);
    let (head, blocks) = weights.opm().split_last().expect("OPM has layers");
    for layer in blocks {
        x = apply(layer, &x);
    }
    let mask_logit = apply(head, &x);
    let mask = map(&mask_logit, |v| 1.0 / (1.0 + (-v).exp()));
    let mut x = Tensor::concat(&[image, &mask, d, s]);
    let mut drm: Vec<Tensor> = Vec::with_capacity(weights.drm().len());
    for layer in weights.drm() {
        x = apply(layer, &x);
        if let Some(skip) = layer.spec.skip {
            for (p, skip) in x.data.iter_mut().zip(&drm[skip.index()].data) {
                *p = leaky_relu(*p + *skip);
            }
        }
        drm.push(x.clone());
    }
    NetworkOutputs {
        mask_logit,
        mask,
        drm,
    }
}

/// docs/MODEL.md §2 steps 1–4: the image, `s` and `d` normalised at the frame's size (`d`
/// aligned by `fit`, step 3b), then replicate-padded right and bottom to the `hp×wp` canvas.
fn normalise_and_pad(
    config: &ModelConfig,
    frame: &Frame<'_>,
    stats: &FrameStats,
    fit: DepthFit,
    hp: usize,
    wp: usize,
) -> (Tensor, Tensor, Tensor) {
    let (h, w) = (frame.height, frame.width);
    let mut image_normalized = Tensor::zeros(3, hp, wp);
    let mut s = Tensor::zeros(1, hp, wp);
    let mut d = Tensor::zeros(1, hp, wp);
    for i in 0..hp {
        for j in 0..wp {
            let src = i.min(h - 1) * w + j.min(w - 1);
            let dst = i * wp + j;
            for c in 0..3 {
                let v = frame.rgb[src * 3 + c] as f64;
                let x = (v - config.image_mean[c] as f64) / config.image_std[c] as f64;
                image_normalized.data[c * hp * wp + dst] = x as f32;
            }
            let disp = frame.disparity[src];
            s.data[dst] = if is_valid_sample(disp) {
                (disp as f64 / stats.mu_s) as f32
            } else {
                0.0
            };
            d.data[dst] = inverse_depth(frame.depth[src], frame.depth_kind)
                .map_or(0.0, |v| fit.apply(v / stats.mu_d) as f32);
        }
    }
    (image_normalized, s, d)
}

fn leaky_relu(v: f32) -> f32 {
    if v >= 0.0 {
        v
    } else {
        LEAKY_SLOPE * v
    }
}

fn map(t: &Tensor, f: impl Fn(f32) -> f32) -> Tensor {
    Tensor {
        data: t.data.iter().map(|&v| f(v)).collect(),
        ..t.clone()
    }
}

/// One folded layer plus its activation.
fn apply(layer: &FoldedLayer, input: &Tensor) -> Tensor {
    assert_eq!(input.channels, layer.spec.cin, "{}", layer.spec.prefix);
    let mut out = match layer.spec.kind {
        LayerKind::Conv3x3 { stride } => conv3x3(layer, input, stride),
        LayerKind::Deconv4x4 => deconv4x4(layer, input),
    };
    if layer.spec.leaky_relu {
        out.data.iter_mut().for_each(|v| *v = leaky_relu(*v));
    }
    out
}

/// `out[o,y,x] = b[o] + Σ in[c, s·y−1+ky, s·x−1+kx] · W[o,c,ky,kx]`, zero outside the input.
fn conv3x3(layer: &FoldedLayer, input: &Tensor, stride: usize) -> Tensor {
    let (cin, cout) = (layer.spec.cin, layer.spec.cout);
    let (ih, iw) = (input.height, input.width);
    let (oh, ow) = (ih.div_ceil(stride), iw.div_ceil(stride));
    // Repack to [ky][kx][c][o] so the innermost loop runs over contiguous output channels.
    let mut packed = vec![0.0f64; 9 * cin * cout];
    for o in 0..cout {
        for c in 0..cin {
            for k in 0..9 {
                packed[(k * cin + c) * cout + o] = layer.weight[(o * cin + c) * 9 + k] as f64;
            }
        }
    }
    let mut out = Tensor::zeros(cout, oh, ow);
    let mut acc = vec![0.0f64; cout];
    for y in 0..oh {
        for x in 0..ow {
            acc.iter_mut()
                .zip(&layer.bias)
                .for_each(|(a, &b)| *a = b as f64);
            for ky in 0..3 {
                let Some(iy) = (stride * y + ky).checked_sub(1).filter(|&v| v < ih) else {
                    continue;
                };
                for kx in 0..3 {
                    let Some(ix) = (stride * x + kx).checked_sub(1).filter(|&v| v < iw) else {
                        continue;
                    };
                    for c in 0..cin {
                        let v = input.data[(c * ih + iy) * iw + ix] as f64;
                        let row = &packed[((ky * 3 + kx) * cin + c) * cout..][..cout];
                        acc.iter_mut().zip(row).for_each(|(a, &wt)| *a += v * wt);
                    }
                }
            }
            for (o, &a) in acc.iter().enumerate() {
                out.data[(o * oh + y) * ow + x] = a as f32;
            }
        }
    }
    out
}

/// ConvTranspose2d k4 s2 p1: input `(iy, ix)` adds `W[c,o,ky,kx]` into `(2iy−1+ky, 2ix−1+kx)`.
fn deconv4x4(layer: &FoldedLayer, input: &Tensor) -> Tensor {
    let (cin, cout) = (layer.spec.cin, layer.spec.cout);
    let (ih, iw) = (input.height, input.width);
    let (oh, ow) = (2 * ih, 2 * iw);
    let mut acc = vec![0.0f64; cout * oh * ow];
    for (o, b) in layer.bias.iter().enumerate() {
        acc[o * oh * ow..(o + 1) * oh * ow].fill(*b as f64);
    }
    for c in 0..cin {
        for iy in 0..ih {
            for ix in 0..iw {
                let v = input.data[(c * ih + iy) * iw + ix] as f64;
                for ky in 0..4 {
                    let Some(y) = (2 * iy + ky).checked_sub(1).filter(|&y| y < oh) else {
                        continue;
                    };
                    for kx in 0..4 {
                        let Some(x) = (2 * ix + kx).checked_sub(1).filter(|&x| x < ow) else {
                            continue;
                        };
                        for o in 0..cout {
                            let wt = layer.weight[((c * cout + o) * 4 + ky) * 4 + kx] as f64;
                            acc[(o * oh + y) * ow + x] += v * wt;
                        }
                    }
                }
            }
        }
    }
    Tensor {
        channels: cout,
        height: oh,
        width: ow,
        data: acc.into_iter().map(|v| v as f32).collect(),
    }
}
