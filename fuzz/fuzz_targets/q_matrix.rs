//! Fuzz target: the Q-matrix reader (OpenCV FileStorage YAML/XML, 16 bare numbers) never panics,
//! and what it accepts is finite.
#![no_main]

use dgor_gpu::io::decode_q_matrix;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(q) = decode_q_matrix(data) {
        assert!(q.iter().flatten().all(|v| v.is_finite()));
    }
});
