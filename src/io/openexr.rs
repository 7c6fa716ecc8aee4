//! OpenEXR maps through the `exr` crate: choosing the one channel to read, and writing float32
//! single-channel files (channel `Y`).
//!
//! Half, float and uint channels and every compression the crate decodes are accepted. The
//! headers are read first, so the size is checked before any pixel buffer exists, and only the
//! chosen channel is decoded into memory.

use std::io::Cursor;

use ::exr::prelude::{
    read, AnyChannel, AnyChannels, Encoding, FlatSamples, Image, Layer, LayerAttributes, MetaData,
    ReadChannels, ReadLayers, ReadSpecificChannel, SmallVec, Text, WritableImage,
};

use super::left::one_line;
use super::Limits;

/// Channel names that hold a disparity or depth map, in the order they are preferred.
pub const MAP_CHANNELS: [&str; 5] = ["Y", "R", "Z", "disparity", "depth"];

/// Channels of one layer at most; more is certainly not a depth map and would make each
/// decompressed block large.
const MAX_CHANNELS: usize = 1024;

/// A decoded single-channel EXR map.
#[derive(Clone, Debug, PartialEq)]
pub struct ExrMap {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// The channel that was read.
    pub channel: String,
    /// Row-major values from the top row.
    pub values: Vec<f32>,
}

/// True when `bytes` start with the OpenEXR magic number.
pub fn looks_like_exr(bytes: &[u8]) -> bool {
    bytes.starts_with(&[0x76, 0x2f, 0x31, 0x01])
}

/// Picks the map channel from a list of names: a file with exactly one channel uses it whatever
/// its name; otherwise the first of [`MAP_CHANNELS`] present, compared without case and also
/// against the last `.`-separated part (`left.Y`, `ViewLayer.Depth.Z`).
pub fn choose_channel<'a>(names: &[&'a str]) -> Option<&'a str> {
    match names {
        [only] => Some(only),
        _ => named_channel(names),
    }
}

/// The first of [`MAP_CHANNELS`] in `names`: exact names (without case) first, so `Y` beats
/// `left.Y`, then by the last `.`-separated part.
fn named_channel<'a>(names: &[&'a str]) -> Option<&'a str> {
    let last_part = |name: &str| name.rsplit('.').next().unwrap_or(name).to_string();
    let exact = MAP_CHANNELS
        .iter()
        .find_map(|wanted| names.iter().find(|n| n.eq_ignore_ascii_case(wanted)));
    let by_part = || {
        MAP_CHANNELS.iter().find_map(|wanted| {
            names
                .iter()
                .find(|n| last_part(n).eq_ignore_ascii_case(wanted))
        })
    };
    exact.or_else(by_part).copied()
}

/// Decodes the map channel of the first layer that has one.
pub fn decode_exr(bytes: &[u8], limits: &Limits) -> Result<ExrMap, String> {
    if bytes.is_empty() {
        return Err("file is empty".into());
    }
    let meta = MetaData::read_from_buffered(Cursor::new(bytes), false)
        .map_err(|e| describe("corrupt OpenEXR header", e))?;
    if meta.headers.is_empty() {
        return Err("OpenEXR file has no layer".into());
    }
    // The single-channel rule applies to the file as a whole, not to one layer of many.
    let total: usize = meta.headers.iter().map(|h| h.channels.list.len()).sum();
    let mut all_names = Vec::new();
    let mut chosen = None;
    for header in meta.headers.iter() {
        let names: Vec<String> = header
            .channels
            .list
            .iter()
            .map(|c| c.name.to_string())
            .collect();
        let refs: Vec<&str> = names.iter().map(String::as_str).collect();
        let pick = if total == 1 {
            refs.first().copied()
        } else {
            named_channel(&refs)
        };
        if let (None, Some(name)) = (&chosen, pick) {
            chosen = Some((header, name.to_string()));
        }
        all_names.extend(names);
    }
    let Some((header, channel)) = chosen else {
        return Err(format!(
            "no channel named {} or {} in this OpenEXR file (it has: {})",
            MAP_CHANNELS[..MAP_CHANNELS.len() - 1].join(", "),
            MAP_CHANNELS[MAP_CHANNELS.len() - 1],
            if all_names.is_empty() {
                "none".into()
            } else {
                all_names.join(", ")
            }
        ));
    };
    if header.deep {
        return Err("deep OpenEXR data is not supported".into());
    }
    let size = header.layer_size;
    limits.check(size.width() as u64, size.height() as u64)?;
    if header.channels.list.len() > MAX_CHANNELS {
        return Err(format!(
            "OpenEXR layer has {} channels, more than the {MAX_CHANNELS} supported",
            header.channels.list.len()
        ));
    }
    let description = header
        .channels
        .list
        .iter()
        .find(|c| c.name.to_string() == channel)
        .expect("chosen from this list");
    if description.sampling.x() != 1 || description.sampling.y() != 1 {
        return Err(format!(
            "OpenEXR channel {channel} is subsampled, which is not supported"
        ));
    }

    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .specific_channels()
        .required(Text::from(channel.as_str()))
        .collect_pixels(
            |resolution, _| (resolution.width(), vec![0.0f32; resolution.area()]),
            |(width, values): &mut (usize, Vec<f32>), position, (v,): (f32,)| {
                values[position.y() * *width + position.x()] = v;
            },
        )
        .first_valid_layer()
        .all_attributes()
        .from_buffered(Cursor::new(bytes))
        .map_err(|e| describe("corrupt OpenEXR file", e))?;
    let layer = image.layer_data;
    let (width, height) = (layer.size.width(), layer.size.height());
    let (_, values) = layer.channel_data.pixels;
    if values.len() != width * height {
        return Err("OpenEXR layer size changed while reading".into());
    }
    Ok(ExrMap {
        width,
        height,
        channel,
        values,
    })
}

/// Encodes a float32 single-channel EXR (channel `Y`, ZIP compression, scan lines).
pub fn encode_exr(width: usize, height: usize, values: &[f32]) -> Result<Vec<u8>, String> {
    if values.len() != width * height {
        return Err(format!(
            "{} values for a {width}×{height} map",
            values.len()
        ));
    }
    let channel = AnyChannel::new("Y", FlatSamples::F32(values.to_vec()));
    let mut channels = SmallVec::new();
    channels.push(channel);
    let layer = Layer::new(
        (width, height),
        LayerAttributes::default(),
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(channels),
    );
    let mut out = Cursor::new(Vec::new());
    Image::from_layer(layer)
        .write()
        .to_buffered(&mut out)
        .map_err(|e| describe("cannot encode OpenEXR", e))?;
    Ok(out.into_inner())
}

fn describe(what: &str, error: ::exr::error::Error) -> String {
    match error {
        ::exr::error::Error::Io(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => {
            "OpenEXR file is truncated".into()
        }
        // The crate's word for offsets or sizes that point past the end of the data.
        ::exr::error::Error::Invalid(m) if m.contains("missing bytes") => {
            "OpenEXR file is truncated (its offsets point past the end)".into()
        }
        ::exr::error::Error::NotSupported(m) => {
            format!("unsupported OpenEXR feature: {}", one_line(&m))
        }
        other => format!("{what}: {}", one_line(&other.to_string())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn channel_choice_follows_the_rules() {
        assert_eq!(choose_channel(&["whatever"]), Some("whatever"));
        assert_eq!(choose_channel(&["B", "G", "R"]), Some("R"));
        assert_eq!(choose_channel(&["Z", "Y"]), Some("Y"));
        assert_eq!(choose_channel(&["A", "Disparity"]), Some("Disparity"));
        assert_eq!(choose_channel(&["left.Y", "right.Y", "Y"]), Some("Y"));
        assert_eq!(
            choose_channel(&["ViewLayer.Depth.Z", "ViewLayer.Combined.A"]),
            Some("ViewLayer.Depth.Z")
        );
        assert_eq!(choose_channel(&["G", "B"]), None);
        assert_eq!(choose_channel(&[]), None);
    }

    #[test]
    fn round_trip_keeps_every_value() {
        let values: Vec<f32> = (0..35).map(|i| i as f32 * 1.25 - 3.0).collect();
        let bytes = encode_exr(7, 5, &values).unwrap();
        assert!(looks_like_exr(&bytes));
        let map = decode_exr(&bytes, &Limits::default()).unwrap();
        assert_eq!((map.width, map.height, map.channel.as_str()), (7, 5, "Y"));
        assert_eq!(map.values, values);
    }

    #[test]
    fn truncated_and_oversized_files_are_errors() {
        let values = vec![1.0f32; 64 * 64];
        let bytes = encode_exr(64, 64, &values).unwrap();
        assert!(decode_exr(&bytes[..bytes.len() - 100], &Limits::default()).is_err());
        assert!(decode_exr(&bytes[..20], &Limits::default()).is_err());
        let small = Limits {
            max_width: 32,
            max_height: 32,
            max_pixels: 1024,
        };
        let err = decode_exr(&bytes, &small).unwrap_err();
        assert!(err.contains("64×64"), "{err}");
    }
}
