//! The left image: PNG, JPEG or TIFF, 8 or 16 bit, grey, RGB or RGBA, to RGB f32 in `[0, 1]`.

use std::io::Cursor;
use std::path::Path;

use image::{DynamicImage, ImageDecoder, ImageFormat, ImageReader};

use super::{format_error, read_bytes, Limits};
use crate::Result;

/// A decoded left image, row-major interleaved RGB.
#[derive(Clone, Debug, PartialEq)]
pub struct RgbImage {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// `height·width·3` values in `[0, 1]`: 8-bit codes ÷ 255, 16-bit codes ÷ 65535
    /// (docs/MODEL.md §1); grey is replicated, alpha dropped.
    pub rgb: Vec<f32>,
}

/// Reads and decodes a left image file.
pub fn read_left(path: &Path, limits: &Limits) -> Result<RgbImage> {
    let bytes = read_bytes(path)?;
    decode_left(&bytes, limits).map_err(format_error(path))
}

/// Decodes a left image from bytes; the format is recognised from the content.
pub fn decode_left(bytes: &[u8], limits: &Limits) -> std::result::Result<RgbImage, String> {
    let image = decode_image(
        bytes,
        limits,
        &[ImageFormat::Png, ImageFormat::Jpeg, ImageFormat::Tiff],
    )?;
    let (width, height) = (image.width() as usize, image.height() as usize);
    // `to_rgb32f` normalises integer codes by their type's maximum, replicates grey and drops
    // alpha: exactly the input contract.
    let rgb = match image {
        DynamicImage::ImageRgb32F(buffer) => buffer.into_raw(),
        other => other.to_rgb32f().into_raw(),
    };
    let rgb = rgb.into_iter().map(|v| v.clamp(0.0, 1.0)).collect();
    Ok(RgbImage { width, height, rgb })
}

/// Decodes a PNG, JPEG or TIFF (whichever of `allowed` the content is) within `limits`.
///
/// The size is checked from the header before any pixel is decoded; the decoder's own allocation
/// cap stays on as a second guard for formats whose buffers exceed the pixels (TIFF strips).
pub(crate) fn decode_image(
    bytes: &[u8],
    limits: &Limits,
    allowed: &[ImageFormat],
) -> std::result::Result<DynamicImage, String> {
    if bytes.is_empty() {
        return Err("file is empty".into());
    }
    let reader = ImageReader::new(Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| e.to_string())?;
    let format = reader
        .format()
        .filter(|f| allowed.contains(f))
        .ok_or_else(|| format!("not a {} image", either(allowed)))?;
    let mut reader = reader;
    let mut decoder_limits = image::Limits::default();
    // 16-bit RGBA is the widest layout these formats decode to; leave room for one copy.
    decoder_limits.max_alloc = Some(limits.max_pixels.saturating_mul(16));
    reader.limits(decoder_limits);
    let decoder = reader.into_decoder().map_err(|e| describe(format, e))?;
    let (width, height) = decoder.dimensions();
    limits.check(width as u64, height as u64)?;
    DynamicImage::from_decoder(decoder).map_err(|e| describe(format, e))
}

fn format_name(format: ImageFormat) -> &'static str {
    match format {
        ImageFormat::Png => "PNG",
        ImageFormat::Jpeg => "JPEG",
        ImageFormat::Tiff => "TIFF",
        _ => "supported",
    }
}

/// "PNG, JPEG or TIFF".
fn either(formats: &[ImageFormat]) -> String {
    let names: Vec<&str> = formats.iter().map(|f| format_name(*f)).collect();
    match names.as_slice() {
        [] => "supported".into(),
        [one] => (*one).into(),
        [rest @ .., last] => format!("{} or {last}", rest.join(", ")),
    }
}

/// One line for a decoder error, naming the format (the image crate's texts often do not).
fn describe(format: ImageFormat, error: image::ImageError) -> String {
    let name = format_name(format);
    match error {
        image::ImageError::Limits(_) => {
            format!("{name} image needs more memory to decode than the limit allows")
        }
        image::ImageError::IoError(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => {
            format!("{name} image is truncated")
        }
        other => format!(
            "corrupt or unsupported {name} image: {}",
            one_line(&other.to_string())
        ),
    }
}

/// Joins a possibly multi-line message into one line.
pub(crate) fn one_line(text: &str) -> String {
    text.split_whitespace().collect::<Vec<_>>().join(" ")
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::{ImageBuffer, Luma, Rgb, Rgba};

    fn png_bytes(image: DynamicImage) -> Vec<u8> {
        let mut out = Cursor::new(Vec::new());
        image.write_to(&mut out, ImageFormat::Png).unwrap();
        out.into_inner()
    }

    #[test]
    fn eight_bit_grey_is_replicated_and_divided_by_255() {
        let grey = ImageBuffer::from_fn(3, 2, |x, y| Luma([(x * 100 + y) as u8]));
        let image = decode_left(
            &png_bytes(DynamicImage::ImageLuma8(grey)),
            &Limits::default(),
        )
        .unwrap();
        assert_eq!((image.width, image.height), (3, 2));
        let (row, column) = (1, 2); // code 100·2 + 1 = 201
        let px = &image.rgb[(row * 3 + column) * 3..][..3];
        for &v in px {
            assert!((v - 201.0 / 255.0).abs() < 1e-6, "got {v}");
        }
    }

    #[test]
    fn sixteen_bit_rgba_drops_alpha_and_divides_by_65535() {
        let rgba = ImageBuffer::from_pixel(2, 2, Rgba([65535u16, 32768, 0, 1234]));
        let image = decode_left(
            &png_bytes(DynamicImage::ImageRgba16(rgba)),
            &Limits::default(),
        )
        .unwrap();
        let expected = [1.0, 32768.0 / 65535.0, 0.0];
        for (got, want) in image.rgb[..3].iter().zip(expected) {
            assert!((got - want).abs() < 1e-6, "got {got}, want {want}");
        }
    }

    #[test]
    fn rgb_png_round_trips() {
        let rgb = ImageBuffer::from_fn(4, 1, |x, _| Rgb([x as u8 * 60, 7, 255]));
        let image =
            decode_left(&png_bytes(DynamicImage::ImageRgb8(rgb)), &Limits::default()).unwrap();
        assert!((image.rgb[9] - 180.0 / 255.0).abs() < 1e-6);
        assert_eq!(image.rgb[11], 1.0);
    }

    #[test]
    fn too_large_for_the_limits_is_refused_from_the_header() {
        let grey = ImageBuffer::from_pixel(40, 30, Luma([9u8]));
        let limits = Limits {
            max_width: 32,
            max_height: 32,
            max_pixels: 1024,
        };
        let err = decode_left(&png_bytes(DynamicImage::ImageLuma8(grey)), &limits).unwrap_err();
        assert!(
            err.contains("40×30") && err.contains("larger than"),
            "{err}"
        );
    }

    #[test]
    fn garbage_empty_and_truncated_are_errors() {
        assert_eq!(
            decode_left(b"", &Limits::default()).unwrap_err(),
            "file is empty"
        );
        assert!(decode_left(b"hello world", &Limits::default())
            .unwrap_err()
            .contains("not a PNG"));
        let grey = ImageBuffer::from_pixel(40, 30, Luma([9u8]));
        let bytes = png_bytes(DynamicImage::ImageLuma8(grey));
        let err = decode_left(&bytes[..bytes.len() / 2], &Limits::default()).unwrap_err();
        assert!(err.contains("PNG"), "{err}");
    }
}
