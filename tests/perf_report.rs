//! The measurement behind docs/PERFORMANCE.md, as an ignored test so that `cargo test` stays
//! fast: `python/bench_torch.py --with-dgor` runs it next to PyTorch.
//!
//! `DGOR_BENCH_SIZES=640x512,1280x1024 DGOR_BENCH_FRAMES=3 cargo test --release --test
//! perf_report -- --ignored --nocapture`; `DGOR_CONV=direct|tiled`, `DGOR_SCALE=2`, and
//! `DGOR_BENCH_JSON=path` appends one JSON object per size to `path`, `DGOR_BENCH_LAYERS=0`
//! skips the per-layer timing frame.

use std::io::Write;

use dgor_gpu::bench::{fma_peak_gflops, run, BenchOptions};
use dgor_gpu::gpu::{create_device, AdapterSelection};
use dgor_gpu::{ConvAlgorithm, ModelConfig, RefinerOptions, Resolution, Weights};

fn env(name: &str, default: &str) -> String {
    std::env::var(name).unwrap_or_else(|_| default.to_string())
}

#[test]
#[ignore]
fn performance_report() {
    // As the CLI: a shader cache per lavapipe vector width, before the first instance.
    dgor_gpu::lavapipe::isolate_shader_cache();
    let ctx = create_device(&AdapterSelection::Auto).expect("a GPU adapter");
    let weights = Weights::random(ModelConfig::default(), 1);
    let conv_algorithm: ConvAlgorithm = env("DGOR_CONV", "auto").parse().expect("DGOR_CONV");
    let resolution: Resolution = env("DGOR_SCALE", "1").parse().expect("DGOR_SCALE");
    let frames: usize = env("DGOR_BENCH_FRAMES", "3")
        .parse()
        .expect("DGOR_BENCH_FRAMES");
    let peak = fma_peak_gflops(&ctx.device, &ctx.queue).expect("fma peak");
    eprintln!("FMA peak of {}: {peak:.1} GFLOP/s", ctx.info.name);
    for size in env("DGOR_BENCH_SIZES", "320x256,640x512").split(',') {
        let (w, h) = size.split_once('x').expect("WxH");
        let options = BenchOptions {
            width: w.parse().expect("width"),
            height: h.parse().expect("height"),
            frames,
            warmup: 1,
            refiner: RefinerOptions {
                conv_algorithm,
                resolution,
                ..Default::default()
            },
            per_layer: env("DGOR_BENCH_LAYERS", "1") != "0",
            split_kernels: false,
        };
        let report = run(&ctx.device, &ctx.queue, &weights, &options).expect("bench");
        eprintln!("{report}");
        if let Some(layers) = &report.layers {
            eprintln!("  fraction of FMA peak ({peak:.1} GFLOP/s):");
            for l in layers.iter().filter(|l| l.macs > 0) {
                eprintln!(
                    "    {:<16} {:>7.1} GFLOP/s  {:>5.1}%",
                    l.name,
                    l.gflops(),
                    100.0 * l.gflops() / peak
                );
            }
        }
        if let Ok(path) = std::env::var("DGOR_BENCH_JSON") {
            let layers: Vec<_> = report
                .layers
                .iter()
                .flatten()
                .map(|l| {
                    serde_json::json!({
                        "name": l.name, "kernel": l.kernel, "ms": l.ms,
                        "gflops": l.gflops(), "macs": l.macs,
                    })
                })
                .collect();
            let line = serde_json::json!({
                "adapter": report.adapter,
                "width": report.width,
                "height": report.height,
                "conv": format!("{:?}", report.conv_algorithm),
                "half_resolution": report.half_resolution,
                "median_ms": report.median_ms,
                "frame_ms": report.frame_ms,
                "gpu_frame_ms": report.gpu_frame_ms,
                "encode_ms": report.encode_ms,
                "gflop_per_frame": report.gflop_per_frame,
                "fma_peak_gflops": peak,
                "layers": layers,
            });
            let mut file = std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(&path)
                .expect("DGOR_BENCH_JSON file");
            writeln!(file, "{line}").expect("write json");
        }
    }
}
