//! Fuzz target: the checkpoint loader never panics, on arbitrary bytes (header parsing) and on
//! the embedded checkpoint with a few bytes overwritten or cut short (tensor and metadata
//! validation, which random bytes never reach).
#![no_main]

use dgor_gpu::default_weights::DEFAULT_WEIGHTS;
use dgor_gpu::Weights;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    match data.split_first() {
        Some((mode, rest)) if mode & 1 == 1 => {
            // Patches of 5 bytes: a little-endian offset into the file, weighted towards the
            // JSON header at the start, then the new byte. A last lone byte cuts the file.
            let mut bytes = DEFAULT_WEIGHTS.to_vec();
            let header_len = 8 + u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
            let mut patches = rest.chunks_exact(5);
            for p in &mut patches {
                let raw = u32::from_le_bytes([p[0], p[1], p[2], p[3]]) as usize;
                let span = if raw & 1 == 0 {
                    header_len
                } else {
                    bytes.len()
                };
                bytes[(raw >> 1) % span] = p[4];
            }
            if let [cut, ..] = patches.remainder() {
                let keep = bytes.len() * usize::from(*cut) / 256;
                bytes.truncate(keep);
            }
            let _ = Weights::from_bytes(&bytes);
        }
        _ => {
            let _ = Weights::from_bytes(data);
        }
    }
});
