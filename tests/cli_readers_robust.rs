//! The readers never panic on damaged files: valid files from tests/data/io and tests/data/formats
//! (and the embedded checkpoint) with random bytes overwritten, inserted or cut off. This is the stable-toolchain
//! companion of the cargo-fuzz targets in fuzz/, small enough to run with every `cargo test`.

mod cli_common;

use cli_common::{data, formats};
use dgor_gpu::default_weights::DEFAULT_WEIGHTS;
use dgor_gpu::io::openexr::decode_exr;
use dgor_gpu::io::pfm::decode_pfm;
use dgor_gpu::io::{decode_left, decode_map, decode_q_matrix, Limits, MapOptions};
use dgor_gpu::Weights;
use proptest::prelude::*;

const LIMITS: Limits = Limits {
    max_width: 1024,
    max_height: 1024,
    max_pixels: 1 << 20,
};

/// One damage to a file: overwrite a byte, insert one, or cut the file at a position (each
/// position a fraction of the length, so it fits any file).
#[derive(Clone, Debug)]
enum Damage {
    Set(f64, u8),
    Insert(f64, u8),
    Cut(f64),
}

fn damage() -> impl Strategy<Value = Damage> {
    prop_oneof![
        6 => (0.0..1.0f64, any::<u8>()).prop_map(|(at, b)| Damage::Set(at, b)),
        2 => (0.0..1.0f64, any::<u8>()).prop_map(|(at, b)| Damage::Insert(at, b)),
        1 => (0.0..1.0f64).prop_map(Damage::Cut),
    ]
}

fn apply(original: &[u8], damages: &[Damage]) -> Vec<u8> {
    let mut bytes = original.to_vec();
    for d in damages {
        let at = |f: f64, len: usize| ((f * len as f64) as usize).min(len.saturating_sub(1));
        match *d {
            Damage::Set(f, b) if !bytes.is_empty() => {
                let i = at(f, bytes.len());
                bytes[i] = b;
            }
            Damage::Insert(f, b) => {
                let i = at(f, bytes.len() + 1);
                bytes.insert(i, b);
            }
            Damage::Cut(f) => bytes.truncate(at(f, bytes.len() + 1)),
            _ => {}
        }
    }
    bytes
}

fn files(names: &[&str]) -> Vec<Vec<u8>> {
    names
        .iter()
        .map(|n| std::fs::read(data(n)).unwrap())
        .collect()
}

fn format_files(names: &[&str]) -> Vec<Vec<u8>> {
    names
        .iter()
        .map(|n| std::fs::read(formats(n)).unwrap())
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    #[test]
    fn damaged_exr_never_panics(
        which in 0usize..4,
        damages in prop::collection::vec(damage(), 1..6),
    ) {
        let originals = files(&["float_zip_Y.exr", "half_piz_R.exr", "float_none_Y.exr", "half_none_R.exr"]);
        let bytes = apply(&originals[which], &damages);
        if let Ok(map) = decode_exr(&bytes, &LIMITS) {
            prop_assert_eq!(map.values.len(), map.width * map.height);
        }
    }

    #[test]
    fn damaged_pfm_never_panics(
        which in 0usize..3,
        damages in prop::collection::vec(damage(), 1..6),
    ) {
        let originals = files(&["pattern_opencv.pfm", "pattern_numpy_be.pfm", "pattern_numpy_rgb.pfm"]);
        let bytes = apply(&originals[which], &damages);
        if let Ok(pfm) = decode_pfm(&bytes, &LIMITS) {
            prop_assert_eq!(pfm.values.len(), pfm.width * pfm.height);
        }
    }

    #[test]
    fn damaged_images_never_panic(
        which in 0usize..5,
        damages in prop::collection::vec(damage(), 1..6),
    ) {
        let originals = files(&["left_rgb8.png", "left_grey16.png", "left_rgb16.tif", "left.jpg", "pattern_x256.png"]);
        let bytes = apply(&originals[which], &damages);
        if let Ok(image) = decode_left(&bytes, &LIMITS) {
            prop_assert_eq!(image.rgb.len(), image.width * image.height * 3);
        }
        let options = MapOptions { png_scale: Some(256.0), limits: LIMITS };
        if let Ok(map) = decode_map(&bytes, &options) {
            prop_assert_eq!(map.values.len(), map.width * map.height);
        }
    }

    #[test]
    fn damaged_tiff_and_npy_maps_never_panic(
        which in 0usize..9,
        damages in prop::collection::vec(damage(), 1..6),
    ) {
        let originals = format_files(&[
            "tiff_f32_tifffile.tif", "tiff_f32_be_tifffile.tif", "tiff_f32_zlib_tifffile.tif",
            "tiff_f32_tiled_tifffile.tif", "tiff_u16_x256_tifffile.tif", "npy_f4_le_c.npy",
            "npy_f8_be_f.npy", "npy_f4_v3.npy", "tiff_f32_lzw_opencv.tif",
        ]);
        let bytes = apply(&originals[which], &damages);
        let options = MapOptions { png_scale: Some(256.0), limits: LIMITS };
        if let Ok(map) = decode_map(&bytes, &options) {
            prop_assert_eq!(map.values.len(), map.width * map.height);
        }
    }

    #[test]
    fn damaged_q_matrix_files_never_panic(
        which in 0usize..4,
        damages in prop::collection::vec(damage(), 1..6),
    ) {
        let originals = format_files(&["q_opencv.yml", "q_opencv.xml", "q_unnamed_f32.yml", "q_bare.txt"]);
        let bytes = apply(&originals[which], &damages);
        if let Ok(q) = decode_q_matrix(&bytes) {
            prop_assert!(q.iter().flatten().all(|v| v.is_finite()));
        }
    }

    #[test]
    fn damaged_checkpoint_headers_never_panic(
        damages in prop::collection::vec(damage(), 1..4),
    ) {
        // Damage only the 8-byte length and the JSON header: that is where parsing happens.
        let header_len = 8 + u64::from_le_bytes(DEFAULT_WEIGHTS[..8].try_into().unwrap()) as usize;
        let mut bytes = apply(&DEFAULT_WEIGHTS[..header_len], &damages);
        bytes.extend_from_slice(&DEFAULT_WEIGHTS[header_len..]);
        let _ = Weights::from_bytes(&bytes);
    }
}
