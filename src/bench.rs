//! Frame and per-layer timing: what `dgor-gpu bench`, the criterion benches and
//! docs/PERFORMANCE.md report.
//!
//! [`run`] refines `frames` synthetic frames of one size and returns the median wall time per
//! frame (upload, GPU work and readback, as [`Refiner::refine`] does it), the median for a
//! GPU-resident frame (encode, submit, wait), the CPU time to encode one frame, and — where the
//! device has `Features::TIMESTAMP_QUERY` — the GPU time and GFLOP/s of every layer, from one
//! extra frame recorded with one compute pass per dispatch. [`fma_peak_gflops`] measures the
//! adapter's FMA throughput with shaders/fma_peak.wgsl, the denominator of "fraction of peak".

use std::borrow::Cow;
use std::fmt;
use std::time::Instant;

use bytemuck::{Pod, Zeroable};

use crate::gpu::kernels::Kernel;
use crate::gpu::plan::ConvAlgorithm;
use crate::gpu::plan::{Dispatch, Step};
use crate::gpu::readback::read;
use crate::gpu::{GpuFrame, GpuMap};
use crate::{DepthKind, Error, Frame, Refiner, RefinerOptions, Result, Weights};

/// The FMA-throughput microbenchmark, the denominator of "fraction of peak" (profiling only; not
/// one of the engine's kernels).
pub const FMA_PEAK_SOURCE: &str = include_str!("../shaders/fma_peak.wgsl");

/// Parameters of the FMA-peak microbenchmark (fma_peak.wgsl; keep in sync, tests/shaders.rs checks).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct FmaParams {
    /// Loop iterations per invocation (128 flops each).
    pub iterations: u32,
    /// Padding to 16 bytes.
    pub _pad: [u32; 3],
}

/// What to measure.
#[derive(Clone, Debug)]
pub struct BenchOptions {
    /// Frame width.
    pub width: usize,
    /// Frame height.
    pub height: usize,
    /// Timed frames (the median is reported).
    pub frames: usize,
    /// Untimed frames first (the first builds the plan and compiles nothing else).
    pub warmup: usize,
    /// The Refiner's settings (kernel variant, half resolution, bands).
    pub refiner: RefinerOptions,
    /// Also time each layer with timestamp queries (ignored without `TIMESTAMP_QUERY`).
    pub per_layer: bool,
    /// Report each kernel of a layer on its own row (e.g. a Winograd layer's input transform,
    /// GEMM and output transform) instead of one row per layer.
    pub split_kernels: bool,
}

impl Default for BenchOptions {
    fn default() -> Self {
        Self {
            width: 640,
            height: 512,
            frames: 5,
            warmup: 1,
            refiner: RefinerOptions::default(),
            per_layer: true,
            split_kernels: false,
        }
    }
}

/// GPU time of one layer, summed over its row bands.
#[derive(Clone, Debug)]
pub struct LayerTime {
    /// The layer, e.g. `opm.blocks.2` or `fuse and crop`.
    pub name: String,
    /// The kernel that ran it.
    pub kernel: String,
    /// Dispatches (row bands).
    pub dispatches: usize,
    /// GPU milliseconds.
    pub ms: f64,
    /// Multiply-accumulates (0 for non-convolution kernels).
    pub macs: u64,
}

impl LayerTime {
    /// Achieved GFLOP/s (2 flops per multiply-accumulate); 0 for non-convolution kernels.
    pub fn gflops(&self) -> f64 {
        if self.ms > 0.0 {
            2.0 * self.macs as f64 / (self.ms * 1e6)
        } else {
            0.0
        }
    }
}

/// The measurements of [`run`].
#[derive(Clone, Debug)]
pub struct BenchReport {
    /// Adapter name and driver.
    pub adapter: String,
    /// Frame width.
    pub width: usize,
    /// Frame height.
    pub height: usize,
    /// The convolution variant the plan chose.
    pub conv_algorithm: ConvAlgorithm,
    /// Whether the network ran at half resolution.
    pub half_resolution: bool,
    /// Wall milliseconds of the first frame (plan building included).
    pub first_frame_ms: f64,
    /// Wall milliseconds of each timed [`Refiner::refine`] (upload, GPU, readback).
    pub frame_ms: Vec<f64>,
    /// Median of `frame_ms`.
    pub median_ms: f64,
    /// Median wall milliseconds of a GPU-resident frame: encode, submit, wait.
    pub gpu_frame_ms: f64,
    /// Median CPU milliseconds to encode one frame into a command encoder.
    pub encode_ms: f64,
    /// Giga-flops of one frame (2 × multiply-accumulates of every convolution).
    pub gflop_per_frame: f64,
    /// Per-layer times (see `layer_method`).
    pub layers: Option<Vec<LayerTime>>,
    /// How `layers` was measured.
    pub layer_method: LayerTiming,
}

/// How per-layer times were measured.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LayerTiming {
    /// Not measured.
    None,
    /// GPU timestamps around one compute pass per dispatch (`TIMESTAMP_QUERY`).
    Timestamps,
    /// Wall clock around one submission per dispatch (CPU adapters, or no timestamps).
    WallClock,
}

impl BenchReport {
    /// End-to-end GFLOP/s of the median frame.
    pub fn gflops(&self) -> f64 {
        self.gflop_per_frame / (self.median_ms * 1e-3)
    }

    /// Frames per second of the median frame.
    pub fn fps(&self) -> f64 {
        1000.0 / self.median_ms
    }
}

impl fmt::Display for BenchReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{}×{} on {} — conv {:?}{}",
            self.width,
            self.height,
            self.adapter,
            self.conv_algorithm,
            if self.half_resolution {
                ", half resolution"
            } else {
                ""
            }
        )?;
        writeln!(
            f,
            "  frame (upload + GPU + readback): median {:.1} ms over {} frames ({:.2} fps, {:.1} GFLOP/s of {:.1} GFLOP)",
            self.median_ms,
            self.frame_ms.len(),
            self.fps(),
            self.gflops(),
            self.gflop_per_frame
        )?;
        writeln!(
            f,
            "  GPU-resident frame: {:.1} ms; CPU encode: {:.3} ms; first frame (with planning): {:.1} ms",
            self.gpu_frame_ms, self.encode_ms, self.first_frame_ms
        )?;
        match &self.layers {
            None => writeln!(f, "  per-layer times: not measured")?,
            Some(layers) => {
                writeln!(f, "  per-layer times by {:?}:", self.layer_method)?;
                let total: f64 = layers.iter().map(|l| l.ms).sum();
                writeln!(
                    f,
                    "  {:<34} {:<22} {:>5} {:>10} {:>8} {:>9}",
                    "layer", "kernel", "disp", "GPU ms", "share", "GFLOP/s"
                )?;
                for l in layers {
                    let gflops = if l.macs > 0 {
                        format!("{:.1}", l.gflops())
                    } else {
                        "-".into()
                    };
                    writeln!(
                        f,
                        "  {:<34} {:<22} {:>5} {:>10.2} {:>7.1}% {:>9}",
                        l.name,
                        l.kernel,
                        l.dispatches,
                        l.ms,
                        100.0 * l.ms / total.max(1e-9),
                        gflops
                    )?;
                }
                writeln!(f, "  {:<34} {:<22} {:>5} {:>10.2}", "sum", "", "", total)?;
            }
        }
        Ok(())
    }
}

/// A deterministic synthetic frame: smooth colour, disparity 5–60 px, depth 1–5, a few invalid
/// pixels (the kernels do not depend on content; this only keeps the numbers finite).
pub struct SyntheticFrame {
    width: usize,
    height: usize,
    rgb: Vec<f32>,
    disparity: Vec<f32>,
    depth: Vec<f32>,
}

impl SyntheticFrame {
    /// Builds a `width×height` frame.
    pub fn new(width: usize, height: usize) -> Self {
        let n = width * height;
        let mut rgb = Vec::with_capacity(3 * n);
        let mut disparity = Vec::with_capacity(n);
        let mut depth = Vec::with_capacity(n);
        for i in 0..height {
            for j in 0..width {
                let (u, v) = (j as f32 / width as f32, i as f32 / height as f32);
                rgb.extend([u, v, 0.5 + 0.5 * (7.0 * u + 3.0 * v).sin()]);
                let d = 5.0 + 55.0 * (0.5 + 0.5 * (4.0 * u).cos() * (3.0 * v).sin());
                disparity.push(if (i * width + j) % 97 == 0 {
                    f32::NAN
                } else {
                    d
                });
                depth.push(1.0 + 4.0 * (1.0 - d / 60.0));
            }
        }
        Self {
            width,
            height,
            rgb,
            disparity,
            depth,
        }
    }

    /// The frame as the Refiner takes it.
    pub fn frame(&self) -> Frame<'_> {
        Frame {
            width: self.width,
            height: self.height,
            rgb: &self.rgb,
            disparity: &self.disparity,
            depth: &self.depth,
            depth_kind: DepthKind::Depth,
        }
    }
}

fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(|a, b| a.total_cmp(b));
    if v.is_empty() {
        return f64::NAN;
    }
    v[v.len() / 2]
}

fn wait(device: &wgpu::Device) -> Result<()> {
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map(|_| ())
        .map_err(|e| Error::Gpu {
            context: "waiting for the device".into(),
            message: e.to_string(),
        })
}

/// The frame's inputs as GPU resources, as an embedding host would hold them.
struct DeviceInputs {
    _left: wgpu::Texture,
    left_view: wgpu::TextureView,
    disparity: wgpu::Buffer,
    depth: wgpu::Buffer,
}

impl DeviceInputs {
    fn new(device: &wgpu::Device, queue: &wgpu::Queue, data: &SyntheticFrame) -> Self {
        use wgpu::util::DeviceExt;
        let rgba: Vec<f32> = data
            .rgb
            .chunks_exact(3)
            .flat_map(|c| [c[0], c[1], c[2], 1.0])
            .collect();
        let left = device.create_texture_with_data(
            queue,
            &wgpu::TextureDescriptor {
                label: Some("dgor.bench.left"),
                size: wgpu::Extent3d {
                    width: data.width as u32,
                    height: data.height as u32,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: wgpu::TextureFormat::Rgba32Float,
                usage: wgpu::TextureUsages::TEXTURE_BINDING,
                view_formats: &[],
            },
            wgpu::util::TextureDataOrder::LayerMajor,
            bytemuck::cast_slice(&rgba),
        );
        let map = |label: &str, values: &[f32]| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: bytemuck::cast_slice(values),
                usage: wgpu::BufferUsages::STORAGE,
            })
        };
        Self {
            left_view: left.create_view(&wgpu::TextureViewDescriptor::default()),
            _left: left,
            disparity: map("dgor.bench.disparity", &data.disparity),
            depth: map("dgor.bench.depth", &data.depth),
        }
    }

    fn frame(&self, width: usize, height: usize) -> GpuFrame<'_> {
        GpuFrame {
            width,
            height,
            left: &self.left_view,
            disparity: GpuMap::Buffer(&self.disparity),
            depth: GpuMap::Buffer(&self.depth),
            depth_kind: DepthKind::Depth,
        }
    }
}

/// Refines synthetic frames of `options.width × options.height` on the host's device and
/// reports frame, encode and per-layer times.
pub fn run(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    weights: &Weights,
    options: &BenchOptions,
) -> Result<BenchReport> {
    let info = device.adapter_info();
    let mut refiner = Refiner::new(device, queue, weights, options.refiner)?;
    let data = SyntheticFrame::new(options.width, options.height);
    let frame = data.frame();

    let t = Instant::now();
    refiner.refine(&frame)?;
    let first_frame_ms = t.elapsed().as_secs_f64() * 1e3;
    for _ in 1..options.warmup {
        refiner.refine(&frame)?;
    }
    let mut frame_ms = Vec::with_capacity(options.frames);
    for _ in 0..options.frames.max(1) {
        let t = Instant::now();
        refiner.refine(&frame)?;
        frame_ms.push(t.elapsed().as_secs_f64() * 1e3);
    }

    // GPU-resident frames (at most 3): encode (timed on the CPU), submit, wait.
    let inputs = DeviceInputs::new(device, queue, &data);
    let gpu_frame = inputs.frame(options.width, options.height);
    let mut encode_ms = Vec::new();
    let mut gpu_ms = Vec::new();
    for i in 0..options.frames.clamp(1, 3) + 1 {
        let t = Instant::now();
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("dgor.bench.frame"),
        });
        refiner.encode(&mut encoder, &gpu_frame)?;
        let encoded = t.elapsed().as_secs_f64() * 1e3;
        queue.submit([encoder.finish()]);
        wait(device)?;
        // The first use of new input resources builds their bind groups; skip it.
        if i > 0 {
            encode_ms.push(encoded);
            gpu_ms.push(t.elapsed().as_secs_f64() * 1e3);
        }
    }

    let plan = refiner.plan().expect("a frame was refined");
    let conv_algorithm = plan.conv_algorithm;
    let half_resolution = plan.half_resolution;
    let gflop_per_frame = 2.0 * plan.macs() as f64 * 1e-9;
    let timestamps = device.features().contains(wgpu::Features::TIMESTAMP_QUERY);
    let cpu = info.device_type == wgpu::DeviceType::Cpu;
    let (layers, layer_method) = match (options.per_layer, cpu, timestamps) {
        (false, _, _) => (None, LayerTiming::None),
        // lavapipe writes timestamps without waiting for earlier dispatches, so on CPU
        // adapters each dispatch is submitted and waited for on its own instead.
        (true, true, _) | (true, false, false) => (
            Some(per_layer_wall(
                device,
                queue,
                &mut refiner,
                &gpu_frame,
                options.split_kernels,
            )?),
            LayerTiming::WallClock,
        ),
        (true, false, true) => (
            Some(per_layer(
                device,
                queue,
                &mut refiner,
                &gpu_frame,
                options.split_kernels,
            )?),
            LayerTiming::Timestamps,
        ),
    };
    Ok(BenchReport {
        adapter: format!("{} ({})", info.name, info.driver_info),
        width: options.width,
        height: options.height,
        conv_algorithm,
        half_resolution,
        first_frame_ms,
        median_ms: median(&frame_ms),
        frame_ms,
        gpu_frame_ms: median(&gpu_ms),
        encode_ms: median(&encode_ms),
        gflop_per_frame,
        layers,
        layer_method,
    })
}

/// How a layer's kernel is reported: the three passes of a Winograd layer under one name.
fn kernel_label(kernel: Kernel) -> String {
    match kernel {
        Kernel::WinogradInput | Kernel::WinogradGemm32 | Kernel::WinogradOutput => {
            "Winograd F(4×4,3×3)".to_string()
        }
        other => format!("{other:?}"),
    }
}

/// Sums per-dispatch times into per-layer rows: dispatches of one [`Step`] (its row bands and
/// chunks) share a row, and with `split_kernels` so must their kernels.
fn sum_layers(dispatches: &[Dispatch], ms: &[f64], split_kernels: bool) -> Vec<LayerTime> {
    let mut rows: Vec<((Step, Option<Kernel>), LayerTime)> = Vec::new();
    for (d, &ms) in dispatches.iter().zip(ms) {
        let key = (d.step, split_kernels.then_some(d.kernel));
        match rows.iter_mut().find(|(k, _)| *k == key) {
            Some((_, l)) => {
                l.dispatches += 1;
                l.ms += ms;
                l.macs += d.macs;
            }
            None => {
                let name = match key.1 {
                    Some(kernel) => format!("{} {kernel:?}", d.step.name()),
                    None => d.step.name(),
                };
                let row = LayerTime {
                    name,
                    kernel: kernel_label(d.kernel),
                    dispatches: 1,
                    ms,
                    macs: d.macs,
                };
                rows.push((key, row));
            }
        }
    }
    rows.into_iter().map(|(_, row)| row).collect()
}

/// One frame with every dispatch submitted and waited for alone (wall clock, includes a
/// submission's overhead of some 0.1 ms per dispatch).
fn per_layer_wall(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    refiner: &mut Refiner,
    frame: &GpuFrame<'_>,
    split_kernels: bool,
) -> Result<Vec<LayerTime>> {
    let dispatches = refiner.plan().expect("planned").dispatches.clone();
    let mut ms = Vec::with_capacity(dispatches.len());
    for i in 0..dispatches.len() {
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("dgor.bench.dispatch"),
        });
        refiner.encode_range(&mut encoder, frame, i..i + 1)?;
        let t = Instant::now();
        queue.submit([encoder.finish()]);
        wait(device)?;
        ms.push(t.elapsed().as_secs_f64() * 1e3);
    }
    Ok(sum_layers(&dispatches, &ms, split_kernels))
}

/// One frame with a compute pass and two timestamps per dispatch, summed per layer.
fn per_layer(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    refiner: &mut Refiner,
    frame: &GpuFrame<'_>,
    split_kernels: bool,
) -> Result<Vec<LayerTime>> {
    let dispatches = refiner.plan().expect("planned").dispatches.clone();
    let count = 2 * dispatches.len() as u32;
    let queries = device.create_query_set(&wgpu::QuerySetDescriptor {
        label: Some("dgor.bench.timestamps"),
        ty: wgpu::QueryType::Timestamp,
        count,
    });
    let bytes = count as u64 * 8;
    let resolved = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("dgor.bench.resolved"),
        size: bytes,
        usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    let staging = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("dgor.bench.timestamps.staging"),
        size: bytes,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
        label: Some("dgor.bench.timed"),
    });
    refiner.encode_timed(&mut encoder, frame, &queries)?;
    encoder.resolve_query_set(&queries, 0..count, &resolved, 0);
    encoder.copy_buffer_to_buffer(&resolved, 0, &staging, 0, bytes);
    queue.submit([encoder.finish()]);
    // Waits for the frame and fails on a failed map, as the CPU path's readback does.
    let ticks: Vec<u64> = read(device, &staging, count as usize)?;
    let period_ns = queue.get_timestamp_period() as f64;
    let ms: Vec<f64> = (0..dispatches.len())
        .map(|i| ticks[2 * i + 1].saturating_sub(ticks[2 * i]) as f64 * period_ns * 1e-6)
        .collect();
    Ok(sum_layers(&dispatches, &ms, split_kernels))
}

/// The adapter's f32 FMA throughput in GFLOP/s, from shaders/fma_peak.wgsl (best of a few runs
/// of `invocations × iterations × 128` flops).
pub fn fma_peak_gflops(device: &wgpu::Device, queue: &wgpu::Queue) -> Result<f64> {
    use wgpu::util::DeviceExt;
    let cpu = device.adapter_info().device_type == wgpu::DeviceType::Cpu;
    // About 0.5 TFLOP on a discrete GPU, 10 GFLOP on a CPU adapter.
    let (workgroups, iterations): (u32, u32) = if cpu { (256, 4096) } else { (65535, 8192) };
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("dgor.shader.fma_peak"),
        source: wgpu::ShaderSource::Wgsl(Cow::Borrowed(FMA_PEAK_SOURCE)),
    });
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some("dgor.pipeline.fma_peak"),
        layout: None,
        module: &module,
        entry_point: Some("fma_peak"),
        compilation_options: Default::default(),
        cache: None,
    });
    let params = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("dgor.bench.fma_params"),
        contents: bytemuck::bytes_of(&FmaParams {
            iterations,
            _pad: [0; 3],
        }),
        usage: wgpu::BufferUsages::UNIFORM,
    });
    let sink = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("dgor.bench.fma_sink"),
        size: workgroups as u64 * 64 * 16,
        usage: wgpu::BufferUsages::STORAGE,
        mapped_at_creation: false,
    });
    let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("dgor.bg.fma_peak"),
        layout: &pipeline.get_bind_group_layout(0),
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: params.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: sink.as_entire_binding(),
            },
        ],
    });
    let flops = workgroups as f64 * 64.0 * iterations as f64 * 128.0;
    let mut best = f64::MAX;
    for run in 0..4 {
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("dgor.bench.fma"),
        });
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("dgor.fma_peak"),
                timestamp_writes: None,
            });
            pass.set_pipeline(&pipeline);
            pass.set_bind_group(0, &group, &[]);
            pass.dispatch_workgroups(workgroups, 1, 1);
        }
        let t = Instant::now();
        queue.submit([encoder.finish()]);
        wait(device)?;
        // The first run includes pipeline compilation on lazy drivers.
        if run > 0 {
            best = best.min(t.elapsed().as_secs_f64());
        }
    }
    Ok(flops / best * 1e-9)
}

/// One layer of a plan, for timing it alone.
#[derive(Clone, Debug)]
pub struct PlannedLayer {
    /// The layer's name ([`Step::name`] of its dispatches).
    pub name: String,
    /// The kernel.
    pub kernel: String,
    /// Its dispatches (one per row band).
    pub dispatches: Vec<usize>,
    /// Multiply-accumulates over all its dispatches.
    pub macs: u64,
}

/// A Refiner with a planned, fully computed frame whose dispatches can be replayed one layer
/// at a time (the per-layer criterion benches). The inputs stay on the device.
pub struct LayerRunner {
    refiner: Refiner,
    inputs: DeviceInputs,
    width: usize,
    height: usize,
    device: wgpu::Device,
    queue: wgpu::Queue,
}

impl LayerRunner {
    /// Plans `width×height` frames and runs one, so that every buffer holds real activations.
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        weights: &Weights,
        options: RefinerOptions,
        width: usize,
        height: usize,
    ) -> Result<Self> {
        let mut refiner = Refiner::new(device, queue, weights, options)?;
        let data = SyntheticFrame::new(width, height);
        refiner.refine(&data.frame())?;
        let inputs = DeviceInputs::new(device, queue, &data);
        let mut runner = Self {
            refiner,
            inputs,
            width,
            height,
            device: device.clone(),
            queue: queue.clone(),
        };
        let all: Vec<usize> = (0..runner.dispatch_count()).collect();
        runner.run(&all)?;
        Ok(runner)
    }

    fn dispatch_count(&self) -> usize {
        self.refiner.plan().expect("planned").dispatches.len()
    }

    /// The plan's layers in dispatch order of their first band.
    pub fn layers(&self) -> Vec<PlannedLayer> {
        let mut layers: Vec<(Step, PlannedLayer)> = Vec::new();
        let plan = self.refiner.plan().expect("planned");
        for (i, d) in plan.dispatches.iter().enumerate() {
            match layers.iter_mut().find(|(step, _)| *step == d.step) {
                Some((_, l)) => {
                    l.dispatches.push(i);
                    l.macs += d.macs;
                }
                None => layers.push((
                    d.step,
                    PlannedLayer {
                        name: d.step.name(),
                        kernel: kernel_label(d.kernel),
                        dispatches: vec![i],
                        macs: d.macs,
                    },
                )),
            }
        }
        layers.into_iter().map(|(_, layer)| layer).collect()
    }

    /// Encodes `dispatches` (each in its own compute pass), submits and waits; returns the
    /// wall time from submission to completion.
    pub fn run(&mut self, dispatches: &[usize]) -> Result<std::time::Duration> {
        let frame = self.inputs.frame(self.width, self.height);
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("dgor.bench.layer"),
            });
        for &i in dispatches {
            self.refiner.encode_range(&mut encoder, &frame, i..i + 1)?;
        }
        let t = Instant::now();
        self.queue.submit([encoder.finish()]);
        wait(&self.device)?;
        Ok(t.elapsed())
    }
}
