//! Per-layer timing: one frame with a pass (and two timestamps) or a submission per dispatch,
//! summed per [`Step`], and the [`LayerRunner`] the per-layer criterion benches replay.

use std::time::Instant;

use super::{kernel_label, wait, DeviceInputs, LayerTime, SyntheticFrame};
use crate::gpu::kernels::Kernel;
use crate::gpu::plan::{Dispatch, Step};
use crate::gpu::readback::read;
use crate::gpu::{GpuFrame, Precision};
use crate::{Refiner, RefinerOptions, Result, Weights};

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
                l.precision = l.precision.max(dispatch_precision(d));
            }
            None => {
                let name = match key.1 {
                    Some(kernel) => format!("{} {kernel:?}", d.step.name()),
                    None => d.step.name(),
                };
                let row = LayerTime {
                    name,
                    kernel: kernel_label(d.kernel),
                    precision: dispatch_precision(d),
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
pub(super) fn per_layer_wall(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    refiner: &mut Refiner,
    frame: &GpuFrame<'_>,
    split_kernels: bool,
) -> Result<Vec<LayerTime>> {
    let dispatches = refiner.current_plan().expect("planned").dispatches.clone();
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
pub(super) fn per_layer(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    refiner: &mut Refiner,
    frame: &GpuFrame<'_>,
    split_kernels: bool,
) -> Result<Vec<LayerTime>> {
    let dispatches = refiner.current_plan().expect("planned").dispatches.clone();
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

/// f16 where any activation binding of `d` is f16.
fn dispatch_precision(d: &Dispatch) -> Precision {
    match d.halves.is_none() {
        true => Precision::F32,
        false => Precision::F16,
    }
}

/// One layer of a plan, for timing it alone.
#[derive(Clone, Debug)]
pub struct PlannedLayer {
    /// The layer's name, from the structured id of its dispatches (e.g. `opm.blocks.2`).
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
        self.refiner
            .current_plan()
            .expect("planned")
            .dispatches
            .len()
    }

    /// The plan's layers in dispatch order of their first band.
    pub fn layers(&self) -> Vec<PlannedLayer> {
        let mut layers: Vec<(Step, PlannedLayer)> = Vec::new();
        let plan = self.refiner.current_plan().expect("planned");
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
