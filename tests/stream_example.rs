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

/// Bad values are errors, never silent defaults.
#[test]
fn stream_arguments_are_parsed_strictly() {
    use clap::Parser;
    let args =
        stream::Args::try_parse_from(["stream", "--frames", "3", "--size", "64x48"]).unwrap();
    assert_eq!(args.frames, 3);
    assert_eq!(
        args.size,
        stream::FrameSize {
            width: 64,
            height: 48
        }
    );
    let defaults = stream::Args::try_parse_from(["stream"]).unwrap();
    assert_eq!(
        (defaults.frames, defaults.size.width, defaults.size.height),
        (20, 320, 256)
    );
    for bad in [
        &["--frames", "many"][..],
        &["--frames", "0"],
        &["--frames", "-2"],
        &["--size", "320"],
        &["--size", "320x"],
        &["--size", "0x256"],
        &["--size", "axb"],
        &["--bogus"],
        &["--frames"],
    ] {
        let argv = std::iter::once("stream").chain(bad.iter().copied());
        let err = stream::Args::try_parse_from(argv).expect_err(&format!("{bad:?}"));
        assert_eq!(err.exit_code(), 2, "{bad:?}: {err}");
    }
}
