//! Criterion benches: end-to-end refinement at 320×256, 640×512 and 1280×1024 (the last
//! skipped when `CI` is set), every distinct convolution-layer shape alone, each with
//! throughput in pixels, and the host's CPU time to encode and finish one GPU-resident frame
//! (up to 3840×2160, no device work). Where the device works, it finishes inside the timed
//! region (`iter_custom` waits for the device before reading the clock).
//!
//! `cargo bench --bench refine` (release build; wgpu validation is off). Set `DGOR_CONV=direct`
//! or `tiled` to bench one variant (default: Auto), `DGOR_SCALE=2` for half resolution,
//! `DGOR_LAYER_SIZE=WxH` for the size the layer benches run at (default 320x256). On lavapipe
//! use `LP_NUM_THREADS` to set its thread count; one 640×512 frame takes seconds there.

use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use dgor_gpu::bench::{DeviceInputs, LayerRunner, SyntheticFrame};
use dgor_gpu::gpu::{create_device, AdapterSelection, GpuContext};
use dgor_gpu::model::LayerKind;
use dgor_gpu::{ConvAlgorithm, ModelConfig, Refiner, RefinerOptions, Resolution, Weights};

fn context() -> Option<GpuContext> {
    // As the CLI: a shader cache per lavapipe vector width (no-op once set; Mesa reads it when
    // the driver loads, at the first instance).
    dgor_gpu::lavapipe::isolate_shader_cache();
    match create_device(&AdapterSelection::Auto) {
        Ok(ctx) => {
            eprintln!("benching on {} ({})", ctx.info.name, ctx.info.driver_info);
            Some(ctx)
        }
        Err(e) => {
            eprintln!("no GPU, skipping benches: {e}");
            None
        }
    }
}

fn options() -> RefinerOptions {
    let conv_algorithm: ConvAlgorithm = std::env::var("DGOR_CONV")
        .map(|v| v.parse().expect("DGOR_CONV"))
        .unwrap_or_default();
    let resolution: Resolution = std::env::var("DGOR_SCALE")
        .map(|v| v.parse().expect("DGOR_SCALE"))
        .unwrap_or_default();
    RefinerOptions {
        conv_algorithm,
        resolution,
        ..Default::default()
    }
}

fn parse_size(text: &str) -> Option<(usize, usize)> {
    let (w, h) = text.split_once('x')?;
    Some((w.parse().ok()?, h.parse().ok()?))
}

fn end_to_end(c: &mut Criterion) {
    let Some(ctx) = context() else { return };
    let weights = Weights::random(ModelConfig::default(), 1);
    let options = options();
    let mut sizes = vec![(320, 256), (640, 512)];
    if std::env::var_os("CI").is_none() {
        sizes.push((1280, 1024));
    }
    let mut group = c.benchmark_group(format!("refine/{:?}", options.conv_algorithm));
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(1))
        .measurement_time(Duration::from_secs(1));
    for (w, h) in sizes {
        let mut refiner =
            Refiner::new(&ctx.device, &ctx.queue, &weights, options).expect("refiner");
        let data = SyntheticFrame::new(w, h);
        let frame = data.frame();
        // Plan and first-use costs stay out of the measurement.
        refiner.refine(&frame).expect("first frame");
        group.throughput(Throughput::Elements((w * h) as u64));
        group.bench_function(BenchmarkId::from_parameter(format!("{w}x{h}")), |b| {
            b.iter_custom(|iters| {
                let start = Instant::now();
                for _ in 0..iters {
                    // refine() submits, waits for the device and reads the outputs back.
                    refiner.refine(&frame).expect("refine");
                }
                start.elapsed()
            })
        });
    }
    group.finish();
}

/// What an embedding viewer pays on its CPU per frame: `Refiner::encode` into a fresh command
/// encoder and `finish`, for a GPU-resident frame whose plan and input bind groups exist (the
/// encoders are dropped unsubmitted, so the device does no work and nothing but the encoding is
/// timed). Planning a size runs no network, so 3840×2160 is cheap here.
fn encode(c: &mut Criterion) {
    let Some(ctx) = context() else { return };
    let weights = Weights::random(ModelConfig::default(), 1);
    let options = options();
    let mut group = c.benchmark_group(format!("encode/{:?}", options.conv_algorithm));
    group
        .sample_size(20)
        .warm_up_time(Duration::from_millis(200))
        .measurement_time(Duration::from_secs(1));
    for (w, h) in [(640, 512), (1280, 1024), (3840, 2160)] {
        let mut refiner =
            Refiner::new(&ctx.device, &ctx.queue, &weights, options).expect("refiner");
        let data = SyntheticFrame::new(w, h);
        let inputs = DeviceInputs::new(&ctx.device, &ctx.queue, &data);
        let frame = inputs.frame(w, h);
        let encoder = || {
            ctx.device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("dgor.bench.encode"),
                })
        };
        // The plan and the input bind groups are built on first use.
        let mut first = encoder();
        refiner.encode(&mut first, &frame).expect("plan");
        drop(first.finish());
        if let Some(plan) = refiner.plan() {
            eprintln!(
                "{w}x{h}: {} dispatches, {} bands, {:.0} MiB of device memory",
                plan.dispatches,
                plan.band_count,
                plan.device_bytes as f64 / (1 << 20) as f64
            );
        }
        group.bench_function(BenchmarkId::from_parameter(format!("{w}x{h}")), |b| {
            b.iter(|| {
                let mut e = encoder();
                refiner.encode(&mut e, &frame).expect("encode");
                e.finish()
            })
        });
    }
    group.finish();
}

fn layers(c: &mut Criterion) {
    let Some(ctx) = context() else { return };
    let weights = Weights::random(ModelConfig::default(), 1);
    let options = options();
    let (w, h) = std::env::var("DGOR_LAYER_SIZE")
        .ok()
        .and_then(|v| parse_size(&v))
        .unwrap_or((320, 256));
    let mut runner =
        LayerRunner::new(&ctx.device, &ctx.queue, &weights, options, w, h).expect("runner");
    let mut group = c.benchmark_group(format!("layer/{:?}/{w}x{h}", options.conv_algorithm));
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(1))
        .measurement_time(Duration::from_secs(1));
    for layer in runner.layers() {
        if layer.macs == 0 {
            continue;
        }
        let spec = weights
            .opm()
            .iter()
            .chain(weights.drm())
            .find(|l| l.spec.prefix == layer.name)
            .map(|l| format!("{}to{}", l.spec.cin, l.spec.cout))
            .unwrap_or_default();
        // Output pixels: MACs divided by the per-pixel MACs of the layer's shape.
        let per_pixel = weights
            .opm()
            .iter()
            .chain(weights.drm())
            .find(|l| l.spec.prefix == layer.name)
            .map(|l| {
                let taps = match l.spec.kind {
                    LayerKind::Conv3x3 { .. } => 9,
                    LayerKind::Deconv4x4 => 4,
                };
                // The plan counts MACs over whole vec4 channel groups.
                (l.spec.cin.div_ceil(4) * 4 * l.spec.cout.div_ceil(4) * 4 * taps) as u64
            })
            .unwrap_or(1)
            .max(1);
        group.throughput(Throughput::Elements((layer.macs / per_pixel).max(1)));
        let id = format!("{} {} ({})", layer.name, spec, layer.kernel);
        group.bench_function(BenchmarkId::from_parameter(id), |b| {
            b.iter_custom(|iters| {
                let mut total = Duration::ZERO;
                for _ in 0..iters {
                    total += runner.run(&layer.dispatches).expect("layer");
                }
                total
            })
        });
    }
    group.finish();
}

criterion_group!(benches, end_to_end, encode, layers);
criterion_main!(benches);
