//! Fuzz target: the left-image reader (PNG, JPEG, TIFF) and the map reader behind `decode_map`
//! (PNG, TIFF and `.npy` maps; OpenEXR and PFM have their own targets) never panic.
#![no_main]

use dgor_gpu::io::{decode_left, decode_map, Limits, MapOptions};
use libfuzzer_sys::fuzz_target;

/// Small limits keep each input's allocation far below libFuzzer's memory cap.
const LIMITS: Limits = Limits {
    max_width: 1024,
    max_height: 1024,
    max_pixels: 1 << 20,
};

fuzz_target!(|data: &[u8]| {
    if let Ok(image) = decode_left(data, &LIMITS) {
        assert_eq!(image.rgb.len(), image.width * image.height * 3);
        assert!(image.rgb.iter().all(|v| (0.0..=1.0).contains(v)));
    }
    let options = MapOptions {
        png_scale: Some(256.0),
        limits: LIMITS,
    };
    if let Ok(map) = decode_map(data, &options) {
        assert_eq!(map.values.len(), map.width * map.height);
    }
});
