//! Frame and per-layer timing: what `dgor-gpu bench`, the criterion benches and
//! docs/PERFORMANCE.md report.
//!
//! [`run`] refines `frames` synthetic frames of one size and returns the median wall time per
//! frame (upload, GPU work and readback, as [`Refiner::refine`] does it), the median for a
//! GPU-resident frame (encode, submit, wait), the CPU time to encode one frame, and — where the
//! device has `Features::TIMESTAMP_QUERY` — the GPU time and GFLOP/s of every layer, from one
//! extra frame recorded with one compute pass per dispatch. [`fma_peak_gflops`] measures the
//! adapter's FMA throughput with shaders/fma_peak.wgsl, the denominator of "fraction of peak".

mod fma;
mod layers;

use std::fmt;
use std::time::Instant;

use crate::gpu::kernels::Kernel;
use crate::gpu::plan::ConvAlgorithm;
use crate::gpu::{GpuFrame, GpuMap};
use crate::gpu::{Precision, StorageWords, Subgroups};
use crate::{DepthKind, Error, Frame, Refiner, RefinerOptions, Result, Weights};

pub use fma::{fma_peak_gflops, FmaParams, FMA_PEAK_SOURCE};
use layers::{per_layer, per_layer_wall};
pub use layers::{LayerRunner, PlannedLayer};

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
    /// Where its activations lived: f16 where any of its tensors was f16.
    pub precision: Precision,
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
    /// The word size of the tiled and Winograd kernels' storage accesses.
    pub storage_words: StorageWords,
    /// The OPM's precision as the Refiner ran it.
    pub precision: Precision,
    /// Why f16 was asked for and f32 ran, if it was.
    pub precision_fallback: Option<String>,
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
    /// Median CPU milliseconds to encode one frame into a command encoder and finish it.
    pub encode_ms: f64,
    /// Giga-flops of one frame (2 × multiply-accumulates of every convolution).
    pub gflop_per_frame: f64,
    /// Per-layer times (see `layer_method`).
    pub layers: Option<Vec<LayerTime>>,
    /// How `layers` was measured.
    pub layer_method: LayerTiming,
    /// The subgroup facts the kernels were chosen by.
    pub subgroups: Subgroups,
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
            "{}×{} on {} — conv {:?}, storage words {:?}, precision {}{}, subgroups {}{}",
            self.width,
            self.height,
            self.adapter,
            self.conv_algorithm,
            self.storage_words,
            self.precision,
            self.precision_fallback
                .as_ref()
                .map_or(String::new(), |why| format!(" ({why})")),
            match (self.subgroups.measured, self.subgroups.broadcast_kernels()) {
                (Some(m), Ok(())) => format!("{} lanes", m.size),
                (_, Err(why)) => format!("off ({why})"),
                (None, Ok(())) => "?".to_string(),
            },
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
            "  GPU-resident frame: {:.1} ms; CPU encode + finish: {:.3} ms; first frame (with planning): {:.1} ms",
            self.gpu_frame_ms, self.encode_ms, self.first_frame_ms
        )?;
        match &self.layers {
            None => writeln!(f, "  per-layer times: not measured")?,
            Some(layers) => {
                writeln!(f, "  per-layer times by {:?}:", self.layer_method)?;
                let total: f64 = layers.iter().map(|l| l.ms).sum();
                writeln!(
                    f,
                    "  {:<34} {:<28} {:>4} {:>5} {:>10} {:>8} {:>9}",
                    "layer", "kernel", "prec", "disp", "GPU ms", "share", "GFLOP/s"
                )?;
                for l in layers {
                    let gflops = if l.macs > 0 {
                        format!("{:.1}", l.gflops())
                    } else {
                        "-".into()
                    };
                    writeln!(
                        f,
                        "  {:<34} {:<28} {:>4} {:>5} {:>10.2} {:>7.1}% {:>9}",
                        l.name,
                        l.kernel,
                        l.precision,
                        l.dispatches,
                        l.ms,
                        100.0 * l.ms / total.max(1e-9),
                        gflops
                    )?;
                }
                writeln!(
                    f,
                    "  {:<34} {:<28} {:>4} {:>5} {:>10.2}",
                    "sum", "", "", "", total
                )?;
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

pub(crate) fn wait(device: &wgpu::Device) -> Result<()> {
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map(|_| ())
        .map_err(|e| Error::Gpu {
            context: "waiting for the device".into(),
            message: e.to_string(),
        })
}

/// A synthetic frame's inputs as GPU resources, as an embedding host would hold them (the left
/// image a texture, the maps storage buffers).
pub struct DeviceInputs {
    _left: wgpu::Texture,
    left_view: wgpu::TextureView,
    disparity: wgpu::Buffer,
    depth: wgpu::Buffer,
}

impl DeviceInputs {
    /// Uploads `data` to `device`.
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue, data: &SyntheticFrame) -> Self {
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

    /// The GPU-resident frame over these resources (`width × height` as uploaded).
    pub fn frame(&self, width: usize, height: usize) -> GpuFrame<'_> {
        GpuFrame {
            width: width as u32,
            height: height as u32,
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
        // wgpu records the pass into the device's command buffer in `finish`: part of the
        // host's cost of a frame.
        let commands = encoder.finish();
        let encoded = t.elapsed().as_secs_f64() * 1e3;
        queue.submit([commands]);
        wait(device)?;
        // The first use of new input resources builds their bind groups; skip it.
        if i > 0 {
            encode_ms.push(encoded);
            gpu_ms.push(t.elapsed().as_secs_f64() * 1e3);
        }
    }

    let plan = refiner.current_plan().expect("a frame was refined");
    let conv_algorithm = plan.conv_algorithm;
    let storage_words = plan.storage_words;
    let precision = plan.precision;
    let half_resolution = plan.layout.half_resolution;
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
        storage_words,
        precision,
        precision_fallback: refiner.precision_fallback().map(str::to_string),
        half_resolution,
        first_frame_ms,
        median_ms: median(&frame_ms),
        frame_ms,
        gpu_frame_ms: median(&gpu_ms),
        encode_ms: median(&encode_ms),
        gflop_per_frame,
        layers,
        layer_method,
        subgroups: refiner.subgroups(),
    })
}

/// How a layer's kernel is reported: the three passes of a Winograd layer under one name.
pub(crate) fn kernel_label(kernel: Kernel) -> String {
    match kernel {
        Kernel::WinogradInput
        | Kernel::WinogradInputPaired
        | Kernel::WinogradGemm32
        | Kernel::WinogradGemm64
        | Kernel::WinogradOutput
        | Kernel::WinogradOutputPaired => "Winograd F(6×6,3×3)".to_string(),
        other => format!("{other:?}"),
    }
}
