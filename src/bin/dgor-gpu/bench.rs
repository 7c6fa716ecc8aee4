//! `dgor-gpu bench`: frame, encode and per-layer times of synthetic frames (profiling feature).

use dgor_gpu::bench::{fma_peak_gflops, BenchOptions};
use dgor_gpu::{RefinerOptions, Size};

use crate::args::BenchArgs;
use crate::common::{input, load_weights, open_device, Failure};

pub fn bench(args: &BenchArgs) -> Result<(), Failure> {
    let Size { width, height } = args
        .size
        .parse()
        .map_err(|_| input(format!("--size {}: expected WxH, e.g. 640x512", args.size)))?;
    if args.frames == 0 {
        return Err(input("--frames must be at least 1".to_string()));
    }
    let (weights, _) = load_weights(args.weights.as_deref())?;
    let context = open_device(args.adapter.as_deref())?;
    let options = BenchOptions {
        width,
        height,
        frames: args.frames,
        refiner: RefinerOptions {
            conv_algorithm: args.conv,
            storage_words: args.storage_words,
            resolution: args.resolution,
            ..Default::default()
        },
        per_layer: !args.no_layers,
        split_kernels: args.split_kernels,
        ..Default::default()
    };
    let peak = fma_peak_gflops(&context.device, &context.queue)?;
    let report = dgor_gpu::bench::run(&context.device, &context.queue, &weights, &options)?;
    println!("{report}");
    println!("FMA peak of this adapter (shaders/fma_peak.wgsl): {peak:.1} GFLOP/s");
    Ok(())
}
