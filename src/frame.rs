//! What a caller hands in (one stereo frame on the CPU) and what it gets back.

use crate::{Error, Result};

/// How the monocular map is expressed (docs/MODEL.md §1).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum DepthKind {
    /// Depth up to unknown scale and shift, as LeReS writes it; the network uses `1/depth`.
    #[default]
    Depth,
    /// Already inverse depth (disparity-like: larger is nearer).
    #[cfg_attr(feature = "cli", value(name = "inverse"))]
    InverseDepth,
}

impl std::str::FromStr for DepthKind {
    type Err = Error;

    /// `depth` or `inverse` (the command line's spelling).
    fn from_str(text: &str) -> Result<Self> {
        match text.trim().to_ascii_lowercase().as_str() {
            "depth" => Ok(Self::Depth),
            "inverse" | "inverse-depth" => Ok(Self::InverseDepth),
            other => Err(Error::InvalidInput(format!(
                "depth kind {other:?}: expected depth or inverse"
            ))),
        }
    }
}

/// A `width × height` extent in pixels: frames, canvases, plans.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Size {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
}

impl Size {
    /// The size `width × height`.
    pub const fn new(width: usize, height: usize) -> Self {
        Self { width, height }
    }

    /// Pixels.
    pub fn pixels(self) -> u64 {
        (self.width * self.height) as u64
    }
}

impl std::str::FromStr for Size {
    type Err = Error;

    /// `WxH` (also `WXH`, `W×H`), both sides whole numbers ≥ 1, e.g. `640x512`.
    fn from_str(text: &str) -> Result<Self> {
        let invalid = || Error::InvalidInput(format!("{text:?}: expected WxH, e.g. 640x512"));
        let (w, h) = text.split_once(['x', 'X', '×']).ok_or_else(invalid)?;
        let side = |s: &str| {
            s.parse::<usize>()
                .ok()
                .filter(|&v| v >= 1)
                .ok_or_else(invalid)
        };
        Ok(Self::new(side(w)?, side(h)?))
    }
}

/// One frame: the left image, the coarse disparity and the monocular depth, all `height×width`.
#[derive(Clone, Copy, Debug)]
pub struct Frame<'a> {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Row-major interleaved RGB in `[0, 1]`, `height·width·3` values.
    pub rgb: &'a [f32],
    /// Coarse disparity in pixels, row-major; NaN, ±Inf and values ≤ 0 mark invalid pixels.
    pub disparity: &'a [f32],
    /// Monocular depth (or inverse depth, see `depth_kind`), row-major; same validity rule.
    pub depth: &'a [f32],
    /// What `depth` holds.
    pub depth_kind: DepthKind,
}

impl Frame<'_> {
    /// The frame's size.
    pub fn size(&self) -> Size {
        Size::new(self.width, self.height)
    }

    /// Pixels in the frame.
    pub fn pixel_count(&self) -> usize {
        self.width * self.height
    }

    /// Checks that the sizes are non-zero and the slices have the lengths the size implies.
    pub fn validate(&self) -> Result<()> {
        if self.width == 0 || self.height == 0 {
            return Err(Error::InvalidInput(format!(
                "frame is {}×{}; both sides must be at least 1",
                self.width, self.height
            )));
        }
        let n = self
            .width
            .checked_mul(self.height)
            .ok_or_else(|| Error::InvalidInput("frame size overflows".into()))?;
        let check = |what: &str, len: usize, expected: usize| {
            if len == expected {
                Ok(())
            } else {
                Err(Error::InvalidInput(format!(
                    "{what} has {len} values, expected {expected} for a {}×{} frame",
                    self.width, self.height
                )))
            }
        };
        check("rgb", self.rgb.len(), n * 3)?;
        check("disparity", self.disparity.len(), n)?;
        check("depth", self.depth.len(), n)
    }
}

/// The refined maps, `height×width`, row-major (docs/MODEL.md §5).
#[derive(Clone, Debug, PartialEq)]
pub struct Refined {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Refined disparity in pixels (`μS·ŝ`).
    pub refined_disparity: Vec<f32>,
    /// "Stereo not trusted": `1 − W`, the share of each pixel's result not taken from the stereo
    /// (`1 − M`, and 1 where the stereo input is invalid; docs/MODEL.md §4.3). High at
    /// occlusions and wherever else the network distrusts the stereo; not a calibrated
    /// occlusion probability.
    pub occlusion: Vec<f32>,
    /// Refined inverse depth in disparity units (`μS·d̂`).
    pub refined_inverse_depth: Vec<f32>,
}

/// True when a disparity or depth sample can be used (finite and positive).
pub fn is_valid_sample(v: f32) -> bool {
    v.is_finite() && v > 0.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_as_w_by_h_and_refuse_anything_else() {
        for text in ["640x512", "640X512", "640×512"] {
            assert_eq!(text.parse::<Size>().unwrap(), Size::new(640, 512), "{text}");
        }
        for bad in [
            "640",
            "640x",
            "x512",
            "0x512",
            "640x0",
            "axb",
            "-1x2",
            "640x512x3",
        ] {
            let err = bad.parse::<Size>().unwrap_err();
            assert!(
                matches!(&err, Error::InvalidInput(m) if m.contains("expected WxH")),
                "{bad}: {err}"
            );
        }
    }
}
