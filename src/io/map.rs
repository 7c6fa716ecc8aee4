//! Single-channel maps (disparity, depth, masks) from OpenEXR, PFM, TIFF, numpy `.npy` or grey
//! PNG, recognised by their content, never by their extension; plus the count of invalid samples
//! that the CLI warns about.

use std::path::Path;

use image::{DynamicImage, ImageFormat};

use super::left::decode_image;
use super::npy::{decode_npy, looks_like_npy};
use super::openexr::{decode_exr, looks_like_exr};
use super::pfm::{decode_pfm, looks_like_pfm};
use super::tiff_map::{decode_tiff_map, looks_like_tiff};
use super::{format_error, read_bytes, Limits};
use crate::Result;

/// A decoded map, row-major from the top row.
#[derive(Clone, Debug, PartialEq)]
pub struct Map {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// The values as stored (PNG and integer TIFF: code ÷ scale; float64 and float16: the
    /// nearest f32).
    pub values: Vec<f32>,
    /// The file's format.
    pub format: MapFormat,
    /// The EXR channel that was read, when the file is EXR.
    pub channel: Option<String>,
}

/// The formats a map can come in (more may come: match with a wildcard arm).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum MapFormat {
    /// OpenEXR.
    Exr,
    /// Portable Float Map.
    Pfm,
    /// Grey PNG, 8 or 16 bit, with a scale (KITTI stores disparity × 256).
    Png,
    /// TIFF with one channel: float (16, 32 or 64 bit), or 8/16-bit unsigned codes with a scale
    /// as for PNG.
    Tiff,
    /// numpy `.npy`: float32 or float64, `(H, W)` or `(H, W, 1)`, either byte order and memory
    /// order.
    Npy,
}

impl MapFormat {
    /// Recognises the format from the first bytes.
    pub fn sniff(bytes: &[u8]) -> Option<Self> {
        if looks_like_exr(bytes) {
            Some(Self::Exr)
        } else if looks_like_pfm(bytes) {
            Some(Self::Pfm)
        } else if bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
            Some(Self::Png)
        } else if looks_like_tiff(bytes) {
            Some(Self::Tiff)
        } else if looks_like_npy(bytes) {
            Some(Self::Npy)
        } else {
            None
        }
    }
}

/// How to read maps.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MapOptions {
    /// PNG and integer TIFF maps hold `value × scale` as integers; `None` refuses them (the
    /// scale is not in the file, and guessing it silently would give wrong disparities). Float
    /// formats ignore it.
    pub png_scale: Option<f32>,
    /// Size limits.
    pub limits: Limits,
}

/// Reads a map file.
pub fn read_map(path: &Path, options: &MapOptions) -> Result<Map> {
    let bytes = read_bytes(path)?;
    decode_map(&bytes, options).map_err(format_error(path))
}

/// Decodes an OpenEXR, PFM, TIFF, `.npy` or grey PNG map, whichever the content is.
pub fn decode_map(bytes: &[u8], options: &MapOptions) -> std::result::Result<Map, String> {
    if bytes.is_empty() {
        return Err("file is empty".into());
    }
    match MapFormat::sniff(bytes) {
        Some(MapFormat::Exr) => {
            let map = decode_exr(bytes, &options.limits)?;
            Ok(Map {
                width: map.width,
                height: map.height,
                values: map.values,
                format: MapFormat::Exr,
                channel: Some(map.channel),
            })
        }
        Some(MapFormat::Pfm) => {
            let map = decode_pfm(bytes, &options.limits)?;
            Ok(Map {
                width: map.width,
                height: map.height,
                values: map.values,
                format: MapFormat::Pfm,
                channel: None,
            })
        }
        Some(MapFormat::Png) => {
            let scale = options.png_scale.ok_or(
                "a PNG map needs a scale (stored value = map × scale, e.g. 256 for KITTI disparity)",
            )?;
            if !(scale.is_finite() && scale > 0.0) {
                return Err(format!("PNG scale {scale} must be a positive number"));
            }
            let (width, height, codes) = grey_png(bytes, &options.limits)?;
            Ok(Map {
                width,
                height,
                values: codes.into_iter().map(|c| c as f32 / scale).collect(),
                format: MapFormat::Png,
                channel: None,
            })
        }
        Some(MapFormat::Tiff) => {
            let map = decode_tiff_map(bytes, &options.limits, options.png_scale)?;
            Ok(Map {
                width: map.width,
                height: map.height,
                values: map.values,
                format: MapFormat::Tiff,
                channel: None,
            })
        }
        Some(MapFormat::Npy) => {
            let map = decode_npy(bytes, &options.limits)?;
            Ok(Map {
                width: map.width,
                height: map.height,
                values: map.values,
                format: MapFormat::Npy,
                channel: None,
            })
        }
        None => Err("not an OpenEXR, PFM, TIFF, .npy or PNG file".into()),
    }
}

/// Reads a mask: an OpenEXR, PFM, TIFF or `.npy` map, or a PNG of any colour type; a pixel is in
/// the mask when its value is finite and greater than zero (PNG: any colour channel non-zero).
pub fn read_mask(path: &Path, limits: &Limits) -> Result<(usize, usize, Vec<bool>)> {
    let bytes = read_bytes(path)?;
    decode_mask(&bytes, limits).map_err(format_error(path))
}

/// Reads a mask whose set pixels are the non-zero ones (PNG: any colour channel non-zero; the
/// other formats: any value other than 0 and NaN), e.g. a stereo matcher's left-right-consistency
/// mask.
pub fn read_nonzero_mask(path: &Path, limits: &Limits) -> Result<(usize, usize, Vec<bool>)> {
    let bytes = read_bytes(path)?;
    decode_mask_where(&bytes, limits, |v| v != 0.0 && !v.is_nan()).map_err(format_error(path))
}

/// Decodes a mask as [`read_mask`] does.
pub fn decode_mask(
    bytes: &[u8],
    limits: &Limits,
) -> std::result::Result<(usize, usize, Vec<bool>), String> {
    decode_mask_where(bytes, limits, |v| v.is_finite() && v > 0.0)
}

/// Decodes a mask: PNG pixels with any non-zero channel are set, map values where `set` holds.
fn decode_mask_where(
    bytes: &[u8],
    limits: &Limits,
    set: impl Fn(f32) -> bool,
) -> std::result::Result<(usize, usize, Vec<bool>), String> {
    if MapFormat::sniff(bytes) == Some(MapFormat::Png) {
        let image = decode_image(bytes, limits, &[ImageFormat::Png])?;
        let (width, height) = (image.width() as usize, image.height() as usize);
        let inside = image
            .to_rgb16()
            .pixels()
            .map(|p| p.0.iter().any(|&c| c > 0))
            .collect();
        return Ok((width, height, inside));
    }
    // Only the sign of a mask matters, so integer TIFF masks need no scale.
    let options = MapOptions {
        png_scale: Some(1.0),
        limits: *limits,
    };
    let map = decode_map(bytes, &options)?;
    let inside = map.values.iter().map(|&v| set(v)).collect();
    Ok((map.width, map.height, inside))
}

/// The integer codes of a grey PNG (8 or 16 bit).
fn grey_png(
    bytes: &[u8],
    limits: &Limits,
) -> std::result::Result<(usize, usize, Vec<u32>), String> {
    let image = decode_image(bytes, limits, &[ImageFormat::Png])?;
    let (width, height) = (image.width() as usize, image.height() as usize);
    let codes = match image {
        DynamicImage::ImageLuma8(b) => b.into_raw().into_iter().map(u32::from).collect(),
        DynamicImage::ImageLuma16(b) => b.into_raw().into_iter().map(u32::from).collect(),
        other => {
            return Err(format!(
                "a PNG map must be one grey channel, this one is {:?}",
                other.color()
            ))
        }
    };
    Ok((width, height, codes))
}

/// How many samples of a map are invalid (docs/MODEL.md §1), by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct InvalidCounts {
    /// NaN samples.
    pub nan: usize,
    /// +Inf or −Inf samples.
    pub infinite: usize,
    /// Finite samples `≤ 0`.
    pub non_positive: usize,
    /// All samples.
    pub total: usize,
}

impl InvalidCounts {
    /// Counts the invalid samples of `values`.
    pub fn of(values: &[f32]) -> Self {
        let mut counts = Self {
            total: values.len(),
            ..Self::default()
        };
        for &v in values {
            if v.is_nan() {
                counts.nan += 1;
            } else if v.is_infinite() {
                counts.infinite += 1;
            } else if v <= 0.0 {
                counts.non_positive += 1;
            }
        }
        counts
    }

    /// All invalid samples.
    pub fn invalid(&self) -> usize {
        self.nan + self.infinite + self.non_positive
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::openexr::encode_exr;
    use crate::io::pfm::encode_pfm;
    use image::{ImageBuffer, Luma};
    use std::io::Cursor;

    #[test]
    fn formats_are_recognised_by_content() {
        let options = MapOptions::default();
        let exr = decode_map(&encode_exr(2, 1, &[1.0, 2.0]).unwrap(), &options).unwrap();
        assert_eq!(
            (exr.format, exr.values.as_slice()),
            (MapFormat::Exr, &[1.0, 2.0][..])
        );
        let pfm = decode_map(&encode_pfm(2, 1, &[3.0, 4.0]), &options).unwrap();
        assert_eq!(
            (pfm.format, pfm.values.as_slice()),
            (MapFormat::Pfm, &[3.0, 4.0][..])
        );
        assert!(decode_map(b"GIF89a....", &options)
            .unwrap_err()
            .contains("not an OpenEXR"));
        assert_eq!(MapFormat::sniff(b"II*\0...."), Some(MapFormat::Tiff));
        assert_eq!(MapFormat::sniff(b"MM\0*...."), Some(MapFormat::Tiff));
        assert_eq!(MapFormat::sniff(b"\x93NUMPY\x01\0"), Some(MapFormat::Npy));
    }

    #[test]
    fn png_maps_are_divided_by_the_scale_and_need_one() {
        let codes = ImageBuffer::from_fn(3, 1, |x, _| Luma([[0u16, 256, 65535][x as usize]]));
        let mut bytes = Cursor::new(Vec::new());
        DynamicImage::ImageLuma16(codes)
            .write_to(&mut bytes, ImageFormat::Png)
            .unwrap();
        let bytes = bytes.into_inner();
        let kitti = MapOptions {
            png_scale: Some(256.0),
            ..MapOptions::default()
        };
        let map = decode_map(&bytes, &kitti).unwrap();
        assert_eq!(map.values, [0.0, 1.0, 65535.0 / 256.0]);
        let err = decode_map(&bytes, &MapOptions::default()).unwrap_err();
        assert!(err.contains("needs a scale"), "{err}");
    }

    #[test]
    fn masks_accept_colour_pngs_and_float_maps() {
        let rgb = ImageBuffer::from_fn(3, 1, |x, _| image::Rgb([[0u8, 9, 0][x as usize], 0, 0]));
        let mut bytes = Cursor::new(Vec::new());
        DynamicImage::ImageRgb8(rgb)
            .write_to(&mut bytes, ImageFormat::Png)
            .unwrap();
        let (w, h, inside) = decode_mask(&bytes.into_inner(), &Limits::default()).unwrap();
        assert_eq!((w, h, inside), (3, 1, vec![false, true, false]));
        let pfm = encode_pfm(3, 1, &[f32::NAN, 0.5, -1.0]);
        let (_, _, inside) = decode_mask(&pfm, &Limits::default()).unwrap();
        assert_eq!(inside, [false, true, false]);
    }

    #[test]
    fn invalid_samples_are_counted_by_kind() {
        let counts =
            InvalidCounts::of(&[1.0, f32::NAN, f32::INFINITY, -2.0, 0.0, f32::NEG_INFINITY]);
        assert_eq!(
            counts,
            InvalidCounts {
                nan: 1,
                infinite: 2,
                non_positive: 2,
                total: 6
            }
        );
        assert_eq!(counts.invalid(), 5);
    }
}
