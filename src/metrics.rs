//! The paper's evaluation metrics: end-point error, Bad3 and depth RMSE, over a ground truth's
//! valid pixels, optionally restricted to a mask.
//!
//! A pixel is evaluated where the ground truth is valid (finite and > 0, as docs/MODEL.md §1
//! defines validity) and the mask, if any, is set. Of those, pixels where the prediction is
//! invalid by the same rule are not scored but counted, so a map with holes reports its density
//! instead of a silently better error.

use crate::frame::is_valid_sample;
use crate::{Error, Result};

/// An error above this many pixels makes a pixel "bad" (Bad3).
pub const BAD_THRESHOLD_PX: f64 = 3.0;

/// Stereo calibration, to turn disparity into metric depth: `depth = focal · baseline / d`.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "cli", derive(serde::Serialize))]
pub struct Calibration {
    /// Focal length in pixels.
    pub focal_px: f64,
    /// Baseline in millimetres.
    pub baseline_mm: f64,
}

impl Calibration {
    /// Depth in millimetres of a (positive) disparity in pixels.
    pub fn depth_mm(&self, disparity_px: f64) -> f64 {
        self.focal_px * self.baseline_mm / disparity_px
    }
}

/// The metrics of one prediction over one pixel set.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "cli", derive(serde::Serialize))]
pub struct Metrics {
    /// Pixels with valid ground truth (inside the mask).
    pub evaluated: usize,
    /// Of those, pixels where the prediction is invalid; they are not scored.
    pub invalid_prediction: usize,
    /// Mean |prediction − ground truth| in pixels; `None` when nothing was scored.
    pub epe_px: Option<f64>,
    /// Share of scored pixels with an error above [`BAD_THRESHOLD_PX`], in percent.
    pub bad3_percent: Option<f64>,
    /// Root mean square depth error in millimetres, given a calibration.
    pub depth_rmse_mm: Option<f64>,
}

impl Metrics {
    /// Pixels that were scored.
    pub fn scored(&self) -> usize {
        self.evaluated - self.invalid_prediction
    }

    /// Scored share of the evaluated pixels, in percent (`None` when none were evaluated).
    pub fn density_percent(&self) -> Option<f64> {
        (self.evaluated > 0).then(|| 100.0 * self.scored() as f64 / self.evaluated as f64)
    }
}

/// Scores `prediction` against `ground_truth` (same length), within `mask` when given.
pub fn evaluate(
    prediction: &[f32],
    ground_truth: &[f32],
    mask: Option<&[bool]>,
    calibration: Option<Calibration>,
) -> Result<Metrics> {
    if prediction.len() != ground_truth.len() {
        return Err(Error::InvalidInput(format!(
            "prediction has {} pixels, ground truth {}",
            prediction.len(),
            ground_truth.len()
        )));
    }
    if let Some(mask) = mask {
        if mask.len() != ground_truth.len() {
            return Err(Error::InvalidInput(format!(
                "mask has {} pixels, ground truth {}",
                mask.len(),
                ground_truth.len()
            )));
        }
    }
    let (mut evaluated, mut invalid, mut bad) = (0usize, 0usize, 0usize);
    let (mut abs_sum, mut depth_sq_sum) = (0.0f64, 0.0f64);
    for (i, (&p, &g)) in prediction.iter().zip(ground_truth).enumerate() {
        if !is_valid_sample(g) || mask.is_some_and(|m| !m[i]) {
            continue;
        }
        evaluated += 1;
        if !is_valid_sample(p) {
            invalid += 1;
            continue;
        }
        let error = (p as f64 - g as f64).abs();
        abs_sum += error;
        if error > BAD_THRESHOLD_PX {
            bad += 1;
        }
        if let Some(c) = calibration {
            let e = c.depth_mm(p as f64) - c.depth_mm(g as f64);
            depth_sq_sum += e * e;
        }
    }
    let scored = evaluated - invalid;
    let mean = |sum: f64| (scored > 0).then(|| sum / scored as f64);
    Ok(Metrics {
        evaluated,
        invalid_prediction: invalid,
        epe_px: mean(abs_sum),
        bad3_percent: mean(100.0 * bad as f64),
        depth_rmse_mm: calibration.and(mean(depth_sq_sum)).map(f64::sqrt),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_errors_give_known_metrics() {
        let gt = [10.0, 20.0, 40.0, f32::NAN, 0.0];
        let pred = [11.0, 15.0, 40.0, 5.0, 5.0];
        let calibration = Calibration {
            focal_px: 100.0,
            baseline_mm: 4.0,
        };
        let m = evaluate(&pred, &gt, None, Some(calibration)).unwrap();
        assert_eq!((m.evaluated, m.invalid_prediction, m.scored()), (3, 0, 3));
        let epe = m.epe_px.unwrap();
        assert!((epe - 2.0).abs() < 1e-12, "EPE {epe}, expected 2");
        let bad = m.bad3_percent.unwrap();
        assert!(
            (bad - 100.0 / 3.0).abs() < 1e-9,
            "Bad3 {bad}, expected 33.3"
        );
        // Depths 40 vs 36.36…, 20 vs 26.66…, 10 vs 10 (mm).
        let e1 = 400.0 / 10.0 - 400.0 / 11.0;
        let e2 = 400.0 / 20.0 - 400.0 / 15.0;
        let want = ((e1 * e1 + e2 * e2) / 3.0f64).sqrt();
        let got = m.depth_rmse_mm.unwrap();
        assert!((got - want).abs() < 1e-9, "RMSE {got}, expected {want}");
    }

    #[test]
    fn mask_and_invalid_predictions_restrict_the_scored_pixels() {
        let gt = [10.0, 20.0, 30.0, 40.0];
        let pred = [10.0, f32::INFINITY, 35.0, 40.0];
        let mask = [false, true, true, false];
        let m = evaluate(&pred, &gt, Some(&mask), None).unwrap();
        assert_eq!((m.evaluated, m.invalid_prediction), (2, 1));
        assert_eq!(m.epe_px, Some(5.0));
        assert_eq!(m.bad3_percent, Some(100.0));
        assert_eq!(m.density_percent(), Some(50.0));
        assert_eq!(m.depth_rmse_mm, None);
        let none = evaluate(&pred, &gt, Some(&[false; 4]), None).unwrap();
        assert_eq!(
            (none.evaluated, none.epe_px, none.density_percent()),
            (0, None, None)
        );
        assert!(evaluate(&pred, &gt[..3], None, None).is_err());
        assert!(evaluate(&pred, &gt, Some(&mask[..2]), None).is_err());
    }
}
