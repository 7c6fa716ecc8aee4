//! The file formats of the command line and the bindings: reading the left image, the disparity
//! and depth maps (OpenEXR, PFM, float TIFF, `.npy`, grey PNG) and OpenCV's Q matrix, writing the
//! refined maps and the preview, always through a temporary file and a rename.
//!
//! Every reader checks the image size against [`Limits`] from the header, before it allocates
//! the pixels, so a corrupt or hostile header cannot make it reserve gigabytes. The `decode_*`
//! functions work on bytes (the fuzz targets call them); the `read_*` functions add the path to
//! every error.

pub mod calibration;
pub mod left;
pub mod map;
pub mod npy;
pub mod openexr;
pub mod output;
pub mod pfm;
pub mod preview;
pub mod tiff_map;
pub mod turbo;

mod font;

use std::path::Path;

use crate::{Error, Result};

pub use calibration::{decode_q_matrix, read_q_matrix};
pub use left::{decode_left, read_left, RgbImage};
pub use map::{decode_map, read_map, read_mask, read_nonzero_mask, Map, MapFormat, MapOptions};
pub use output::{stage, write_atomic, OutputFormat, PendingWrite};
pub use preview::{encode_preview, PreviewInputs};

/// The largest image the readers accept.
///
/// The default (16384 on a side, 2^26 pixels) is far above any endoscope or stereo benchmark
/// frame and keeps a single map below 256 MiB of f32.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// Columns at most.
    pub max_width: u64,
    /// Rows at most.
    pub max_height: u64,
    /// `width · height` at most.
    pub max_pixels: u64,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_width: 16384,
            max_height: 16384,
            max_pixels: 1 << 26,
        }
    }
}

impl Limits {
    /// Refuses zero-sized images and images beyond the limits, with a message that gives both.
    pub fn check(&self, width: u64, height: u64) -> std::result::Result<(), String> {
        if width == 0 || height == 0 {
            return Err(format!(
                "image is {width}×{height}; both sides must be at least 1"
            ));
        }
        let pixels = width.saturating_mul(height);
        if width > self.max_width || height > self.max_height || pixels > self.max_pixels {
            return Err(format!(
                "image is {width}×{height}, larger than the limit of {}×{} and {} pixels",
                self.max_width, self.max_height, self.max_pixels
            ));
        }
        Ok(())
    }
}

/// Reads a whole file, with the path in the error.
pub(crate) fn read_bytes(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Wraps a decoder's reason into [`Error::Format`] for `path`.
pub(crate) fn format_error(path: &Path) -> impl FnOnce(String) -> Error + '_ {
    move |reason| Error::Format {
        path: path.to_path_buf(),
        reason,
    }
}

/// The lower-case extension of `path`, or "" when it has none.
pub fn extension(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limits_refuse_zero_and_huge_sizes() {
        let limits = Limits::default();
        assert!(limits.check(1, 1).is_ok());
        assert!(limits.check(16384, 4096).is_ok());
        assert!(limits.check(0, 5).unwrap_err().contains("at least 1"));
        assert!(limits.check(5, 0).unwrap_err().contains("at least 1"));
        assert!(limits.check(16385, 1).unwrap_err().contains("larger than"));
        assert!(limits
            .check(16384, 16384)
            .unwrap_err()
            .contains("larger than"));
        assert!(limits.check(u64::MAX, u64::MAX).is_err());
    }
}
