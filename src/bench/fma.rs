//! The adapter's FMA throughput (shaders/fma_peak.wgsl), the denominator of "fraction of peak"
//! in the reports; a profiling kernel, not one of the engine's.

use std::borrow::Cow;
use std::time::Instant;

use bytemuck::{Pod, Zeroable};

use super::wait;
use crate::Result;

/// The FMA-throughput microbenchmark, the denominator of "fraction of peak" (profiling only; not
/// one of the engine's kernels).
pub const FMA_PEAK_SOURCE: &str = include_str!("../../shaders/fma_peak.wgsl");

/// Parameters of the FMA-peak microbenchmark (fma_peak.wgsl; keep in sync, the kernel tests check).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct FmaParams {
    /// Loop iterations per invocation (128 flops each).
    pub iterations: u32,
    /// Padding to 16 bytes.
    pub _pad: [u32; 3],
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
