//! `dgor-gpu bench`: frame, encode and per-layer times of synthetic frames (profiling feature).

use dgor_gpu::bench::{fma_peak_gflops, BenchOptions, BenchReport};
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
            precision: args.precision,
            cooperative_tile: args.cooperative_tile.or(context.cooperative_tile),
            resolution: args.resolution,
            run_constant_drm: args.run_constant_drm,
            ..Default::default()
        },
        per_layer: !args.no_layers,
        split_kernels: args.split_kernels,
        ..Default::default()
    };
    let peak = fma_peak_gflops(&context.device, &context.queue)?;
    let report = dgor_gpu::bench::run(&context.device, &context.queue, &weights, &options)?;
    if args.json {
        let text = serde_json::to_string_pretty(&report_json(&report, peak))
            .expect("JSON of plain values");
        println!("{text}");
    } else {
        println!("{report}");
        println!("FMA peak of this adapter (shaders/fma_peak.wgsl): {peak:.1} GFLOP/s");
    }
    Ok(())
}

/// The report as `--json` prints it: the same numbers as the text, every frame's time.
fn report_json(report: &BenchReport, fma_peak_gflops: f64) -> serde_json::Value {
    let layers: Vec<_> = report
        .layers
        .iter()
        .flatten()
        .map(|l| {
            serde_json::json!({
                "name": l.name, "kernel": l.kernel, "precision": l.precision.to_string(),
                "dispatches": l.dispatches,
                "ms": l.ms, "macs": l.macs, "gflops": l.gflops(),
            })
        })
        .collect();
    let s = report.subgroups;
    serde_json::json!({
        "adapter": report.adapter,
        "width": report.width,
        "height": report.height,
        "conv": format!("{:?}", report.conv_algorithm),
        "storage_words": format!("{:?}", report.storage_words),
        "precision": report.precision.to_string(),
        "precision_fallback": report.precision_fallback,
        "half_resolution": report.half_resolution,
        "subgroups": {
            "reported_min": s.reported_min,
            "reported_max": s.reported_max,
            "measured": s.measured.map(|m| m.size),
            "broadcasts_ok": s.measured.map(|m| m.broadcasts_ok),
            "subgroup_kernels": s.broadcast_kernels().map_or_else(|why| why.to_string(), |()| "on".to_string()),
        },
        "first_frame_ms": report.first_frame_ms,
        "frame_ms": report.frame_ms,
        "median_ms": report.median_ms,
        "gpu_frame_ms": report.gpu_frame_ms,
        "encode_ms": report.encode_ms,
        "gflop_per_frame": report.gflop_per_frame,
        "fma_peak_gflops": fma_peak_gflops,
        "layer_timing": format!("{:?}", report.layer_method),
        "layers": layers,
    })
}
