//! The public GPU refiner: pipelines built once, a plan per frame size, errors as values.

use super::gpu_frame::{GpuFrame, RefinedTextures};
use super::kernels::storage::StorageWords;
use super::kernels::Kernels;
use super::plan::{BandOptions, ConvAlgorithm, Plan, PlanContext, PlanOptions, PlanSummary};
use super::precision::{Precision, Resolved};
use super::resources::Resources;
use super::subgroups::Subgroups;
use super::upload::CpuUpload;
use super::weights::DeviceWeights;
use crate::frame::{DepthKind, Frame, Refined, Size};
use crate::preprocess::{frame_stats, FrameStats};
use crate::weights::Weights;
use crate::{Error, Result};

/// The resolution the network runs at.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Resolution {
    /// The frame's own resolution: DGORNet as docs/MODEL.md defines it.
    #[default]
    #[cfg_attr(feature = "cli", value(alias = "1"))]
    Full,
    /// Half resolution: the network runs on a quarter of the pixels and M, K and B are
    /// upsampled before the full-resolution fusion (an approximation outside the model contract;
    /// ARCHITECTURE.md "Half-resolution mode").
    #[cfg_attr(feature = "cli", value(alias = "2"))]
    Half,
}

impl std::str::FromStr for Resolution {
    type Err = Error;

    /// `full` (or `1`) or `half` (or `2`, the divisor).
    fn from_str(text: &str) -> Result<Self> {
        match text.trim().to_ascii_lowercase().as_str() {
            "full" | "1" => Ok(Self::Full),
            "half" | "2" => Ok(Self::Half),
            other => Err(Error::InvalidInput(format!(
                "resolution {other:?}: expected full (1) or half (2)"
            ))),
        }
    }
}

/// Settings of a [`Refiner`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RefinerOptions {
    /// Row-band limits for the OPM (defaults come from the device's binding limit).
    pub bands: BandOptions,
    /// Which convolution kernels the OPM uses (docs/PERFORMANCE.md).
    pub conv_algorithm: ConvAlgorithm,
    /// The network's resolution.
    pub resolution: Resolution,
    /// How the tiled and Winograd kernels move their vec4s (the same results either way).
    pub storage_words: StorageWords,
    /// Run the DRM even where the weights' DRM head is constant ([`Weights::constant_drm_head`],
    /// as in the shipped weights). By default such a DRM is skipped and its K and B are written
    /// once per frame size: the same bits, as tests/variants.rs checks with this option.
    pub run_constant_drm: bool,
    /// The OPM's precision: f32 (the default, the contract) or f16 (docs/MODEL.md §8 states its
    /// tolerance); where F16 cannot run, the Refiner runs f32 and
    /// [`Refiner::precision_fallback`] says why.
    pub precision: Precision,
    /// The tile edge (8 or 16) of the cooperative-matrix kernels
    /// ([`ConvAlgorithm::Cooperative`]): one the adapter runs, as
    /// [`crate::gpu::cooperative_tile`] reads it (the Refiner sees only the device, not the
    /// adapter's shape list). `None`: no cooperative-matrix kernels.
    pub cooperative_tile: Option<u32>,
}

impl RefinerOptions {
    fn plan_options(&self, resolved: &Resolved) -> PlanOptions {
        PlanOptions {
            bands: self.bands,
            conv: resolved.conv,
            half_resolution: self.resolution == Resolution::Half,
            run_constant_drm: self.run_constant_drm,
            precision: resolved.precision,
            cooperative_tile: resolved.cooperative_tile,
        }
    }
}

/// Runs DGORNet on a borrowed wgpu device.
///
/// Creating it compiles every pipeline; the first frame of each size builds a plan (buffers,
/// bind groups, the dispatch list; [`Refiner::plan`] summarises it) that later frames of that
/// size replay without allocating. Two Refiners can share one device; a Refiner
/// is `Send`, so it can live on a worker thread.
pub struct Refiner {
    resources: Resources,
    queue: wgpu::Queue,
    kernels: Kernels,
    weights: DeviceWeights,
    options: RefinerOptions,
    resolved: Resolved,
    plan: Option<Plan>,
    upload: Option<CpuUpload>,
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
    ///
    /// The subgroup kernels are compiled only where every subgroup has at least 8 lanes, as the
    /// adapter reports and a probe shader measures ([`Subgroups::probe`]: one small dispatch
    /// and readback); elsewhere [`ConvAlgorithm::Auto`] runs the direct kernels.
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        weights: &Weights,
        options: RefinerOptions,
    ) -> Result<Self> {
        let subgroups = scoped(device, "probing subgroups", || {
            Ok(Subgroups::probe(device, queue))
        })?;
        Self::with_subgroups(device, queue, weights, options, subgroups)
    }

    /// As [`Refiner::new`], with the subgroup facts given instead of probed: a host that knows
    /// its driver misreports, or a test forcing the fallback with [`Subgroups::limited_to`].
    /// Facts that claim more than the device has are refused.
    pub fn with_subgroups(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        weights: &Weights,
        options: RefinerOptions,
        subgroups: Subgroups,
    ) -> Result<Self> {
        if subgroups.feature && !device.features().contains(wgpu::Features::SUBGROUP) {
            return Err(Error::InvalidInput(
                "Subgroups::feature is set but the device was created without Features::SUBGROUP"
                    .into(),
            ));
        }
        let resources = Resources::new(device);
        let storage_words = options.storage_words.resolve(device)?;
        let resolved = Resolved::new(&options, device, subgroups, weights.config())?;
        let (kernels, weights) = scoped(device, "creating pipelines", || {
            let mut kernels = Kernels::new(device, storage_words, subgroups);
            kernels.add_half_variants(device, &resolved.variants);
            let weights = DeviceWeights::upload(&resources, queue, weights, resolved.precision)?;
            Ok((kernels, weights))
        })?;
        Ok(Self {
            resources,
            queue: queue.clone(),
            kernels,
            weights,
            options,
            resolved,
            plan: None,
            upload: None,
            last_stats: None,
        })
    }

    /// Replaces the weights; the next frame builds a new plan.
    pub fn set_weights(&mut self, weights: &Weights) -> Result<()> {
        let res = &self.resources;
        let subgroups = self.kernels.subgroups();
        let resolved = Resolved::new(&self.options, res.device(), subgroups, weights.config())?;
        let queue = &self.queue;
        let kernels = &mut self.kernels;
        self.weights = scoped(res.device(), "uploading weights", || {
            kernels.add_half_variants(res.device(), &resolved.variants);
            DeviceWeights::upload(res, queue, weights, resolved.precision)
        })?;
        self.resolved = resolved;
        self.plan = None;
        Ok(())
    }

    /// The precision the OPM runs ([`RefinerOptions::precision`], or F32 where F16 cannot run).
    pub fn precision(&self) -> Precision {
        self.resolved.precision
    }

    /// Why the Refiner runs f32 although [`Precision::F16`] was asked for, in one line; `None`
    /// where it runs what was asked.
    pub fn precision_fallback(&self) -> Option<&str> {
        self.resolved.fallback.as_deref()
    }

    /// The subgroup facts this Refiner chose its kernels by.
    pub fn subgroups(&self) -> Subgroups {
        self.kernels.subgroups()
    }

    /// What the plan of the last frame size was built as, if there is one.
    pub fn plan(&self) -> Option<PlanSummary> {
        self.plan.as_ref().map(Plan::summary)
    }

    /// The plan itself, for the profiling tools.
    #[cfg(feature = "profiling")]
    pub(crate) fn current_plan(&self) -> Option<&Plan> {
        self.plan.as_ref()
    }

    /// Buffers, textures and bind groups this Refiner has created, for allocation checks.
    pub fn resources_created(&self) -> u64 {
        self.resources.created()
    }

    /// μS, μD and the invalid-pixel counts of the last frame [`Refiner::refine`] refined
    /// successfully (a failed frame leaves the previous value).
    pub fn last_stats(&self) -> Option<FrameStats> {
        self.last_stats
    }

    /// Builds (or keeps) the plan for frames of this size and depth kind, so that the first
    /// frame does not pay for it; fails where the device cannot run such frames.
    pub fn prepare(&mut self, size: Size, depth_kind: DepthKind) -> Result<PlanSummary> {
        self.plan_for(size, depth_kind)?;
        Ok(self.plan.as_ref().expect("planned").summary())
    }

    fn plan_for(&mut self, size: Size, depth_kind: DepthKind) -> Result<&mut Plan> {
        let fits = self
            .plan
            .as_ref()
            .is_some_and(|p| (p.size, p.depth_kind) == (size, depth_kind));
        if !fits {
            // Drop the old plan first so its memory is free for the new one.
            self.plan = None;
            let options = self.options.plan_options(&self.resolved);
            let ctx = PlanContext {
                res: &self.resources,
                queue: &self.queue,
                kernels: &self.kernels,
                weights: &self.weights,
            };
            let plan = scoped(ctx.res.device(), "planning the frame", || {
                Plan::new(&ctx, size, depth_kind, options)
            })?;
            self.plan = Some(plan);
        }
        Ok(self.plan.as_mut().expect("plan was just built"))
    }

    /// Records one frame's refinement into the caller's encoder and returns where the results
    /// will be once the caller submits it. No submit, no map; after the first frame of a size
    /// (and the first sight of a set of input resources) nothing is allocated.
    ///
    /// Frames on the GPU are not checked for all-invalid maps (that needs a readback); such a
    /// frame yields NaN outputs.
    pub fn encode(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        frame: &GpuFrame<'_>,
    ) -> Result<&RefinedTextures> {
        self.plan_for(frame.size(), frame.depth_kind)?;
        let plan = self.plan.as_mut().expect("prepared");
        let (res, kernels) = (&self.resources, &self.kernels);
        scoped(res.device(), "encoding a frame", || {
            plan.encode(res, kernels, encoder, frame)
        })?;
        Ok(&plan.outputs)
    }

    #[cfg(feature = "profiling")]
    /// [`Refiner::encode`] with one compute pass per dispatch and timestamps around each
    /// (`Plan::encode_timed`); src/bench/ reads them for per-layer GFLOP/s.
    pub(crate) fn encode_timed(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        frame: &GpuFrame<'_>,
        queries: &wgpu::QuerySet,
    ) -> Result<()> {
        self.plan_for(frame.size(), frame.depth_kind)?;
        let plan = self.plan.as_mut().expect("prepared");
        let (res, kernels) = (&self.resources, &self.kernels);
        scoped(res.device(), "encoding a timed frame", || {
            plan.encode_timed(res, kernels, encoder, frame, queries)
        })
    }

    #[cfg(feature = "profiling")]
    /// [`Refiner::encode`] of dispatches `range` only (`Plan::encode_range`), for src/bench/.
    pub(crate) fn encode_range(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        frame: &GpuFrame<'_>,
        range: std::ops::Range<usize>,
    ) -> Result<()> {
        self.plan_for(frame.size(), frame.depth_kind)?;
        let plan = self.plan.as_mut().expect("prepared");
        let (res, kernels) = (&self.resources, &self.kernels);
        scoped(res.device(), "encoding part of a frame", || {
            plan.encode_range(res, kernels, encoder, frame, range)
        })
    }

    /// Refines one frame held in CPU memory: upload, [`Refiner::encode`], submit, read back.
    pub fn refine(&mut self, frame: &Frame<'_>) -> Result<Refined> {
        frame.validate()?;
        // Checked on the host so an all-invalid map is an error, not NaN output.
        let stats = frame_stats(frame)?;
        // Planning checks the frame against the device's limits before anything of its size is
        // created, so an oversized frame is an error here rather than a device panic below.
        self.plan_for(frame.size(), frame.depth_kind)?;
        if !self
            .upload
            .as_ref()
            .is_some_and(|u| u.fits(frame.width, frame.height))
        {
            self.upload = None;
            let res = &self.resources;
            let upload = scoped(res.device(), "creating the upload resources", || {
                Ok(CpuUpload::new(res, frame.width, frame.height))
            })?;
            self.upload = Some(upload);
        }
        let mut upload = self.upload.take().expect("just ensured");
        let result = self.refine_uploaded(&mut upload, frame);
        self.upload = Some(upload);
        if result.is_ok() {
            self.last_stats = Some(stats);
        }
        result
    }

    fn refine_uploaded(&mut self, upload: &mut CpuUpload, frame: &Frame<'_>) -> Result<Refined> {
        let device = self.resources.device().clone();
        scoped(&device, "uploading a frame", || {
            upload.write(&self.queue, frame);
            Ok(())
        })?;
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("dgor.frame"),
        });
        let outputs = self.encode(&mut encoder, &upload.gpu_frame(frame))?;
        upload.copy_out(&mut encoder, outputs);
        scoped(&device, "submitting a frame", || {
            self.queue.submit([encoder.finish()]);
            Ok(())
        })?;
        upload.read(&device)
    }
}
