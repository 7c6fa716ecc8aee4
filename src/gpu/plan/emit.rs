//! The dispatch list of a plan, stage by stage: frame inputs (means, packing, downsampling), the
//! OPM in row bands, the DRM on the whole canvas, fusion. Each dispatch names its bind group by
//! [`GroupId`] and its parameters by their slot in the [`ParamsArena`].

use std::ops::Range;

use super::buffers::ParamsArena;
use super::groups::{Band, GroupId};
use super::layout::BandLayout;
use super::{Binding, Dispatch, Step};
use crate::frame::DepthKind;
use crate::gpu::kernels::direct::ConvParams;
use crate::gpu::kernels::fill_fit::FillFitParams;
use crate::gpu::kernels::fuse::FuseParams;
use crate::gpu::kernels::pack::PackParams;
use crate::gpu::kernels::position::PositionParams;
use crate::gpu::kernels::reduce::{ReduceParams, PIXELS_PER_WORKGROUP};
use crate::gpu::kernels::resample::ResampleParams;
use crate::gpu::kernels::winograd::{WinogradParams, TILE as WINOGRAD_TILE};
use crate::gpu::kernels::{fuse, pack, position, resample, winograd, Halves, Kernel};
use crate::gpu::selection::{self, Capabilities, Grid, LayerKernel, Passes};
use crate::gpu::weights::{DeviceWeights, LayerSlot};
use crate::model::{DepthAlignment, FillAlignment, LayerId, LayerKind, LayerSpec};
use crate::preprocess::ALIGN_PASSES;

/// Multiply-accumulates per output pixel of a layer with `taps` kernel taps.
fn macs_per_pixel(slot: &LayerSlot, taps: u64) -> u64 {
    slot.cin_groups as u64 * 4 * slot.cout_groups as u64 * 4 * taps
}

/// Where the uniform parameters of the half-resolution kernels sit (downsampling and the
/// upsampling fusion share them).
#[derive(Clone, Copy, Debug)]
pub(super) struct ResampleSlot(u32);

/// Appends a plan's dispatches and their parameters.
pub(super) struct Emitter<'a> {
    pub params: ParamsArena,
    pub dispatches: Vec<Dispatch>,
    layout: &'a BandLayout,
    weights: &'a DeviceWeights,
    opm: &'a [ChosenLayer],
    drm: &'a [ChosenLayer],
}

impl<'a> Emitter<'a> {
    /// An emitter of the layers `opm` and `drm` (their kernels chosen for this plan).
    pub fn new(
        params: ParamsArena,
        layout: &'a BandLayout,
        weights: &'a DeviceWeights,
        (opm, drm): (&'a [ChosenLayer], &'a [ChosenLayer]),
    ) -> Self {
        Self {
            params,
            dispatches: Vec::new(),
            layout,
            weights,
            opm,
            drm,
        }
    }

    fn push(&mut self, step: Step, label: String, work: Work) {
        self.dispatches.push(work.into_dispatch(step, label));
    }

    fn per_axis(&self) -> usize {
        self.weights.config.position_channels_per_axis
    }

    /// The one-off position-table dispatch (run when the plan is built, not per frame).
    pub fn position_tables(&mut self) -> Dispatch {
        let network = self.layout.network;
        let per_axis = self.per_axis();
        let params = PositionParams {
            canvas_height: network.height as u32,
            canvas_width: network.width as u32,
            per_axis: per_axis as u32,
            _pad: 0,
        };
        Dispatch {
            step: Step::PositionTables,
            label: "position tables".into(),
            kernel: Kernel::Position,
            halves: Halves::NONE,
            binding: Binding::Plan(GroupId::Position),
            params_offset: self.params.push(&params),
            workgroups: position::workgroups((network.height + network.width) * per_axis),
            macs: 0,
        }
    }

    /// Means of the valid pixels, the packed canvas and, in half mode, its 2×2 means.
    pub fn frame_inputs(&mut self, depth_kind: DepthKind) -> Option<ResampleSlot> {
        let (frame, canvas) = (self.layout.frame, self.layout.canvas);
        let depth_is_inverse = (depth_kind == DepthKind::InverseDepth) as u32;
        let partial_count = self.layout.partial_count as u32;
        let reduce = self.params.push(&ReduceParams {
            pixel_count: frame.pixels() as u32,
            depth_is_inverse,
            pixels_per_workgroup: PIXELS_PER_WORKGROUP,
            partial_count,
            width: frame.width as u32,
            _pad: [0; 3],
        });
        let input = |kernel, binding, params_offset, workgroups| Work {
            kernel,
            halves: Halves::NONE,
            binding,
            params_offset,
            workgroups,
            macs: 0,
        };
        let partial_sums = input(
            Kernel::ReducePartialBuffers,
            Binding::InputReduce,
            reduce,
            [partial_count, 1, 1],
        );
        self.push(
            Step::PartialSums,
            "valid-pixel partial sums".into(),
            partial_sums,
        );
        let means = input(
            Kernel::ReduceFinishBuffers,
            Binding::InputReduce,
            reduce,
            [1, 1, 1],
        );
        self.push(Step::Means, "valid-pixel means".into(), means);
        if self.weights.config.depth_alignment == DepthAlignment::RobustAffine {
            for pass in 0..ALIGN_PASSES {
                let moments = input(
                    Kernel::AlignPartialBuffers,
                    Binding::InputReduce,
                    reduce,
                    [partial_count, 1, 1],
                );
                let step = Step::AlignMoments(pass);
                self.push(step, step.name(), moments);
                let fit = input(
                    Kernel::AlignFinishBuffers,
                    Binding::InputReduce,
                    reduce,
                    [1, 1, 1],
                );
                let step = Step::AlignFit(pass);
                self.push(step, step.name(), fit);
            }
        }
        let config = &self.weights.config;
        let [r, g, b] = config.image_mean;
        let [r_std, g_std, b_std] = config.image_std;
        let chunks = &self.layout.windows.pack;
        for (chunk, c) in chunks.iter().enumerate() {
            // The window starts at the chunk's first row (pack.wgsl has one `row0`).
            debug_assert_eq!(c.output.start, c.rows.start);
            let pack_params = self.params.push(&PackParams {
                width: frame.width as u32,
                height: frame.height as u32,
                canvas_width: canvas.width as u32,
                row_end: c.rows.end as u32,
                depth_is_inverse,
                row0: c.rows.start as u32,
                _pad: [0; 2],
                mean: [r, g, b, 0.0],
                std_dev: [r_std, g_std, b_std, 1.0],
            });
            let workgroups = pack::workgroups(canvas.width, c.rows.len());
            let pack = input(
                Kernel::PackBuffers,
                Binding::InputPack(chunk),
                pack_params,
                workgroups,
            );
            let label = chunk_label("normalise and pad", &c.rows, chunks.len());
            self.push(Step::Pack, label, pack);
        }
        self.layout.half_resolution.then(|| self.downsample())
    }

    fn downsample(&mut self) -> ResampleSlot {
        let (frame, canvas, network) = (self.layout.frame, self.layout.canvas, self.layout.network);
        let slot = ResampleSlot(self.params.push(&ResampleParams {
            width: frame.width as u32,
            height: frame.height as u32,
            canvas_width: canvas.width as u32,
            half_width: (canvas.width / 2) as u32,
            half_height: (canvas.height / 2) as u32,
            half_canvas_width: network.width as u32,
            half_canvas_height: network.height as u32,
            _pad: 0,
        }));
        let work = Work {
            kernel: Kernel::DownsampleFrame,
            halves: Halves::NONE,
            binding: Binding::Plan(GroupId::Downsample),
            params_offset: slot.0,
            workgroups: resample::downsample_workgroups(network.width, network.height),
            macs: 0,
        };
        self.push(
            Step::Downsample,
            "downsample to half resolution".into(),
            work,
        );
        slot
    }

    /// The OPM, band by band; layer `l` computes its band widened by the halo still ahead.
    pub fn opm(&mut self) {
        for band in 0..self.layout.band_count {
            for layer in 0..self.opm.len() {
                let input_rows = match layer {
                    // Block 0 reads (and the head writes) the band's window of the frame.
                    0 => self.layout.windows.opm[band].clone(),
                    _ => self.layout.layer_rows(band, layer - 1),
                };
                let rows = self.layout.layer_rows(band, layer);
                let layer_rows = LayerRows {
                    band,
                    layer,
                    input: input_rows,
                    output: rows,
                };
                match self.opm[layer].kernel.passes {
                    Passes::Winograd {
                        input,
                        gemm,
                        output,
                    } => self.opm_winograd(&layer_rows, [input, gemm, output]),
                    Passes::Single { kernel, grid } => self.opm_conv(&layer_rows, kernel, grid),
                }
            }
        }
    }

    /// One OPM layer of one band on a single-pass kernel.
    fn opm_conv(&mut self, rows: &LayerRows, kernel: Kernel, grid: Grid) {
        let network = self.layout.network;
        let layer = &self.opm[rows.layer];
        let slot = &self.weights.opm[rows.layer];
        let id = layer.spec.id;
        let per_axis = self.per_axis();
        let params = ConvParams {
            in_width: network.width as u32,
            in_height: network.height as u32,
            in_row0: rows.input.start as u32,
            cin_groups: slot.cin_groups,
            out_width: network.width as u32,
            out_rows: rows.output.len() as u32,
            out_row0: rows.output.start as u32,
            cout_groups: slot.cout_groups,
            out_buf_row0: match id {
                LayerId::OpmHead => self.layout.windows.opm[rows.band].start as u32,
                _ => rows.output.start as u32,
            },
            stride: 1,
            leaky: layer.spec.leaky_relu as u32,
            weight_offset: slot.weight_offset(layer.kernel.weights),
            bias_offset: slot.bias_offset,
            pos_per_axis: per_axis as u32,
            pos_cols_offset: (network.height * per_axis) as u32,
            skip: 0,
        };
        let group = match id {
            LayerId::OpmBlock(0) => GroupId::OpmInput(rows.band),
            LayerId::OpmHead => GroupId::OpmHead(rows.band),
            _ => GroupId::OpmFrom(Band::read_by(rows.layer)),
        };
        let out_rows = rows.output.len();
        let work = Work {
            kernel,
            halves: layer.kernel.halves,
            binding: Binding::Plan(group),
            params_offset: self.params.push(&params),
            workgroups: grid.workgroups(
                network.width,
                rows.output.start,
                out_rows,
                slot.cout_groups,
            ),
            macs: macs_per_pixel(slot, 9) * (out_rows * network.width) as u64,
        };
        let step = Step::Layer(id);
        self.push(step, format!("{} band {}", step.name(), rows.band), work);
    }

    /// One OPM layer of one band as Winograd: per chunk of tile rows, the input transform, the
    /// GEMM and the output transform (`kernels`, in that order).
    fn opm_winograd(&mut self, rows: &LayerRows, kernels: [Kernel; 3]) {
        let network = self.layout.network;
        let layer = &self.opm[rows.layer];
        let slot = self.weights.opm[rows.layer].clone();
        let weight_offset = slot.weight_offset(layer.kernel.weights);
        let step = Step::Layer(layer.spec.id);
        let tiles_x = self.layout.winograd.tiles_x;
        let source = Band::read_by(rows.layer);
        let target = match source {
            Band::A => Band::B,
            Band::B => Band::A,
        };
        for chunk in self.layout.winograd_chunks(rows.layer, rows.output.clone()) {
            let tile_count = tiles_x * chunk.len().div_ceil(WINOGRAD_TILE);
            let padded = tile_count.next_multiple_of(winograd::GEMM_TILES);
            let params = WinogradParams {
                in_width: network.width as u32,
                in_height: network.height as u32,
                in_row0: rows.input.start as u32,
                cin_groups: slot.cin_groups,
                out_width: network.width as u32,
                out_rows: chunk.len() as u32,
                out_row0: chunk.start as u32,
                cout_groups: slot.cout_groups,
                out_buf_row0: rows.output.start as u32,
                leaky: 1,
                weight_offset,
                bias_offset: slot.bias_offset,
                tiles_x: tiles_x as u32,
                tiles_padded: padded as u32,
                in_row_end: rows.input.end as u32,
                tile_count: tile_count as u32,
            };
            let params_offset = self.params.push(&params);
            let label = format!(
                "{} band {} rows {}..{}",
                step.name(),
                rows.band,
                chunk.start,
                chunk.end
            );
            let grids = winograd::workgroups(tile_count, slot.cin_groups, slot.cout_groups);
            let groups = [
                GroupId::WinogradInput(source),
                GroupId::WinogradGemm,
                GroupId::WinogradOutput(target),
            ];
            // The GEMM counts the direct convolution's MACs (what the layer computes).
            let macs = [
                0,
                macs_per_pixel(&slot, 9) * (chunk.len() * network.width) as u64,
                0,
            ];
            let passes = ["input transform", "gemm", "output transform"];
            let halves = layer.kernel.pass_halves();
            for p in 0..3 {
                let work = Work {
                    kernel: kernels[p],
                    halves: halves[p],
                    binding: Binding::Plan(groups[p]),
                    params_offset,
                    workgroups: grids[p],
                    macs: macs[p],
                };
                self.push(step, format!("{label} {}", passes[p]), work);
            }
        }
    }

    /// The DRM on the whole network canvas: conv1 (stride 2) … conv4 at half and quarter
    /// resolution, two 4×4 deconvolutions back up (the first adds the skip tensor), the head;
    /// each layer one dispatch per row chunk of its output (windows.rs). Sizes, strides,
    /// activations and the skip come from the layer specs (`model::drm_layers`).
    pub fn drm(&mut self) {
        let network = self.layout.network;
        for (layer, chosen) in self.drm.iter().enumerate() {
            let spec = &chosen.spec;
            let Passes::Single { kernel, grid } = chosen.kernel.passes else {
                unreachable!("the DRM's layers are single-pass")
            };
            let slot = &self.weights.drm[layer];
            let size = |divisor: usize| (network.width / divisor, network.height / divisor);
            let (input, output) = (size(spec.input_divisor), size(spec.output_divisor));
            let taps = match spec.kind {
                LayerKind::Conv3x3 { .. } => 9,
                LayerKind::Deconv4x4 => 4,
            };
            let chunks = &self.layout.windows.drm[layer];
            for (chunk, c) in chunks.iter().enumerate() {
                let params = ConvParams {
                    in_width: input.0 as u32,
                    in_height: input.1 as u32,
                    in_row0: c.input.start as u32,
                    cin_groups: slot.cin_groups,
                    out_width: output.0 as u32,
                    out_rows: c.rows.len() as u32,
                    out_row0: c.rows.start as u32,
                    cout_groups: slot.cout_groups,
                    out_buf_row0: c.output.start as u32,
                    stride: spec.stride() as u32,
                    // conv5's LeakyReLU comes after its skip-add, in the same kernel.
                    leaky: (spec.leaky_relu || spec.skip.is_some()) as u32,
                    weight_offset: slot.weight_offset(chosen.kernel.weights),
                    bias_offset: slot.bias_offset,
                    skip: spec.skip.is_some() as u32,
                    ..Default::default()
                };
                let (width, rows) = (output.0, c.rows.len());
                let work = Work {
                    kernel,
                    halves: chosen.kernel.halves,
                    binding: Binding::Plan(GroupId::Drm(layer, chunk)),
                    params_offset: self.params.push(&params),
                    workgroups: grid.workgroups(width, c.rows.start, rows, slot.cout_groups),
                    macs: macs_per_pixel(slot, taps) * (width * rows) as u64,
                };
                let step = Step::Layer(spec.id);
                let label = chunk_label(&step.name(), &c.rows, chunks.len());
                self.dispatches.push(work.into_dispatch(step, label));
            }
        }
    }

    /// §4.4's fill fit, for checkpoints that align the fill: per pass, the moments of every
    /// fusion chunk, then one solve (in half mode over the upsampled M, K and B).
    pub fn fill_alignment(&mut self, half_resolution: bool) {
        if self.weights.config.fill_alignment != FillAlignment::TrustedDense {
            return;
        }
        let (frame, canvas, network) = (self.layout.frame, self.layout.canvas, self.layout.network);
        let (half, moments, finish) = match half_resolution {
            true => (
                [canvas.width / 2, canvas.height / 2, network.width].map(|v| v as u32),
                Kernel::FillPartialsUpsampled,
                Kernel::FillFinishUpsampled,
            ),
            false => ([0; 3], Kernel::FillPartials, Kernel::FillFinish),
        };
        let counts = &self.layout.fill_partials;
        let total: usize = counts.iter().sum();
        let mut chunk_params = Vec::with_capacity(counts.len());
        let mut offset = 0;
        for (c, &count) in self.layout.windows.fuse.iter().zip(counts) {
            let params = self.params.push(&FillFitParams {
                width: frame.width as u32,
                rows: c.rows.len() as u32,
                canvas_width: canvas.width as u32,
                pixels_per_workgroup: PIXELS_PER_WORKGROUP,
                partial_offset: offset as u32,
                partial_count: total as u32,
                pixel_count: frame.pixels() as u32,
                half_width: half[0],
                half_height: half[1],
                half_canvas_width: half[2],
                _pad: [0; 2],
            });
            chunk_params.push((params, count, c.rows.clone()));
            offset += count;
        }
        let work = |kernel, chunk, params_offset, workgroups| Work {
            kernel,
            halves: Halves::NONE,
            binding: Binding::Plan(GroupId::FillFit(chunk)),
            params_offset,
            workgroups,
            macs: 0,
        };
        for pass in 0..ALIGN_PASSES {
            let step = Step::FillMoments(pass);
            for (chunk, (params, count, rows)) in chunk_params.iter().enumerate() {
                let label = chunk_label(&step.name(), rows, chunk_params.len());
                let dispatch = work(moments, chunk, *params, [*count as u32, 1, 1]);
                self.push(step, label, dispatch);
            }
            let step = Step::FillFit(pass);
            let solve = work(finish, 0, chunk_params[0].0, [1, 1, 1]);
            self.push(step, step.name(), solve);
        }
    }

    /// Fusion at frame resolution into the output textures; in half mode it upsamples M, K and
    /// B with the downsampling's parameters.
    pub fn fusion(&mut self, resample: Option<ResampleSlot>) {
        let (frame, canvas) = (self.layout.frame, self.layout.canvas);
        let chunks = &self.layout.windows.fuse;
        for (chunk, c) in chunks.iter().enumerate() {
            let (step, kernel, params_offset) = match resample {
                Some(ResampleSlot(offset)) => (Step::FuseUpsampled, Kernel::FuseUpsampled, offset),
                None => {
                    // The packed frame's and K/B's windows start at the chunk's first row.
                    debug_assert_eq!(
                        (c.input.start, c.output.start),
                        (c.rows.start, c.rows.start)
                    );
                    let params = FuseParams {
                        width: frame.width as u32,
                        row_end: c.rows.end as u32,
                        canvas_width: canvas.width as u32,
                        row0: c.rows.start as u32,
                    };
                    (Step::Fuse, Kernel::Fuse, self.params.push(&params))
                }
            };
            let work = Work {
                kernel,
                halves: Halves::NONE,
                binding: Binding::Plan(GroupId::Fuse(chunk)),
                params_offset,
                workgroups: fuse::workgroups(frame.width, c.rows.len()),
                macs: 0,
            };
            self.push(step, chunk_label(&step.name(), &c.rows, chunks.len()), work);
        }
    }
}

/// A dispatch's label: the step's name, and its rows where the step runs in several chunks.
fn chunk_label(name: &str, rows: &Range<usize>, chunks: usize) -> String {
    match chunks {
        1 => name.into(),
        _ => format!("{name} rows {}..{}", rows.start, rows.end),
    }
}

/// The rows one OPM layer reads and writes in one band.
struct LayerRows {
    band: usize,
    layer: usize,
    /// Canvas rows the input buffer holds (what the previous layer computed).
    input: Range<usize>,
    /// Canvas rows this layer computes.
    output: Range<usize>,
}

/// A dispatch without its id and label.
struct Work {
    kernel: Kernel,
    halves: Halves,
    binding: Binding,
    params_offset: u32,
    workgroups: [u32; 3],
    macs: u64,
}

impl Work {
    fn into_dispatch(self, step: Step, label: String) -> Dispatch {
        Dispatch {
            step,
            label,
            kernel: self.kernel,
            halves: self.halves,
            binding: self.binding,
            params_offset: self.params_offset,
            workgroups: self.workgroups,
            macs: self.macs,
        }
    }
}

/// A layer of the network and how it runs in this plan.
pub(super) struct ChosenLayer {
    /// The layer (`model::opm_layers`, `model::drm_layers`).
    pub spec: LayerSpec,
    /// Its kernel ([`selection::network_kernels`]).
    pub kernel: LayerKernel,
}

impl ChosenLayer {
    /// The layers of `specs` with the kernels `caps` chooses for them.
    pub fn network(specs: Vec<LayerSpec>, caps: Capabilities) -> Vec<Self> {
        let kernels = selection::network_kernels(&specs, caps);
        specs
            .into_iter()
            .zip(kernels)
            .map(|(spec, kernel)| Self { spec, kernel })
            .collect()
    }
}
