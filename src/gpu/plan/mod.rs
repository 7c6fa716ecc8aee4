//! The per-resolution plan: every buffer, bind group and dispatch of a frame, built once.
//!
//! Creating buffers and bind groups is expensive, so a frame of a known size only uploads its
//! inputs and replays `dispatches`. Building a plan is a few small steps: a pure
//! [`BandLayout`](layout::BandLayout) (canvases, row bands, Winograd chunks; ARCHITECTURE.md
//! "Bands"), the named [`PlanBuffers`](buffers::PlanBuffers), the dispatch list from one emitter
//! per stage (emit.rs), and the bind groups they name (groups.rs).
//!
//! When the engine submits: building a plan writes the parameter buffer with
//! `Queue::write_buffer` and submits one command buffer of its own, the position-table dispatch
//! (the tables depend only on the canvas). Encoding a frame never submits.

mod algorithm;
mod buffers;
mod emit;
mod groups;
mod inputs;
pub(crate) mod layout;
mod windows;

use buffers::{Allocator, ParamsArena, PlanBuffers};
use emit::{ChosenLayer, Emitter};
use groups::PlanBindGroups;
use inputs::InputCache;
use layout::{position_terms_offset, BandLayout, DeviceLimits, NetworkShape, OpmShape};

pub use algorithm::ConvAlgorithm;
pub use groups::GroupId;
pub use layout::WINOGRAD_SCRATCH_BYTES;

use super::gpu_frame::{GpuFrame, RefinedTextures};
use super::kernels::storage::StorageWords;
use super::kernels::{tiled, Halves, Kernel, Kernels};
use super::precision::Precision;
use super::resources::Resources;
use super::selection::Capabilities;
use super::weights::DeviceWeights;
use crate::frame::{DepthKind, Size};
use crate::gpu::refiner::Resolution;
use crate::model::{drm_layers, opm_layers, LayerId};
use crate::{Error, Result};

/// How a frame is split and how big the plan may grow.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BandOptions {
    /// Upper bound on output rows per OPM band (tests force small bands with it).
    pub max_band_rows: Option<usize>,
    /// Upper bound on one band buffer in bytes; the device's binding limit applies regardless.
    pub max_band_bytes: Option<u64>,
    /// Upper bound on the tile rows (6 output rows each) of one Winograd chunk (tests force
    /// several chunks per band with it).
    pub max_winograd_tile_rows: Option<usize>,
    /// Upper bound on one binding of a whole-canvas buffer (the packed frame, the DRM's
    /// activations, K/B) in bytes; the device's binding limit applies regardless. Larger buffers
    /// are bound in row windows, one dispatch each (tests force windows with it).
    pub max_window_bytes: Option<u64>,
}

/// What a plan is built for besides the frame size.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PlanOptions {
    /// Band limits.
    pub bands: BandOptions,
    /// Convolution variant.
    pub conv: ConvAlgorithm,
    /// Run the network at half resolution and upsample M, K and B (ARCHITECTURE.md).
    pub half_resolution: bool,
    /// Run the DRM even where its head is constant (then K and B are written once instead).
    pub run_constant_drm: bool,
    /// The OPM's precision, as the Refiner resolved it (`selection::half_precision`).
    pub precision: Precision,
    /// The cooperative-matrix tile edge under [`ConvAlgorithm::Cooperative`] (8 or 16).
    pub cooperative_tile: u32,
}

/// What a dispatch computes: a structured id for profiling and labels, never parsed from text.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Step {
    /// The position tables (once, when the plan is built).
    PositionTables,
    /// Pass 1 of the valid-pixel means.
    PartialSums,
    /// Pass 2 of the valid-pixel means.
    Means,
    /// Depth alignment (§2 step 3b): the weighted moments of fit `0..ALIGN_PASSES`.
    AlignMoments(usize),
    /// Depth alignment: solving fit `0..ALIGN_PASSES`.
    AlignFit(usize),
    /// Normalising and padding the frame into the packed canvas.
    Pack,
    /// Half mode: the packed canvas's 2×2 means.
    Downsample,
    /// A layer of the OPM or the DRM.
    Layer(LayerId),
    /// Fill alignment (§4.4): the weighted moments of fit `0..ALIGN_PASSES`.
    FillMoments(usize),
    /// Fill alignment: solving fit `0..ALIGN_PASSES`.
    FillFit(usize),
    /// Fusion and crop.
    Fuse,
    /// Half mode: upsampling M, K and B, fusion and crop.
    FuseUpsampled,
}

impl Step {
    /// The name reports use, e.g. `opm.blocks.2` or `fuse and crop` (the checkpoint's layer
    /// names for the network's layers).
    pub fn name(self) -> String {
        match self {
            Self::PositionTables => "position tables".into(),
            Self::PartialSums => "valid-pixel partial sums".into(),
            Self::Means => "valid-pixel means".into(),
            Self::AlignMoments(pass) => format!("depth alignment moments {pass}"),
            Self::AlignFit(pass) => format!("depth alignment fit {pass}"),
            Self::Pack => "normalise and pad".into(),
            Self::Downsample => "downsample to half resolution".into(),
            Self::Layer(layer) => layer.prefix(),
            Self::FillMoments(pass) => format!("fill alignment moments {pass}"),
            Self::FillFit(pass) => format!("fill alignment fit {pass}"),
            Self::Fuse => "fuse and crop".into(),
            Self::FuseUpsampled => "upsample, fuse and crop".into(),
        }
    }
}

/// One recorded dispatch.
#[derive(Clone, Debug)]
pub struct Dispatch {
    /// What it computes (profiling groups dispatches by it).
    pub step: Step,
    /// Its debug label, e.g. `opm.blocks.2 band 1`.
    pub label: String,
    /// The pipeline.
    pub kernel: super::kernels::Kernel,
    /// Which of its activation bindings are f16 (the pipeline is the kernel's variant for them).
    pub halves: super::kernels::Halves,
    /// Which bind group it uses.
    pub binding: Binding,
    /// Dynamic offset of its parameters in the uniform buffer.
    pub params_offset: u32,
    /// Workgroup counts.
    pub workgroups: [u32; 3],
    /// Multiply-accumulates it performs (for GFLOP/s reports), 0 for non-conv kernels.
    pub macs: u64,
}

/// Where a dispatch's bind group comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Binding {
    /// One of the plan's own bind groups.
    Plan(GroupId),
    /// The reduction's bind group for the frame's input resources.
    InputReduce,
    /// The packing kernel's bind group for the frame's input resources, row chunk `0`.
    InputPack(usize),
}

/// What a plan was built as: the sizes, bands, kernel variant and memory of the frames it
/// serves ([`crate::Refiner::plan`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub struct PlanSummary {
    /// The frame size.
    pub size: Size,
    /// The canvas (both sides multiples of 4).
    pub canvas: Size,
    /// The canvas the network runs on (the half canvas at [`Resolution::Half`]).
    pub network_canvas: Size,
    /// How the monocular map is read.
    pub depth_kind: DepthKind,
    /// OPM output rows per band.
    pub band_rows: usize,
    /// Number of OPM bands.
    pub band_count: usize,
    /// The convolution variant the OPM runs (never `Auto`).
    pub conv_algorithm: ConvAlgorithm,
    /// The word size of the tiled and Winograd kernels' storage accesses (never `Auto`).
    pub storage_words: StorageWords,
    /// The OPM's precision.
    pub precision: Precision,
    /// The network's resolution.
    pub resolution: Resolution,
    /// Bytes of every device buffer and texture the plan owns.
    pub device_bytes: u64,
    /// Dispatches per frame.
    pub dispatches: usize,
    /// Whether the DRM runs; false where its head is constant and K and B were written once.
    pub runs_drm: bool,
    /// Multiply-accumulates per frame.
    pub macs: u64,
}

/// Everything needed to refine frames of one size.
pub(crate) struct Plan {
    /// The frame size.
    pub size: Size,
    /// How the monocular map is read.
    pub depth_kind: DepthKind,
    /// Canvases, bands and chunks.
    pub layout: BandLayout,
    /// The convolution variant the OPM runs (never `Auto`).
    pub conv_algorithm: ConvAlgorithm,
    /// The word size the tiled and Winograd kernels were compiled with (never `Auto`).
    pub storage_words: StorageWords,
    /// The OPM's precision.
    pub precision: Precision,
    /// Bytes of all device buffers this plan owns.
    pub device_bytes: u64,
    /// Where each frame's results land.
    pub outputs: RefinedTextures,
    /// The replayed work of one frame.
    pub dispatches: Vec<Dispatch>,
    buffers: PlanBuffers,
    bind_groups: PlanBindGroups,
    params: wgpu::Buffer,
    inputs: InputCache,
}

/// The device-side things a plan is built from.
pub struct PlanContext<'a> {
    /// The counted device.
    pub res: &'a Resources,
    /// Its queue (the plan's one setup submission).
    pub queue: &'a wgpu::Queue,
    /// The compiled kernels.
    pub kernels: &'a Kernels,
    /// The uploaded weights.
    pub weights: &'a DeviceWeights,
}

impl Plan {
    /// Builds the plan for `width×height` frames and computes the position tables once.
    pub fn new(
        ctx: &PlanContext<'_>,
        size: Size,
        depth_kind: DepthKind,
        options: PlanOptions,
    ) -> Result<Self> {
        let conv_algorithm = options
            .conv
            .resolve(ctx.kernels.subgroups().broadcast_kernels())?;
        let caps = Capabilities {
            algorithm: conv_algorithm,
            position_channels_per_axis: ctx.weights.config.position_channels_per_axis,
            precision: options.precision,
            cooperative_tile: options.cooperative_tile,
        };
        let opm = ChosenLayer::network(opm_layers(&ctx.weights.config), caps);
        let drm = ChosenLayer::network(drm_layers(), caps);
        let device_limits = ctx.res.device().limits();
        let limits = DeviceLimits::of(&device_limits);
        let layout = BandLayout::new(
            size,
            options.half_resolution,
            &network_shape(ctx.weights, &opm),
            limits,
            options.bands,
            crate::gpu::kernels::reduce::PIXELS_PER_WORKGROUP as u64,
        )?;
        let mut alloc = Allocator::new(ctx.res, limits.max_buffer);
        let buffers = PlanBuffers::new(&mut alloc, &layout)?;
        let outputs = alloc.outputs(layout.frame);

        let mut emit = Emitter::new(
            ParamsArena::new(&device_limits),
            &layout,
            ctx.weights,
            (&opm, &drm),
        );
        let position_tables = emit.position_tables();
        let resample = emit.frame_inputs(depth_kind);
        emit.opm();
        // A constant head makes K and B its bias whatever the DRM computes before it: they
        // are written once below instead (the same values the head would store).
        let constant_drm = ctx
            .weights
            .constant_drm_head
            .filter(|_| !options.run_constant_drm);
        if constant_drm.is_none() {
            emit.drm();
        }
        emit.fill_alignment(resample.is_some());
        emit.fusion(resample);
        let Emitter {
            params, dispatches, ..
        } = emit;
        let params = params.upload(&mut alloc, ctx.queue)?;
        let bind_groups = PlanBindGroups::new(
            ctx.res,
            ctx.kernels,
            ctx.weights,
            &layout,
            &buffers,
            &outputs,
            &params,
        );
        if ctx.weights.config.position_channels_per_axis > 0 {
            compute_position_tables(ctx, &bind_groups, &position_tables);
        }
        write_position_terms(ctx, &buffers, layout.network);
        if let Some(kb) = constant_drm {
            write_constant_scale_shift(ctx, &buffers, kb);
        }
        Ok(Self {
            size,
            depth_kind,
            layout,
            conv_algorithm,
            storage_words: ctx.kernels.storage_words(),
            precision: options.precision,
            device_bytes: alloc.bytes,
            outputs,
            dispatches,
            buffers,
            bind_groups,
            params,
            inputs: InputCache::default(),
        })
    }

    /// Records the frame's work into one compute pass of the caller's encoder.
    pub fn encode(
        &mut self,
        res: &Resources,
        kernels: &Kernels,
        encoder: &mut wgpu::CommandEncoder,
        frame: &GpuFrame<'_>,
    ) -> Result<()> {
        self.record(
            res,
            kernels,
            encoder,
            frame,
            Recording::Range(0..self.dispatches.len()),
        )
    }

    #[cfg(feature = "profiling")]
    /// Records only dispatches `range` (in one compute pass). Replaying every dispatch in order,
    /// each range in its own submission, computes the same frame; src/bench/ times layers
    /// this way on adapters whose timestamps do not wait for the work (lavapipe).
    pub fn encode_range(
        &mut self,
        res: &Resources,
        kernels: &Kernels,
        encoder: &mut wgpu::CommandEncoder,
        frame: &GpuFrame<'_>,
        range: std::ops::Range<usize>,
    ) -> Result<()> {
        self.record(res, kernels, encoder, frame, Recording::Range(range))
    }

    #[cfg(feature = "profiling")]
    /// Like [`Plan::encode`], but one compute pass per dispatch, with timestamps `2i` and
    /// `2i + 1` of `queries` written at the start and end of dispatch `i` (for src/bench/;
    /// needs `Features::TIMESTAMP_QUERY` and `2 · dispatches.len()` queries).
    pub fn encode_timed(
        &mut self,
        res: &Resources,
        kernels: &Kernels,
        encoder: &mut wgpu::CommandEncoder,
        frame: &GpuFrame<'_>,
        queries: &wgpu::QuerySet,
    ) -> Result<()> {
        self.record(res, kernels, encoder, frame, Recording::Timed(queries))
    }

    fn check_frame(&self, frame: &GpuFrame<'_>) -> Result<()> {
        frame.validate()?;
        let size = self.size;
        if (frame.size(), frame.depth_kind) == (size, self.depth_kind) {
            return Ok(());
        }
        Err(Error::InvalidInput(format!(
            "the plan is for {}×{} {:?} frames, got {}×{} {:?}",
            size.width, size.height, self.depth_kind, frame.width, frame.height, frame.depth_kind
        )))
    }

    fn record(
        &mut self,
        res: &Resources,
        kernels: &Kernels,
        encoder: &mut wgpu::CommandEncoder,
        frame: &GpuFrame<'_>,
        recording: Recording<'_>,
    ) -> Result<()> {
        self.check_frame(frame)?;
        let textures = frame.maps_are_textures()?;
        let inputs = self.inputs.groups(
            res,
            kernels,
            (&self.layout, &self.buffers),
            &self.params,
            frame,
            textures,
        );
        // `current` is the pipeline last set on the pass: consecutive dispatches of one kernel
        // (a layer's bands and chunks) set it once.
        let work = |pass: &mut wgpu::ComputePass<'_>,
                    current: &mut Option<(Kernel, Halves)>,
                    dispatch: &Dispatch| {
            let (kernel, group) = match dispatch.binding {
                Binding::Plan(id) => (dispatch.kernel, self.bind_groups.get(id)),
                Binding::InputReduce => (dispatch.kernel.for_inputs(textures), &inputs.reduce),
                Binding::InputPack(chunk) => {
                    (dispatch.kernel.for_inputs(textures), &inputs.pack[chunk])
                }
            };
            let pipeline = (kernel, dispatch.halves);
            if *current != Some(pipeline) {
                pass.set_pipeline(kernels.pipeline(kernel, dispatch.halves));
                *current = Some(pipeline);
            }
            pass.set_bind_group(0, group, &[dispatch.params_offset]);
            let [x, y, z] = dispatch.workgroups;
            pass.dispatch_workgroups(x, y, z);
        };
        match recording {
            Recording::Range(range) => {
                let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("dgor.refine"),
                    timestamp_writes: None,
                });
                let mut current = None;
                for dispatch in &self.dispatches[range] {
                    work(&mut pass, &mut current, dispatch);
                }
            }
            Recording::Timed(query_set) => {
                for (i, dispatch) in self.dispatches.iter().enumerate() {
                    let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                        label: Some(&dispatch.label),
                        timestamp_writes: Some(wgpu::ComputePassTimestampWrites {
                            query_set,
                            beginning_of_pass_write_index: Some(2 * i as u32),
                            end_of_pass_write_index: Some(2 * i as u32 + 1),
                        }),
                    });
                    // A new pass starts with no pipeline.
                    work(&mut pass, &mut None, dispatch);
                }
            }
        }
        Ok(())
    }

    /// Total multiply-accumulates of one frame.
    pub fn macs(&self) -> u64 {
        self.dispatches.iter().map(|d| d.macs).sum()
    }

    /// What the plan was built as.
    pub fn summary(&self) -> PlanSummary {
        let layout = &self.layout;
        PlanSummary {
            size: self.size,
            canvas: layout.canvas,
            network_canvas: layout.network,
            depth_kind: self.depth_kind,
            band_rows: layout.band_rows,
            band_count: layout.band_count,
            conv_algorithm: self.conv_algorithm,
            storage_words: self.storage_words,
            precision: self.precision,
            resolution: if layout.half_resolution {
                Resolution::Half
            } else {
                Resolution::Full
            },
            device_bytes: self.device_bytes,
            dispatches: self.dispatches.len(),
            runs_drm: self
                .dispatches
                .iter()
                .any(|d| matches!(d.step, Step::Layer(LayerId::Drm(_)))),
            macs: self.macs(),
        }
    }
}

/// What [`Plan::record`] records.
enum Recording<'a> {
    /// These dispatches, in one compute pass.
    Range(std::ops::Range<usize>),
    /// Every dispatch in its own pass between two timestamps (only profiling records this).
    #[cfg_attr(not(feature = "profiling"), allow(dead_code))]
    Timed(&'a wgpu::QuerySet),
}

/// What the band layout needs of the network: the OPM's channel groups and which of its layers
/// run as Winograd in this plan (`opm`, chosen by gpu/selection.rs), and the DRM's layers.
fn network_shape(weights: &DeviceWeights, opm: &[ChosenLayer]) -> NetworkShape {
    let opm = weights
        .opm
        .iter()
        .zip(opm)
        .map(|(slot, layer)| OpmShape {
            cin_groups: slot.cin_groups,
            cout_groups: slot.cout_groups,
            winograd: layer.kernel.is_winograd(),
        })
        .collect();
    NetworkShape {
        opm,
        drm: drm_layers(),
        position_per_axis: weights.config.position_channels_per_axis,
    }
}

/// Writes block 0's position terms after the tables (conv3x3_tiled16_opm_input reads them in
/// place of the position channels; `kernels::tiled::position_terms`).
fn write_position_terms(ctx: &PlanContext<'_>, buffers: &PlanBuffers, network: Size) {
    if let Some(weights) = &ctx.weights.position_weights {
        let terms = tiled::position_terms(weights, network.height, network.width);
        let offset = position_terms_offset(ctx.weights.config.position_channels_per_axis, network);
        ctx.queue
            .write_buffer(&buffers.position, offset, bytemuck::cast_slice(&terms));
    }
}

/// K and B at every pixel of the network canvas, as the DRM head stores them (`[K, B, 0, 0]`,
/// its padded channels zero): for weights whose head is constant, once per plan.
fn write_constant_scale_shift(ctx: &PlanContext<'_>, buffers: &PlanBuffers, [k, b]: [f32; 2]) {
    let buffer = buffers.drm.scale_shift();
    let pixels = (buffer.size() / 16) as usize;
    let values = vec![[k, b, 0.0, 0.0]; pixels];
    ctx.queue
        .write_buffer(buffer, 0, bytemuck::cast_slice(&values));
}

/// Runs the position-table dispatch in a submission of its own (the plan's one submit).
fn compute_position_tables(ctx: &PlanContext<'_>, groups: &PlanBindGroups, dispatch: &Dispatch) {
    let mut encoder = ctx
        .res
        .device()
        .create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("dgor.plan.setup"),
        });
    {
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("dgor.plan.position"),
            timestamp_writes: None,
        });
        pass.set_pipeline(ctx.kernels.pipeline(dispatch.kernel, dispatch.halves));
        pass.set_bind_group(0, groups.get(GroupId::Position), &[dispatch.params_offset]);
        let [x, y, z] = dispatch.workgroups;
        pass.dispatch_workgroups(x, y, z);
    }
    ctx.queue.submit([encoder.finish()]);
}
