//! Frame statistics and the position map (docs/MODEL.md §2), shared by the CPU and GPU paths.
//!
//! The GPU computes the same quantities in shaders; these host versions define them and feed
//! the CPU reference.

use crate::frame::{is_valid_sample, DepthKind, Frame};
use crate::model::{DepthAlignment, FillAlignment};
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

/// Fits of the robust depth alignment (docs/MODEL.md §2 step 3b): one least-squares fit, then
/// reweighted ones.
pub const ALIGN_PASSES: usize = 4;
/// Residuals are weighted `1 / (1 + (r / (width·σ))²)`.
pub const ALIGN_CAUCHY_WIDTH: f64 = 1.0;
/// σ never drops below this (normalised units: 1 % of the mean disparity).
pub const ALIGN_SIGMA_FLOOR: f64 = 0.01;
/// Fewer qualifying pixels than this: no alignment.
pub const ALIGN_MIN_PIXELS: usize = 16;
/// A weighted variance of `d` at or below this: no alignment.
pub const ALIGN_MIN_VARIANCE: f64 = 1e-8;

/// The affine map §2 step 3b applies to the normalised inverse depth: `d' = slope·d + offset`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DepthFit {
    /// `a`.
    pub slope: f64,
    /// `c`.
    pub offset: f64,
}

impl DepthFit {
    /// No alignment: `d' = d`.
    pub const IDENTITY: Self = Self {
        slope: 1.0,
        offset: 0.0,
    };

    /// `d'` for a normalised `d`; an invalid pixel (`d = 0`) stays 0.
    pub fn apply(&self, d: f64) -> f64 {
        if d > 0.0 {
            self.slope * d + self.offset
        } else {
            0.0
        }
    }
}

/// The robust affine fit `s ≈ a·d + c` over pixels where both normalised maps are positive
/// (docs/MODEL.md §2 step 3b), in f64. Moments are taken about 1; the first fit weights every
/// pixel 1, later ones `1 / (1 + (r / (ALIGN_CAUCHY_WIDTH·σ))²)` with the previous fit's
/// residual `r` and weighted residual RMS `σ ≥ ALIGN_SIGMA_FLOOR`. Too few pixels, a
/// degenerate fit or a final slope that is not positive give [`DepthFit::IDENTITY`].
pub fn robust_depth_fit(pairs: &[(f64, f64)]) -> DepthFit {
    fit_with_passes(pairs, ALIGN_PASSES)
}

/// [`robust_depth_fit`] with `passes` fits (1: plain least squares).
fn fit_with_passes(pairs: &[(f64, f64)], passes: usize) -> DepthFit {
    let centred: Vec<(f64, f64)> = pairs
        .iter()
        .filter(|(s, d)| *s > 0.0 && *d > 0.0)
        .map(|(s, d)| (s - 1.0, d - 1.0))
        .collect();
    if centred.len() < ALIGN_MIN_PIXELS {
        return DepthFit::IDENTITY;
    }
    let (mut a, mut c, mut sigma) = (0.0f64, 0.0f64, 0.0f64);
    for pass in 0..passes {
        let mut m = [0.0f64; 6]; // Σw, Σw·d, Σw·s, Σw·d², Σw·d·s, Σw·s²
        for &(s, d) in &centred {
            let w = if pass == 0 {
                1.0
            } else {
                let r = (s - a * d - c) / (ALIGN_CAUCHY_WIDTH * sigma);
                1.0 / (1.0 + r * r)
            };
            m[0] += w;
            m[1] += w * d;
            m[2] += w * s;
            m[3] += w * d * d;
            m[4] += w * d * s;
            m[5] += w * s * s;
        }
        let (md, ms) = (m[1] / m[0], m[2] / m[0]);
        let vd = m[3] / m[0] - md * md;
        let cds = m[4] / m[0] - md * ms;
        let vs = m[5] / m[0] - ms * ms;
        // NaN (no weight left) counts as degenerate, too.
        if vd.is_nan() || vd <= ALIGN_MIN_VARIANCE {
            return DepthFit::IDENTITY;
        }
        a = cds / vd;
        c = ms - a * md;
        sigma = (vs - a * cds).max(0.0).sqrt().max(ALIGN_SIGMA_FLOOR);
    }
    let offset = c + 1.0 - a;
    if a.is_finite() && offset.is_finite() && a > 0.0 {
        DepthFit { slope: a, offset }
    } else {
        DepthFit::IDENTITY
    }
}

/// §4.4 refits the fill only where at least this share of the frame's pixels has valid stereo.
pub const FILL_DENSE_FRACTION: f64 = 0.98;
/// §4.4 fits on the pixels whose stereo weight `W` exceeds this.
pub const FILL_TRUST: f64 = 0.5;

impl DepthFit {
    /// §4.4's fill for a refined inverse depth `d̂`: `a·d̂ + c` where `d̂ > 0`, `d̂` elsewhere.
    pub fn apply_fill(&self, dh: f64) -> f64 {
        if dh > 0.0 {
            self.slope * dh + self.offset
        } else {
            dh
        }
    }
}

/// docs/MODEL.md §4.4 for one frame: with [`FillAlignment::TrustedDense`] and at least
/// [`FILL_DENSE_FRACTION`] of the frame's pixels with valid stereo, §2 step 3b's robust fit of
/// `s ≈ a·d̂ + c` over the pixels whose stereo weight exceeds [`FILL_TRUST`]; otherwise the
/// identity. `pixels` are the cropped frame's `(s, d̂, W)`, normalised; `stats` tells how many
/// of them had valid stereo.
pub fn fill_fit(
    alignment: FillAlignment,
    stats: &FrameStats,
    pixels: &[(f64, f64, f64)],
) -> DepthFit {
    let valid = pixels.len().saturating_sub(stats.invalid_disparity);
    if alignment == FillAlignment::None
        || (valid as f64) < FILL_DENSE_FRACTION * pixels.len() as f64
    {
        return DepthFit::IDENTITY;
    }
    let trusted: Vec<(f64, f64)> = pixels
        .iter()
        .filter(|&&(_, _, w)| w > FILL_TRUST)
        .map(|&(s, dh, _)| (s, dh))
        .collect();
    robust_depth_fit(&trusted)
}

/// §2 step 3b for one frame: the fit its checkpoint's alignment asks for.
pub fn depth_fit(frame: &Frame<'_>, stats: &FrameStats, alignment: DepthAlignment) -> DepthFit {
    match alignment {
        DepthAlignment::None => DepthFit::IDENTITY,
        DepthAlignment::RobustAffine => {
            let pairs: Vec<(f64, f64)> = frame
                .disparity
                .iter()
                .zip(frame.depth)
                .map(|(&s, &raw)| {
                    let s = if is_valid_sample(s) {
                        s as f64 / stats.mu_s
                    } else {
                        0.0
                    };
                    let d = inverse_depth(raw, frame.depth_kind).map_or(0.0, |v| v / stats.mu_d);
                    (s, d)
                })
                .collect();
            robust_depth_fit(&pairs)
        }
    }
}

/// The sine position map `[2N, hp, wp]` on the padded canvas (docs/MODEL.md §2 step 5).
pub fn position_map(canvas_height: usize, canvas_width: usize, per_axis: usize) -> Vec<f32> {
    let plane = canvas_height * canvas_width;
    let mut out = vec![0.0f32; 2 * per_axis * plane];
    for i in 0..canvas_height {
        let row = position_line(i, canvas_height, per_axis);
        for j in 0..canvas_width {
            let col = position_line(j, canvas_width, per_axis);
            let p = i * canvas_width + j;
            for n in 0..per_axis {
                out[n * plane + p] = row[n] as f32;
                out[(per_axis + n) * plane + p] = col[n] as f32;
            }
        }
    }
    out
}

/// The map is separable: its first N channels depend only on the row, the other N only on the
/// column. These are the N values of line `index` of `len` (a row of a canvas `len` rows tall,
/// or a column of one `len` wide), sine then cosine per frequency, in f64.
pub fn position_line(index: usize, len: usize, per_axis: usize) -> Vec<f64> {
    let tau = std::f64::consts::TAU;
    let mut out = vec![0.0; per_axis];
    for k in 0..per_axis / 2 {
        let t = 10000f64.powf(2.0 * k as f64 / per_axis as f64);
        let phase = (index + 1) as f64 / len as f64 * tau / t;
        out[2 * k] = phase.sin();
        out[2 * k + 1] = phase.cos();
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Pairs on `s = a·d + c` with ±1 % deterministic noise, every `outlier_every`-th pair
    /// moved far off it.
    fn line(a: f64, c: f64, n: usize, outlier_every: usize) -> Vec<(f64, f64)> {
        (0..n)
            .map(|i| {
                let d = 0.5 + (i as f64 * 0.618_034).fract();
                let noise = 0.01 * ((i as f64 * 0.754_877).fract() - 0.5);
                let s = if outlier_every > 0 && i % outlier_every == 0 {
                    0.2 + 2.0 * (i as f64 * 0.569_840).fract()
                } else {
                    a * d + c + noise
                };
                (s, d)
            })
            .collect()
    }

    #[test]
    fn the_robust_fit_recovers_a_line_despite_a_quarter_of_outliers() {
        let fit = robust_depth_fit(&line(1.7, -0.6, 4000, 4));
        assert!((fit.slope - 1.7).abs() < 0.02, "{fit:?}");
        assert!((fit.offset + 0.6).abs() < 0.02, "{fit:?}");
        // The plain least-squares fit alone is pulled far off by the same outliers.
        let plain = fit_with_passes(&line(1.7, -0.6, 4000, 4), 1);
        assert!((plain.slope - 1.7).abs() > 0.1, "{plain:?}");
    }

    #[test]
    fn the_fit_is_exact_on_a_clean_line() {
        let pairs: Vec<(f64, f64)> = (0..100)
            .map(|i| 0.5 + 0.01 * i as f64)
            .map(|d| (2.0 * d - 0.5, d))
            .collect();
        let fit = robust_depth_fit(&pairs);
        assert!(
            (fit.slope - 2.0).abs() < 1e-9 && (fit.offset + 0.5).abs() < 1e-9,
            "{fit:?}"
        );
    }

    #[test]
    fn too_few_pixels_a_flat_depth_or_a_falling_fit_give_the_identity() {
        let few = line(1.2, 0.0, ALIGN_MIN_PIXELS - 1, 0);
        assert_eq!(robust_depth_fit(&few), DepthFit::IDENTITY);
        let flat: Vec<(f64, f64)> = (0..100).map(|i| (0.5 + 0.01 * i as f64, 1.0)).collect();
        assert_eq!(robust_depth_fit(&flat), DepthFit::IDENTITY);
        let falling = line(-1.0, 2.0, 500, 0);
        assert_eq!(robust_depth_fit(&falling), DepthFit::IDENTITY);
        // Invalid pixels (0) do not count.
        let mut holes = line(1.2, 0.0, 500, 0);
        holes.iter_mut().skip(10).for_each(|p| p.0 = 0.0);
        assert_eq!(robust_depth_fit(&holes), DepthFit::IDENTITY);
    }

    #[test]
    fn applying_a_fit_keeps_invalid_pixels_at_zero() {
        let fit = DepthFit {
            slope: 2.0,
            offset: -0.5,
        };
        assert_eq!(fit.apply(0.0), 0.0);
        assert_eq!(fit.apply(1.0), 1.5);
    }
}
