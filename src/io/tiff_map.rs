//! Single-channel TIFF maps through the `tiff` crate: float (32-bit as SCARED and our trainer
//! write them; 16- and 64-bit too) or 8/16-bit unsigned grey codes, which need a scale as grey
//! PNG maps do.
//!
//! Only the first image of a file is read. Its size is checked against [`Limits`] from the
//! image directory, before any pixel buffer exists, and the decoder's own buffer cap is set from
//! the same limits. Colour and multi-sample files (SCARED's X, Y, Z `left_depth_map.tiff`),
//! palettes, inverted grey (WhiteIsZero) and signed or 32-bit integer samples are refused with
//! what the file holds: a map has exactly one meaning per pixel, and guessing a channel or a
//! sign convention would give wrong disparities silently.

use std::io::Cursor;

use ::tiff::decoder::{Decoder, DecodingResult, Limits as DecoderLimits};
use ::tiff::tags::{PhotometricInterpretation, Tag};
use ::tiff::{ColorType, TiffError};

use super::left::one_line;
use super::Limits;

/// A decoded TIFF map, row-major from the top row.
#[derive(Clone, Debug, PartialEq)]
pub struct TiffMap {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Float samples as stored (64-bit rounded to the nearest f32), integer codes ÷ the scale.
    pub values: Vec<f32>,
}

/// True when `bytes` start with a TIFF or BigTIFF signature (`II*\0`, `MM\0*`, `II+\0`,
/// `MM\0+`).
pub fn looks_like_tiff(bytes: &[u8]) -> bool {
    [b"II*\0", b"MM\0*", b"II+\0", b"MM\0+"]
        .iter()
        .any(|magic| bytes.starts_with(*magic))
}

/// Decodes the first image of a TIFF as a map. `integer_scale` divides 8/16-bit integer codes
/// (stored value = map × scale); without it such files are refused.
pub fn decode_tiff_map(
    bytes: &[u8],
    limits: &Limits,
    integer_scale: Option<f32>,
) -> Result<TiffMap, String> {
    if bytes.is_empty() {
        return Err("file is empty".into());
    }
    let mut decoder = Decoder::new(Cursor::new(bytes)).map_err(describe)?;
    let (width, height) = decoder.dimensions().map_err(describe)?;
    limits.check(u64::from(width), u64::from(height))?;
    let colour = decoder.colortype().map_err(describe)?;
    let ColorType::Gray(bits) = colour else {
        return Err(format!(
            "a TIFF map must have one channel; this one is {}",
            describe_colour(colour)
        ));
    };
    let photometric = decoder
        .find_tag_unsigned::<u16>(Tag::PhotometricInterpretation)
        .map_err(describe)?
        .and_then(PhotometricInterpretation::from_u16);
    if photometric == Some(PhotometricInterpretation::WhiteIsZero) {
        return Err(
            "TIFF map is stored as inverted grey (WhiteIsZero); a map must be \
                    BlackIsZero, its samples the values"
                .into(),
        );
    }
    // The widest sample is 8 bytes; one image at the limits fits, a hostile strip size does not.
    let mut decoder_limits = DecoderLimits::default();
    decoder_limits.decoding_buffer_size = usize::try_from(limits.max_pixels.saturating_mul(8))
        .unwrap_or(usize::MAX)
        .max(decoder_limits.decoding_buffer_size);
    let mut decoder = decoder.with_limits(decoder_limits);
    let samples = decoder.read_image().map_err(describe)?;
    let (width, height) = (width as usize, height as usize);
    let values = match samples {
        DecodingResult::F32(v) => v,
        DecodingResult::F64(v) => v.into_iter().map(|x| x as f32).collect(),
        DecodingResult::F16(v) => v.into_iter().map(f32::from).collect(),
        DecodingResult::U8(v) => scaled(v, integer_scale, bits)?,
        DecodingResult::U16(v) => scaled(v, integer_scale, bits)?,
        other => {
            return Err(format!(
                "a TIFF map must hold float or 8/16-bit unsigned samples; this one holds {}",
                sample_name(&other, bits)
            ))
        }
    };
    if values.len() < width * height {
        return Err(format!(
            "TIFF image is {width}×{height} but decoded to {} samples",
            values.len()
        ));
    }
    let mut values = values;
    values.truncate(width * height);
    Ok(TiffMap {
        width,
        height,
        values,
    })
}

/// Integer codes divided by the scale; refused without one (or for sub-byte samples, which the
/// decoder widens to bytes).
fn scaled<T: Into<f32>>(codes: Vec<T>, scale: Option<f32>, bits: u8) -> Result<Vec<f32>, String> {
    if !matches!(bits, 8 | 16) {
        return Err(format!(
            "a TIFF map must hold float or 8/16-bit unsigned samples; this one holds {bits}-bit \
             unsigned integers"
        ));
    }
    let scale = scale.ok_or_else(|| {
        format!(
            "a {bits}-bit integer TIFF map needs a scale (stored value = map × scale), as a PNG \
             map does; float TIFF maps need none"
        )
    })?;
    if !(scale.is_finite() && scale > 0.0) {
        return Err(format!("scale {scale} must be a positive number"));
    }
    Ok(codes.into_iter().map(|c| c.into() / scale).collect())
}

fn describe_colour(colour: ColorType) -> String {
    match colour {
        ColorType::RGB(b) => format!("RGB, 3 channels of {b} bits"),
        ColorType::RGBA(b) => format!("RGBA, 4 channels of {b} bits"),
        ColorType::GrayA(b) => format!("grey with alpha, 2 channels of {b} bits"),
        ColorType::Palette(b) => format!("a {b}-bit palette image"),
        ColorType::CMYK(b) => format!("CMYK, 4 channels of {b} bits"),
        ColorType::CMYKA(b) => format!("CMYK with alpha, 5 channels of {b} bits"),
        ColorType::YCbCr(b) => format!("YCbCr, 3 channels of {b} bits"),
        ColorType::Lab(b) => format!("CIE L*a*b*, 3 channels of {b} bits"),
        ColorType::Multiband {
            bit_depth,
            num_samples,
        } => format!("{num_samples} channels of {bit_depth} bits"),
        other => format!("{other:?}"),
    }
}

fn sample_name(samples: &DecodingResult, bits: u8) -> String {
    let kind = match samples {
        DecodingResult::I8(_)
        | DecodingResult::I16(_)
        | DecodingResult::I32(_)
        | DecodingResult::I64(_) => "signed integers",
        DecodingResult::U32(_) | DecodingResult::U64(_) => "unsigned integers",
        _ => "samples",
    };
    format!("{bits}-bit {kind}")
}

/// One line for a decoder error, naming the format.
fn describe(error: TiffError) -> String {
    match error {
        TiffError::IoError(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => {
            "TIFF file is truncated".into()
        }
        TiffError::LimitsExceeded => {
            "TIFF image needs more memory to decode than the limit allows".into()
        }
        TiffError::UnsupportedError(e) => {
            format!("unsupported TIFF feature: {}", one_line(&e.to_string()))
        }
        other => format!("corrupt TIFF file: {}", one_line(&other.to_string())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ::tiff::encoder::{colortype, TiffEncoder};

    fn encode<C: colortype::ColorType>(width: u32, height: u32, data: &[C::Inner]) -> Vec<u8>
    where
        [C::Inner]: ::tiff::encoder::TiffValue,
    {
        let mut out = Cursor::new(Vec::new());
        TiffEncoder::new(&mut out)
            .unwrap()
            .write_image::<C>(width, height, data)
            .unwrap();
        out.into_inner()
    }

    #[test]
    fn float_maps_keep_every_value() {
        let values: Vec<f32> = (0..12).map(|k| 1.0 + 0.25 * k as f32).collect();
        let bytes = encode::<colortype::Gray32Float>(4, 3, &values);
        assert!(looks_like_tiff(&bytes));
        let map = decode_tiff_map(&bytes, &Limits::default(), None).unwrap();
        assert_eq!((map.width, map.height), (4, 3));
        assert_eq!(map.values, values);
        let wide: Vec<f64> = values.iter().map(|&v| f64::from(v)).collect();
        let bytes = encode::<colortype::Gray64Float>(4, 3, &wide);
        assert_eq!(
            decode_tiff_map(&bytes, &Limits::default(), None)
                .unwrap()
                .values,
            values
        );
    }

    #[test]
    fn integer_maps_need_a_scale() {
        let codes: Vec<u16> = vec![0, 256, 512, 65535];
        let bytes = encode::<colortype::Gray16>(2, 2, &codes);
        let err = decode_tiff_map(&bytes, &Limits::default(), None).unwrap_err();
        assert!(err.contains("needs a scale"), "{err}");
        let map = decode_tiff_map(&bytes, &Limits::default(), Some(256.0)).unwrap();
        assert_eq!(map.values, [0.0, 1.0, 2.0, 65535.0 / 256.0]);
    }

    #[test]
    fn colour_and_signed_files_are_refused_with_what_they_hold() {
        let rgb = encode::<colortype::RGB32Float>(2, 1, &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        let err = decode_tiff_map(&rgb, &Limits::default(), None).unwrap_err();
        assert!(err.contains("one channel") && err.contains("RGB"), "{err}");
        let signed = encode::<colortype::GrayI32>(2, 1, &[-1, 7]);
        let err = decode_tiff_map(&signed, &Limits::default(), Some(1.0)).unwrap_err();
        assert!(err.contains("32-bit signed integers"), "{err}");
    }

    #[test]
    fn too_large_truncated_and_garbage_are_errors() {
        let values = vec![1.0f32; 40 * 30];
        let bytes = encode::<colortype::Gray32Float>(40, 30, &values);
        let small = Limits {
            max_width: 32,
            max_height: 32,
            max_pixels: 1024,
        };
        let err = decode_tiff_map(&bytes, &small, None).unwrap_err();
        assert!(
            err.contains("40×30") && err.contains("larger than"),
            "{err}"
        );
        for cut in [4, 12, bytes.len() / 2, bytes.len() - 1] {
            assert!(
                decode_tiff_map(&bytes[..cut], &Limits::default(), None).is_err(),
                "cut at {cut}"
            );
        }
        assert_eq!(
            decode_tiff_map(b"", &Limits::default(), None).unwrap_err(),
            "file is empty"
        );
        assert!(decode_tiff_map(b"II*\0garbage", &Limits::default(), None).is_err());
    }
}
