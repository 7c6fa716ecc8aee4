//! Fuzz target: the PFM reader never panics, and whatever it accepts survives a write-read
//! round trip bit for bit.
#![no_main]

use dgor_gpu::io::pfm::{decode_pfm, encode_pfm};
use dgor_gpu::io::Limits;
use libfuzzer_sys::fuzz_target;

/// Small limits keep each input's allocation far below libFuzzer's memory cap.
const LIMITS: Limits = Limits {
    max_width: 1024,
    max_height: 1024,
    max_pixels: 1 << 20,
};

fuzz_target!(|data: &[u8]| {
    if let Ok(pfm) = decode_pfm(data, &LIMITS) {
        assert_eq!(pfm.values.len(), pfm.width * pfm.height);
        let again = decode_pfm(&encode_pfm(pfm.width, pfm.height, &pfm.values), &LIMITS)
            .expect("our own output decodes");
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&again.values), bits(&pfm.values));
    }
});
