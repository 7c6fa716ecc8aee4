//! Portable Float Map (PFM), as Middlebury and SceneFlow store disparity: reader and writer.
//!
//! Written here rather than taken from a crate: the format is a three-line text header and raw
//! floats, the crates that exist are small and unmaintained, and owning it lets the reader check
//! the size against [`Limits`] and the data length before it allocates, with our own messages.
//!
//! Layout: `Pf` (one channel) or `PF` (three), whitespace, `width height`, whitespace, a scale
//! whose sign gives the byte order (negative: little-endian), exactly one whitespace byte, then
//! `width·height·channels` f32 values with the rows stored bottom to top.

use super::Limits;

/// A decoded PFM: one channel, rows top to bottom.
#[derive(Clone, Debug, PartialEq)]
pub struct Pfm {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Channels in the file (1 for `Pf`, 3 for `PF`); only the first is kept.
    pub channels: usize,
    /// The first channel, row-major from the top row.
    pub values: Vec<f32>,
}

/// True when `bytes` start like a PFM file.
pub fn looks_like_pfm(bytes: &[u8]) -> bool {
    bytes.len() >= 3
        && (bytes.starts_with(b"Pf") || bytes.starts_with(b"PF"))
        && bytes[2].is_ascii_whitespace()
}

/// Decodes a PFM; a colour file (`PF`) yields its first (R) channel.
pub fn decode_pfm(bytes: &[u8], limits: &Limits) -> Result<Pfm, String> {
    if bytes.is_empty() {
        return Err("file is empty".into());
    }
    let mut pos = 0;
    let magic = token(bytes, &mut pos).ok_or("not a PFM file (no header)")?;
    let channels = match magic {
        b"Pf" => 1,
        b"PF" => 3,
        _ => return Err("not a PFM file (header must start with `Pf` or `PF`)".into()),
    };
    let mut number = |what: &str| -> Result<&[u8], String> {
        token(bytes, &mut pos).ok_or_else(|| format!("truncated PFM header: missing {what}"))
    };
    let width = parse_size(number("width")?, "width")?;
    let height = parse_size(number("height")?, "height")?;
    let scale_text = number("scale")?;
    let scale: f32 = std::str::from_utf8(scale_text)
        .ok()
        .and_then(|t| t.parse().ok())
        .filter(|s: &f32| s.is_finite() && *s != 0.0)
        .ok_or_else(|| {
            format!(
                "PFM scale {:?} is not a finite non-zero number",
                String::from_utf8_lossy(scale_text)
            )
        })?;
    // Exactly one whitespace byte separates the header from the data.
    if pos >= bytes.len() || !bytes[pos].is_ascii_whitespace() {
        return Err("truncated PFM file: no pixel data after the header".into());
    }
    limits.check(width, height)?;
    let (width, height) = (width as usize, height as usize);
    let expected = width * height * channels * 4;
    // Headers written on Windows end their lines with "\r\n": take both bytes when the data
    // length says so.
    let crlf = bytes[pos] == b'\r' && bytes.get(pos + 1) == Some(&b'\n');
    pos += if crlf && bytes.len() - pos - 2 == expected {
        2
    } else {
        1
    };
    let data = &bytes[pos..];
    if data.len() < expected {
        return Err(format!(
            "truncated PFM file: {width}×{height}×{channels} needs {expected} bytes of pixel data, found {}",
            data.len()
        ));
    }
    let little_endian = scale < 0.0;
    let mut values = vec![0.0f32; width * height];
    for (row, out) in values.chunks_exact_mut(width).enumerate() {
        let stored_row = height - 1 - row;
        let row_bytes = &data[stored_row * width * channels * 4..][..width * channels * 4];
        for (x, v) in out.iter_mut().enumerate() {
            let b: [u8; 4] = row_bytes[x * channels * 4..][..4]
                .try_into()
                .expect("4 bytes");
            *v = if little_endian {
                f32::from_le_bytes(b)
            } else {
                f32::from_be_bytes(b)
            };
        }
    }
    Ok(Pfm {
        width,
        height,
        channels,
        values,
    })
}

/// Encodes one channel as a little-endian `Pf` file.
pub fn encode_pfm(width: usize, height: usize, values: &[f32]) -> Vec<u8> {
    assert_eq!(
        values.len(),
        width * height,
        "PFM values must be width·height"
    );
    let mut out = format!("Pf\n{width} {height}\n-1\n").into_bytes();
    out.reserve(values.len() * 4);
    for row in values.chunks_exact(width.max(1)).rev() {
        for v in row {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    out
}

/// The next whitespace-separated token, at most 64 bytes long.
fn token<'a>(bytes: &'a [u8], pos: &mut usize) -> Option<&'a [u8]> {
    while *pos < bytes.len() && bytes[*pos].is_ascii_whitespace() {
        *pos += 1;
    }
    let start = *pos;
    while *pos < bytes.len() && !bytes[*pos].is_ascii_whitespace() && *pos - start < 64 {
        *pos += 1;
    }
    (*pos > start).then(|| &bytes[start..*pos])
}

fn parse_size(text: &[u8], what: &str) -> Result<u64, String> {
    std::str::from_utf8(text)
        .ok()
        .and_then(|t| t.parse::<u64>().ok())
        .ok_or_else(|| {
            format!(
                "PFM {what} {:?} is not a non-negative integer",
                String::from_utf8_lossy(text)
            )
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_keeps_values_and_row_order() {
        let values: Vec<f32> = (0..12).map(|i| i as f32 * 0.5 - 1.0).collect();
        let bytes = encode_pfm(4, 3, &values);
        assert!(bytes.starts_with(b"Pf\n4 3\n-1\n"));
        // The first stored row is the bottom one.
        assert_eq!(&bytes[10..14], &values[8].to_le_bytes());
        let pfm = decode_pfm(&bytes, &Limits::default()).unwrap();
        assert_eq!((pfm.width, pfm.height, pfm.channels), (4, 3, 1));
        assert_eq!(pfm.values, values);
    }

    #[test]
    fn big_endian_colour_files_give_the_first_channel() {
        let mut bytes = b"PF\n2 1\n1.0\n".to_vec();
        for v in [1.0f32, 2.0, 3.0, 4.0, 5.0, 6.0] {
            bytes.extend_from_slice(&v.to_be_bytes());
        }
        let pfm = decode_pfm(&bytes, &Limits::default()).unwrap();
        assert_eq!(pfm.values, [1.0, 4.0]);
        assert_eq!(pfm.channels, 3);
    }

    #[test]
    fn bad_headers_and_short_data_are_errors() {
        let limits = Limits::default();
        let cases: [(&[u8], &str); 7] = [
            (b"", "empty"),
            (b"P6\n1 1\n255\n", "Pf"),
            (b"Pf\n-3 1\n-1\n", "width"),
            (b"Pf\n2 2\n0\n", "scale"),
            (b"Pf\n2 2\n-1", "no pixel data"),
            (b"Pf\n2 2\n-1\n\0\0\0\0", "truncated"),
            (b"Pf\n0 2\n-1\n", "at least 1"),
        ];
        for (bytes, needle) in cases {
            let err = decode_pfm(bytes, &limits).unwrap_err();
            assert!(err.contains(needle), "{bytes:?}: {err}");
        }
        let err = decode_pfm(b"Pf\n100000 100000\n-1\n", &limits).unwrap_err();
        assert!(err.contains("larger than"), "{err}");
    }
}
