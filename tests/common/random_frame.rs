//! Deterministic random frames for GPU-vs-CPU comparisons.

/// Owned buffers of a random frame with a few invalid pixels of every kind.
pub struct RandomFrame {
    pub width: usize,
    pub height: usize,
    pub rgb: Vec<f32>,
    pub disparity: Vec<f32>,
    pub depth: Vec<f32>,
}

struct Lcg(u64);

impl Lcg {
    fn unit(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 40) as f32) / (1u64 << 24) as f32
    }
}

impl RandomFrame {
    pub fn new(width: usize, height: usize, seed: u64) -> Self {
        let mut rng = Lcg(seed ^ 0x5eed);
        let n = width * height;
        let rgb = (0..n * 3).map(|_| rng.unit()).collect();
        let invalid = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY, 0.0, -3.0];
        let map = |lo: f32, hi: f32, rng: &mut Lcg| -> Vec<f32> {
            (0..n)
                .map(|i| {
                    // Pixel 0 stays valid so no map is ever entirely invalid.
                    if i > 0 && rng.unit() < 0.06 {
                        invalid[(rng.unit() * invalid.len() as f32) as usize % invalid.len()]
                    } else {
                        lo + (hi - lo) * rng.unit()
                    }
                })
                .collect()
        };
        let disparity = map(2.0, 60.0, &mut rng);
        let depth = map(40.0, 150.0, &mut rng);
        Self {
            width,
            height,
            rgb,
            disparity,
            depth,
        }
    }

    /// Makes the valid depth follow the disparity as a monocular network's would: inverse
    /// depth an affine function of it (slope and offset of the caller's choosing) with 5 %
    /// noise and 20 % outliers, so the depth alignment of docs/MODEL.md §2 step 3b has a
    /// well-posed fit. Invalid pixels stay invalid.
    pub fn with_correlated_depth(mut self, slope: f32, offset: f32, seed: u64) -> Self {
        let mut rng = Lcg(seed ^ 0xa11e);
        for (depth, &disparity) in self.depth.iter_mut().zip(&self.disparity) {
            if !(depth.is_finite() && *depth > 0.0) {
                continue;
            }
            let s = if disparity.is_finite() && disparity > 0.0 {
                disparity
            } else {
                30.0
            };
            let inverse = if rng.unit() < 0.2 {
                (0.5 + 60.0 * rng.unit()) * slope + offset
            } else {
                (slope * s + offset) * (0.95 + 0.1 * rng.unit())
            };
            *depth = 1.0 / inverse.max(1e-3);
        }
        self
    }

    pub fn frame(&self, depth_kind: dgor_gpu::DepthKind) -> dgor_gpu::Frame<'_> {
        dgor_gpu::Frame {
            width: self.width,
            height: self.height,
            rgb: &self.rgb,
            disparity: &self.disparity,
            depth: &self.depth,
            depth_kind,
        }
    }
}

/// The largest finite |v| of `values` (0 when none is finite).
pub fn max_abs(values: &[f32]) -> f64 {
    values
        .iter()
        .filter(|v| v.is_finite())
        .fold(0.0f64, |m, v| m.max(v.abs() as f64))
}

/// The refined-disparity (or inverse-depth) tolerance against the f64 CPU reference on random
/// weights and random frames: 1e-3 px, or `ulps` f32 ulps of the largest `reference` value.
/// Random weights push refined values into the hundreds, and there the mask's rounding times
/// |S − D̂| alone passes 1e-3 px: ~2e-6 × 300 px for the direct sums, ~6e-6 × 300 px for
/// Winograd F(6×6, 3×3), whose transforms round about four times as much as F(4×4) did. The
/// golden fixtures, realistic in scale, are held to 1e-3 px for every variant.
pub fn random_tolerance(reference: &[f32], ulps: f64) -> f64 {
    1e-3f64.max(ulps * f32::EPSILON as f64 * max_abs(reference))
}

/// f32 ulps of the largest refined value [`random_tolerance`] allows the default kernels
/// (Winograd F(6×6, 3×3) where the device has subgroups).
pub const DEFAULT_ULPS: f64 = 128.0;

/// Max |a − b|, infinite when either side is not finite.
pub fn max_abs_diff(a: &[f32], b: &[f32]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(&x, &y)| {
            if x.is_finite() && y.is_finite() {
                (x as f64 - y as f64).abs()
            } else {
                f64::INFINITY
            }
        })
        .fold(0.0, f64::max)
}
