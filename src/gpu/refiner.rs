//! The public GPU refiner: pipelines built once, a plan per frame size, errors as values.

use super::kernels::Kernels;
use super::plan::{BandOptions, Plan};
use super::readback::read_f32;
use super::weights::DeviceWeights;
use crate::frame::{Frame, Refined};
use crate::preprocess::{frame_stats, FrameStats};
use crate::weights::Weights;
use crate::{Error, Result};

/// Settings of a [`Refiner`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RefinerOptions {
    /// Row-band limits for the OPM (defaults come from the device's binding limit).
    pub bands: BandOptions,
}

/// Runs DGORNet on a borrowed wgpu device.
///
/// Creating it compiles every pipeline; the first frame of each size builds a [`Plan`] that later
/// frames of that size replay without allocating.
pub struct Refiner {
    device: wgpu::Device,
    queue: wgpu::Queue,
    kernels: Kernels,
    weights: DeviceWeights,
    options: RefinerOptions,
    plan: Option<Plan>,
    last_stats: Option<FrameStats>,
}

/// Runs `work` inside out-of-memory and validation error scopes and turns what they catch into
/// [`Error::Gpu`].
fn scoped<T>(device: &wgpu::Device, context: &str, work: impl FnOnce() -> Result<T>) -> Result<T> {
    let oom = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
    let validation = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let result = work();
    let caught_validation = pollster::block_on(validation.pop());
    let caught_oom = pollster::block_on(oom.pop());
    if let Some(e) = caught_oom.or(caught_validation) {
        return Err(Error::Gpu {
            context: context.to_string(),
            message: e.to_string(),
        });
    }
    result
}

impl Refiner {
    /// Compiles the kernels and uploads `weights` on the host's device.
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        weights: &Weights,
        options: RefinerOptions,
    ) -> Result<Self> {
        let (kernels, weights) = scoped(device, "creating pipelines", || {
            Ok((Kernels::new(device), DeviceWeights::upload(device, weights)))
        })?;
        Ok(Self {
            device: device.clone(),
            queue: queue.clone(),
            kernels,
            weights,
            options,
            plan: None,
            last_stats: None,
        })
    }

    /// Replaces the weights; the next frame builds a new plan.
    pub fn set_weights(&mut self, weights: &Weights) -> Result<()> {
        let device = &self.device;
        self.weights = scoped(device, "uploading weights", || {
            Ok(DeviceWeights::upload(device, weights))
        })?;
        self.plan = None;
        Ok(())
    }

    /// The plan of the last frame size, if any.
    pub fn plan(&self) -> Option<&Plan> {
        self.plan.as_ref()
    }

    /// μS, μD and the invalid-pixel counts of the last refined frame.
    pub fn last_stats(&self) -> Option<FrameStats> {
        self.last_stats
    }

    /// Makes sure a plan for this frame's size and depth kind exists.
    pub fn prepare(&mut self, frame: &Frame<'_>) -> Result<&Plan> {
        let fits = self.plan.as_ref().is_some_and(|p| {
            p.width == frame.width && p.height == frame.height && p.depth_kind == frame.depth_kind
        });
        if !fits {
            // Drop the old plan first so its memory is free for the new one.
            self.plan = None;
            let (device, queue, kernels, weights) =
                (&self.device, &self.queue, &self.kernels, &self.weights);
            let plan = scoped(device, "planning the frame", || {
                Plan::new(
                    device,
                    queue,
                    kernels,
                    weights,
                    frame.width,
                    frame.height,
                    frame.depth_kind,
                    self.options.bands,
                )
            })?;
            self.plan = Some(plan);
        }
        Ok(self.plan.as_ref().expect("plan was just built"))
    }

    /// Refines one frame held in CPU memory.
    pub fn refine(&mut self, frame: &Frame<'_>) -> Result<Refined> {
        frame.validate()?;
        // Checked on the host so an all-invalid map is an error, not NaN output.
        let stats = frame_stats(frame)?;
        self.prepare(frame)?;
        let plan = self.plan.as_ref().expect("prepared");
        let (device, queue, kernels) = (&self.device, &self.queue, &self.kernels);
        scoped(device, "refining a frame", || {
            queue.write_buffer(&plan.rgb, 0, bytemuck::cast_slice(frame.rgb));
            queue.write_buffer(&plan.disparity, 0, bytemuck::cast_slice(frame.disparity));
            queue.write_buffer(&plan.depth, 0, bytemuck::cast_slice(frame.depth));
            let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("dgor.frame"),
            });
            plan.encode(kernels, &mut encoder);
            encoder.copy_buffer_to_buffer(
                &plan.outputs,
                0,
                &plan.staging,
                0,
                (frame.pixel_count() * 12) as u64,
            );
            queue.submit([encoder.finish()]);
            Ok(())
        })?;
        let values = read_f32(device, &plan.staging, frame.pixel_count() * 3)?;
        self.last_stats = Some(stats);
        let n = frame.pixel_count();
        Ok(Refined {
            width: frame.width,
            height: frame.height,
            refined_disparity: values[..n].to_vec(),
            occlusion: values[n..2 * n].to_vec(),
            refined_inverse_depth: values[2 * n..].to_vec(),
        })
    }
}
