//! The half-resolution mode's definition on the CPU (ARCHITECTURE.md "Half-resolution mode"):
//! the oracle of the GPU's `Resolution::Half`, an approximation outside the model contract.

use super::{network, position_tensor, prepare, Prepared, Tensor};
use crate::frame::{Frame, Refined, Size};
use crate::model::{canvas_size, DrmLayer};
use crate::preprocess::fill_fit;
use crate::weights::Weights;
use crate::Result;

/// The half-resolution mode, written out: the 2×2 box filter of the full canvas, replicate
/// padding to a multiple of 4, the network there, bilinear (half-pixel centres, clamped)
/// upsampling of M, K and B over the Hp/2 × Wp/2 half frame, and the fusion with the
/// full-resolution `s` and `d` (§4.3: a pixel without a stereo value is never trusted), with
/// §4.4's fill fit over those full-resolution `s`, `d̂` and `W`.
pub fn refine_half(weights: &Weights, frame: &Frame<'_>) -> Result<Refined> {
    let Prepared {
        stats,
        image_normalized,
        s,
        d,
        ..
    } = prepare(weights.config(), frame)?;
    let (h2, w2) = (s.height / 2, s.width / 2);
    let network_canvas = canvas_size(Size::new(w2, h2));
    let down = |t: &Tensor| downsample(t, h2, w2, network_canvas);
    let position = position_tensor(
        weights.config(),
        network_canvas.height,
        network_canvas.width,
    );
    let net = network(
        weights,
        &down(&image_normalized),
        &position,
        &down(&d),
        &down(&s),
    );
    let kb = &net.drm[DrmLayer::Head.index()];
    let (h, w) = (frame.height, frame.width);
    let mut out = Refined {
        width: w,
        height: h,
        refined_disparity: Vec::with_capacity(h * w),
        occlusion: Vec::with_capacity(h * w),
        refined_inverse_depth: Vec::with_capacity(h * w),
    };
    let at = |t: &Tensor, c: usize, y: usize, x: usize| t.data[(c * t.height + y) * t.width + x];
    // (s, d̂, W) at every frame pixel, then §4.4's fill fit over them (as the full mode does).
    let pixels: Vec<(f64, f64, f64)> = (0..h)
        .flat_map(|y| (0..w).map(move |x| (y, x)))
        .map(|(y, x)| {
            let up = |t: &Tensor, c: usize| bilinear(t, c, (y, x), (h2, w2));
            let (sv, dv) = (at(&s, 0, y, x) as f64, at(&d, 0, y, x) as f64);
            let m = if sv > 0.0 { up(&net.mask, 0) } else { 0.0 };
            (sv, up(kb, 0) * dv + up(kb, 1), m)
        })
        .collect();
    let fit = fill_fit(weights.config().fill_alignment, &stats, &pixels);
    for &(sv, dh, m) in &pixels {
        let fill = fit.apply_fill(dh);
        let sh = m * sv + (1.0 - m) * fill;
        out.refined_disparity.push((stats.mu_s * sh) as f32);
        out.occlusion.push((1.0 - m) as f32);
        out.refined_inverse_depth.push((stats.mu_s * fill) as f32);
    }
    Ok(out)
}

/// 2×2 means of the `2h2 × 2w2` top-left of `t`, replicate-padded to `canvas`.
fn downsample(t: &Tensor, h2: usize, w2: usize, canvas: Size) -> Tensor {
    let (nh, nw) = (canvas.height, canvas.width);
    let mut out = Tensor::zeros(t.channels, nh, nw);
    let at = |c: usize, y: usize, x: usize| t.data[(c * t.height + y) * t.width + x] as f64;
    for c in 0..t.channels {
        for i in 0..nh {
            for j in 0..nw {
                let (y, x) = (2 * i.min(h2 - 1), 2 * j.min(w2 - 1));
                let mean =
                    (at(c, y, x) + at(c, y, x + 1) + at(c, y + 1, x) + at(c, y + 1, x + 1)) / 4.0;
                out.data[(c * nh + i) * nw + j] = mean as f32;
            }
        }
    }
    out
}

/// Channel `c` of a half-resolution map at full-resolution pixel `(y, x)`: bilinear with
/// half-pixel centres over the `h2 × w2` half frame, clamped at its edges.
fn bilinear(t: &Tensor, c: usize, (y, x): (usize, usize), (h2, w2): (usize, usize)) -> f64 {
    let axis = |o: usize, n: usize| {
        let f = (o as f64 * 0.5 - 0.25).clamp(0.0, (n - 1) as f64);
        let i0 = f.floor();
        (i0 as usize, ((i0 + 1.0) as usize).min(n - 1), f - i0)
    };
    let at = |y: usize, x: usize| t.data[(c * t.height + y) * t.width + x] as f64;
    let (y0, y1, wy) = axis(y, h2);
    let (x0, x1, wx) = axis(x, w2);
    let top = at(y0, x0) * (1.0 - wx) + at(y0, x1) * wx;
    let bottom = at(y1, x0) * (1.0 - wx) + at(y1, x1) * wx;
    top * (1.0 - wy) + bottom * wy
}
