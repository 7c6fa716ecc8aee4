//! Frame statistics and the position map (docs/MODEL.md §2), shared by the CPU and GPU paths.
//!
//! The GPU computes the same quantities in shaders; these host versions define them and feed
//! the CPU reference.

use crate::frame::{is_valid_sample, DepthKind, Frame};
use crate::{Error, Result};

/// The scale-normalisation statistics of one frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameStats {
    /// Mean of the valid coarse disparity, μS.
    pub mu_s: f64,
    /// Mean of the valid inverse depth, μD.
    pub mu_d: f64,
    /// Invalid disparity pixels (NaN, ±Inf, ≤ 0).
    pub invalid_disparity: usize,
    /// Invalid depth pixels.
    pub invalid_depth: usize,
}

/// The network's inverse-depth sample for a raw monocular sample, or None when invalid.
pub fn inverse_depth(raw: f32, kind: DepthKind) -> Option<f64> {
    if !is_valid_sample(raw) {
        return None;
    }
    let v = match kind {
        DepthKind::Depth => 1.0 / raw as f64,
        DepthKind::InverseDepth => raw as f64,
    };
    // The GPU works in f32: an inverse that overflows f32 is invalid there, so it is here too.
    (v.is_finite() && v > 0.0 && (v as f32).is_finite()).then_some(v)
}

/// Computes μS and μD over the valid pixels, in f64; a map with no valid pixel is an error.
pub fn frame_stats(frame: &Frame<'_>) -> Result<FrameStats> {
    let (mut sum_s, mut n_s) = (0.0f64, 0usize);
    for &v in frame.disparity {
        if is_valid_sample(v) {
            sum_s += v as f64;
            n_s += 1;
        }
    }
    let (mut sum_d, mut n_d) = (0.0f64, 0usize);
    for &v in frame.depth {
        if let Some(inv) = inverse_depth(v, frame.depth_kind) {
            sum_d += inv;
            n_d += 1;
        }
    }
    if n_s == 0 {
        return Err(Error::NoValidPixels { what: "disparity" });
    }
    if n_d == 0 {
        return Err(Error::NoValidPixels { what: "depth" });
    }
    let n = frame.pixel_count();
    Ok(FrameStats {
        mu_s: sum_s / n_s as f64,
        mu_d: sum_d / n_d as f64,
        invalid_disparity: n - n_s,
        invalid_depth: n - n_d,
    })
}

/// The sine position map `[2N, hp, wp]` on the padded canvas (docs/MODEL.md §2 step 5).
pub fn position_map(canvas_height: usize, canvas_width: usize, per_axis: usize) -> Vec<f32> {
    let plane = canvas_height * canvas_width;
    let mut out = vec![0.0f32; 2 * per_axis * plane];
    let tau = std::f64::consts::TAU;
    for k in 0..per_axis / 2 {
        let t = 10000f64.powf(2.0 * k as f64 / per_axis as f64);
        for i in 0..canvas_height {
            let y = (i + 1) as f64 / canvas_height as f64 * tau / t;
            for j in 0..canvas_width {
                let x = (j + 1) as f64 / canvas_width as f64 * tau / t;
                let p = i * canvas_width + j;
                out[(2 * k) * plane + p] = y.sin() as f32;
                out[(2 * k + 1) * plane + p] = y.cos() as f32;
                out[(per_axis + 2 * k) * plane + p] = x.sin() as f32;
                out[(per_axis + 2 * k + 1) * plane + p] = x.cos() as f32;
            }
        }
    }
    out
}
