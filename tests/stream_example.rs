//! Runs the headless stream example for a few frames through the GPU-resident API.

#[path = "../examples/stream.rs"]
mod stream;

mod common;

#[test]
fn stream_example_runs_a_few_frames() {
    if common::gpu().is_none() {
        return;
    }
    let weights =
        dgor_gpu::Weights::from_bytes(dgor_gpu::default_weights::DEFAULT_WEIGHTS).unwrap();
    let report = stream::run(3, 64, 48, &weights).expect("stream runs");
    common::report(&format!(
        "stream example: {} frames of 64×48 on {}: {:.2} frames/s, CPU encode {:.3} ms/frame",
        report.frames,
        report.adapter,
        report.frames_per_second,
        report.encode_cpu_time.as_secs_f64() * 1e3
    ));
    assert_eq!(report.frames, 3);
    assert!(report.frames_per_second > 0.0);
    assert!(report.encode_cpu_time > std::time::Duration::ZERO);
}
