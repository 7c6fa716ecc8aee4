//! Fuzz target: the OpenEXR map reader never panics and returns a map of the size it reports.
#![no_main]

use dgor_gpu::io::openexr::decode_exr;
use dgor_gpu::io::Limits;
use libfuzzer_sys::fuzz_target;

/// Small limits keep each input's allocation far below libFuzzer's memory cap.
const LIMITS: Limits = Limits {
    max_width: 1024,
    max_height: 1024,
    max_pixels: 1 << 20,
};

fuzz_target!(|data: &[u8]| {
    if let Ok(map) = decode_exr(data, &LIMITS) {
        assert_eq!(map.values.len(), map.width * map.height);
        assert!(map.width >= 1 && map.height >= 1);
    }
});
