//! The per-resolution plan: every buffer, bind group and dispatch of a frame, built once.
//!
//! Creating buffers and bind groups is expensive, so a frame of a known size only uploads its
//! inputs and replays `dispatches`. The OPM runs in row bands sized from the device's binding
//! limit (docs in ARCHITECTURE.md "Bands"); the small DRM runs on the whole canvas.

use bytemuck::Pod;

use super::gpu_frame::{GpuFrame, GpuMap, RefinedTextures};
use super::kernels::{Kernel, Kernels, PARAMS_BINDING_SIZE};
use super::packing::WINOGRAD_OUT_CHANNELS;
use super::params::{
    ConvParams, FuseParams, PackParams, PositionParams, ReduceParams, ResampleParams,
    WinogradParams,
};
use super::resources::Resources;
use super::weights::{DeviceWeights, LayerSlot};
use crate::frame::DepthKind;
use crate::model::canvas_size;
use crate::{Error, Result};

/// Pixels one workgroup of the mean reduction sums (256 invocations × 16).
const PIXELS_PER_REDUCE_WORKGROUP: u32 = 4096;
/// Output pixels per side of a Winograd tile (F(4×4, 3×3)).
const WINOGRAD_TILE: usize = 4;
/// Tiles one workgroup of `winograd_gemm32` computes (64 invocations × 4).
const WINOGRAD_GEMM_TILES: usize = 256;
/// Upper bound on each of the Winograd scratch buffers V and M (the binding limit applies too):
/// small enough to stay cheap next to the bands, large enough that a chunk fills the device.
pub const WINOGRAD_SCRATCH_BYTES: u64 = 32 << 20;
/// Bytes per vec4 channel group of one pixel.
const GROUP_BYTES: u64 = 16;
/// Input sets (left view, disparity, depth) whose bind groups stay cached; hosts that rotate a
/// few frame textures then never create bind groups per frame.
const INPUT_CACHE: usize = 4;

/// How a frame is split and how big the plan may grow.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BandOptions {
    /// Upper bound on output rows per OPM band (tests force small bands with it).
    pub max_band_rows: Option<usize>,
    /// Upper bound on one band buffer in bytes; the device's binding limit applies regardless.
    pub max_band_bytes: Option<u64>,
    /// Upper bound on the tile rows (4 output rows each) of one Winograd chunk (tests force
    /// several chunks per band with it).
    pub max_winograd_tile_rows: Option<usize>,
}

/// How the OPM's wide 3×3 convolutions are computed (the small DRM layers always run direct).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum ConvAlgorithm {
    /// The fastest variant the device supports: [`ConvAlgorithm::Winograd`] where the device
    /// has subgroups of at least 8 lanes (measured fastest on lavapipe, docs/PERFORMANCE.md),
    /// else [`ConvAlgorithm::Direct`].
    #[default]
    Auto,
    /// conv3x3.wgsl: 4 pixels × 4 output channels per invocation; the reference variant.
    Direct,
    /// conv3x3_tiled.wgsl: 2×2 pixels × 16 (or 8) output channels per invocation, weights
    /// shared through subgroup broadcasts. Needs `Features::SUBGROUP` with subgroups of ≥ 8
    /// lanes.
    Tiled,
    /// conv3x3_winograd.wgsl for the OPM's stride-1 layers whose channels allow it (blocks 1–4:
    /// `cout` a multiple of 32), Winograd F(4×4, 3×3) in three passes; the other layers run
    /// [`ConvAlgorithm::Tiled`]. A quarter of the multiplies; same device needs as `Tiled`.
    Winograd,
}

impl std::str::FromStr for ConvAlgorithm {
    type Err = Error;

    /// `auto`, `direct`, `tiled` or `winograd` (the command line's spelling).
    fn from_str(text: &str) -> Result<Self> {
        match text.trim().to_ascii_lowercase().as_str() {
            "auto" => Ok(Self::Auto),
            "direct" => Ok(Self::Direct),
            "tiled" => Ok(Self::Tiled),
            "winograd" => Ok(Self::Winograd),
            other => Err(Error::InvalidInput(format!(
                "convolution variant {other:?}: expected auto, direct, tiled or winograd"
            ))),
        }
    }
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
}

/// One recorded dispatch.
#[derive(Clone, Debug)]
pub struct Dispatch {
    /// What it computes, e.g. `opm.blocks.2 band 1`.
    pub label: String,
    /// The pipeline.
    pub kernel: Kernel,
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
    Plan(usize),
    /// The reduction's bind group for the frame's input resources.
    InputReduce,
    /// The packing kernel's bind group for the frame's input resources.
    InputPack,
}

/// Identity of a frame's input resources (cheap handle clones, compared by id).
#[derive(Clone, PartialEq, Eq)]
enum MapKey {
    Texture(wgpu::TextureView),
    Buffer(wgpu::Buffer),
}

impl From<GpuMap<'_>> for MapKey {
    fn from(m: GpuMap<'_>) -> Self {
        match m {
            GpuMap::Texture(v) => MapKey::Texture(v.clone()),
            GpuMap::Buffer(b) => MapKey::Buffer(b.clone()),
        }
    }
}

#[derive(Clone, PartialEq, Eq)]
struct InputKey {
    left: wgpu::TextureView,
    disparity: MapKey,
    depth: MapKey,
}

struct InputGroups {
    key: InputKey,
    reduce: wgpu::BindGroup,
    pack: wgpu::BindGroup,
}

/// Everything needed to refine frames of one size.
pub struct Plan {
    /// Frame width.
    pub width: usize,
    /// Frame height.
    pub height: usize,
    /// Canvas width (multiple of 4).
    pub canvas_width: usize,
    /// Canvas height (multiple of 4).
    pub canvas_height: usize,
    /// How the monocular map is read.
    pub depth_kind: DepthKind,
    /// OPM output rows per band.
    pub band_rows: usize,
    /// Number of OPM bands.
    pub band_count: usize,
    /// The convolution variant the OPM runs (never `Auto`).
    pub conv_algorithm: ConvAlgorithm,
    /// Whether the network runs at half resolution.
    pub half_resolution: bool,
    /// The canvas the network runs on: `(width, height)`, the half canvas in half mode.
    pub network_canvas: (usize, usize),
    /// Bytes of all device buffers this plan owns.
    pub device_bytes: u64,
    /// Where each frame's results land.
    pub outputs: RefinedTextures,
    /// The replayed work of one frame.
    pub dispatches: Vec<Dispatch>,
    bind_groups: Vec<wgpu::BindGroup>,
    params: wgpu::Buffer,
    stats: wgpu::Buffer,
    partials: wgpu::Buffer,
    frame: wgpu::Buffer,
    inputs: Vec<InputGroups>,
    // Kept alive for the bind groups; never touched after planning.
    _owned: Vec<wgpu::Buffer>,
}

struct Builder<'a> {
    res: &'a Resources,
    align: u64,
    params: Vec<u8>,
    bytes: u64,
    max_binding: u64,
    owned: Vec<wgpu::Buffer>,
}

impl Builder<'_> {
    fn buffer(
        &mut self,
        label: &str,
        size: u64,
        usage: wgpu::BufferUsages,
    ) -> Result<wgpu::Buffer> {
        let size = size.max(16).next_multiple_of(16);
        if usage.contains(wgpu::BufferUsages::STORAGE) && size > self.max_binding {
            return Err(Error::DeviceLimit(format!(
                "frame too large for this adapter: `{label}` needs a {size}-byte storage binding, the adapter allows {}",
                self.max_binding
            )));
        }
        self.bytes += size;
        Ok(self.res.buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size,
            usage,
            mapped_at_creation: false,
        }))
    }

    fn storage(&mut self, label: &str, size: u64) -> Result<wgpu::Buffer> {
        self.buffer(label, size, wgpu::BufferUsages::STORAGE)
    }

    /// Appends parameters in their own aligned slot and returns its dynamic offset.
    fn slot<T: Pod>(&mut self, value: &T) -> u32 {
        let offset = self.params.len();
        self.params.extend_from_slice(bytemuck::bytes_of(value));
        let end = (offset as u64 + PARAMS_BINDING_SIZE).next_multiple_of(self.align);
        self.params.resize(end as usize, 0);
        offset as u32
    }
}

fn params_entry(params: &wgpu::Buffer) -> wgpu::BindGroupEntry<'_> {
    wgpu::BindGroupEntry {
        binding: 0,
        resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
            buffer: params,
            offset: 0,
            size: wgpu::BufferSize::new(PARAMS_BINDING_SIZE),
        }),
    }
}

/// A bind group of the params uniform followed by buffers at bindings 1, 2, ….
fn bind_group(
    res: &Resources,
    label: &str,
    layout: &wgpu::BindGroupLayout,
    params: &wgpu::Buffer,
    buffers: &[&wgpu::Buffer],
) -> wgpu::BindGroup {
    let mut entries = vec![params_entry(params)];
    entries.extend(
        buffers
            .iter()
            .enumerate()
            .map(|(i, b)| wgpu::BindGroupEntry {
                binding: i as u32 + 1,
                resource: b.as_entire_binding(),
            }),
    );
    res.bind_group(&wgpu::BindGroupDescriptor {
        label: Some(label),
        layout,
        entries: &entries,
    })
}

fn map_resource(map: &MapKey) -> wgpu::BindingResource<'_> {
    match map {
        MapKey::Texture(v) => wgpu::BindingResource::TextureView(v),
        MapKey::Buffer(b) => b.as_entire_binding(),
    }
}

fn output_texture(res: &Resources, label: &str, width: usize, height: usize) -> wgpu::Texture {
    res.texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width: width as u32,
            height: height as u32,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::R32Float,
        usage: wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::STORAGE_BINDING
            | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    })
}

fn div_ceil_u32(a: usize, b: usize) -> u32 {
    a.div_ceil(b) as u32
}

/// Workgroups of a conv3x3 dispatch: 4 px × 4 channels per invocation, 8×8 invocations.
fn conv_workgroups(out_width: usize, rows: usize, cout_groups: u32) -> [u32; 3] {
    [
        div_ceil_u32(out_width.div_ceil(4), 8),
        div_ceil_u32(rows, 8),
        cout_groups,
    ]
}

/// One DRM layer: name, kernel, bind group, parameters, output size.
type DrmStep<'a> = (&'a str, Kernel, usize, ConvParams, (usize, usize));

/// Workgroups of a conv3x3_tiled dispatch: 2×2 px × 8 channels per invocation, 8×8 invocations.
fn tiled_workgroups(out_width: usize, rows: usize, cout_groups: u32) -> [u32; 3] {
    [
        div_ceil_u32(out_width.div_ceil(2), 8),
        div_ceil_u32(rows.div_ceil(2), 8),
        cout_groups / 2,
    ]
}

/// A ConvParams for a whole-tensor (unbanded) layer.
fn whole(
    slot: &LayerSlot,
    in_wh: (usize, usize),
    out_wh: (usize, usize),
    stride: u32,
    leaky: bool,
) -> ConvParams {
    ConvParams {
        in_width: in_wh.0 as u32,
        in_height: in_wh.1 as u32,
        cin_groups: slot.cin_groups,
        out_width: out_wh.0 as u32,
        out_rows: out_wh.1 as u32,
        cout_groups: slot.cout_groups,
        stride,
        leaky: leaky as u32,
        weight_offset: slot.weight_offset,
        bias_offset: slot.bias_offset,
        ..Default::default()
    }
}

impl Plan {
    /// Builds the plan for `width×height` frames and computes the position tables once.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        res: &Resources,
        queue: &wgpu::Queue,
        kernels: &Kernels,
        weights: &DeviceWeights,
        width: usize,
        height: usize,
        depth_kind: DepthKind,
        plan_options: PlanOptions,
    ) -> Result<Self> {
        let options = plan_options.bands;
        let half_resolution = plan_options.half_resolution;
        let conv_algorithm = match plan_options.conv {
            ConvAlgorithm::Auto if kernels.has_tiled() => ConvAlgorithm::Winograd,
            ConvAlgorithm::Auto => ConvAlgorithm::Direct,
            ConvAlgorithm::Tiled | ConvAlgorithm::Winograd if !kernels.has_tiled() => {
                return Err(Error::DeviceLimit(format!(
                    "ConvAlgorithm::{:?} needs a device with Features::SUBGROUP and subgroups of at least 8 lanes",
                    plan_options.conv
                )))
            }
            other => other,
        };
        let limits = res.device().limits();
        let (hp, wp) = canvas_size(height, width);
        let px = (width * height) as u64;
        let canvas_px = (hp * wp) as u64;
        // The network's canvas: the full one, or in half mode the canvas of the 2×2-averaged
        // full canvas (Hp/2 × Wp/2, padded to multiples of 4).
        let (nh, nw) = if half_resolution {
            canvas_size(hp / 2, wp / 2)
        } else {
            (hp, wp)
        };
        let net_px = (nh * nw) as u64;
        let max_binding = limits
            .max_storage_buffer_binding_size
            .min(limits.max_buffer_size);
        let mut b = Builder {
            res,
            align: limits.min_uniform_buffer_offset_alignment.max(1) as u64,
            params: Vec::new(),
            bytes: 0,
            max_binding,
            owned: Vec::new(),
        };
        let too_large =
            |what: String| Error::DeviceLimit(format!("frame {width}×{height} too large: {what}"));
        let max_wg = limits.max_compute_workgroups_per_dimension as usize;

        // Bands: the widest OPM activation decides how many rows fit one binding.
        let opm_layers = weights.opm.len();
        let halo = opm_layers - 1;
        let widest = weights
            .opm
            .iter()
            .map(|s| s.cout_groups as u64)
            .max()
            .unwrap_or(1);
        let row_bytes = nw as u64 * widest * GROUP_BYTES;
        let band_limit = max_binding.min(options.max_band_bytes.unwrap_or(u64::MAX));
        let fit_rows = (band_limit / row_bytes) as usize;
        let mut band_rows = if fit_rows >= nh {
            nh
        } else {
            fit_rows.saturating_sub(2 * halo)
        };
        if let Some(cap) = options.max_band_rows {
            band_rows = band_rows.min(cap.max(1));
        }
        if band_rows == 0 {
            return Err(too_large(format!(
                "one OPM row band needs {} bytes, the limit is {band_limit}",
                row_bytes * (2 * halo as u64 + 1)
            )));
        }
        let band_count = nh.div_ceil(band_rows);
        let band_buffer_rows = (band_rows + 2 * halo).min(nh) as u64;
        let partial_count = px.div_ceil(PIXELS_PER_REDUCE_WORKGROUP as u64) as usize;
        if partial_count > max_wg || hp.div_ceil(8) > max_wg {
            return Err(too_large(
                "exceeds the workgroups-per-dimension limit".into(),
            ));
        }

        use wgpu::BufferUsages as U;
        let max_texture = limits.max_texture_dimension_2d as usize;
        if width > max_texture || height > max_texture {
            return Err(too_large(format!(
                "textures are limited to {max_texture} pixels per side"
            )));
        }
        let partials = b.storage("dgor.reduce.partials", partial_count as u64 * 16)?;
        let stats = b.storage("dgor.reduce.stats", 16)?;
        let frame = b.storage("dgor.frame.packed", canvas_px * 2 * GROUP_BYTES)?;
        let n = weights.config.position_channels_per_axis;
        let position = b.storage("dgor.position.tables", ((nh + nw) * n.max(1) * 4) as u64)?;
        let net_frame = if half_resolution {
            Some(b.storage("dgor.frame.half", net_px * 2 * GROUP_BYTES)?)
        } else {
            None
        };
        let nf = net_frame.as_ref().unwrap_or(&frame);
        let band_a = b.storage("dgor.opm.band_a", band_buffer_rows * row_bytes)?;
        let band_b = b.storage("dgor.opm.band_b", band_buffer_rows * row_bytes)?;
        // Winograd scratch: V and M of one chunk of tile rows, shared by every layer. Which
        // layers can run as Winograd is decided where their weights are packed (gpu/weights.rs).
        let winograd_offset = |slot: &LayerSlot| {
            slot.winograd_weight_offset
                .filter(|_| conv_algorithm == ConvAlgorithm::Winograd)
        };
        let tiles_x = nw.div_ceil(WINOGRAD_TILE);
        let winograd_scratch = max_binding.min(WINOGRAD_SCRATCH_BYTES);
        // Tile rows per chunk of each layer, and the scratch both passes need.
        let mut chunk_tile_rows = vec![0usize; opm_layers];
        let (mut v_bytes, mut m_bytes) = (0u64, 0u64);
        for (li, slot) in weights.opm.iter().enumerate() {
            if winograd_offset(slot).is_none() {
                continue;
            }
            let per_tile = 36 * GROUP_BYTES * slot.cin_groups.max(slot.cout_groups) as u64;
            let fit =
                (winograd_scratch / per_tile) as usize / WINOGRAD_GEMM_TILES * WINOGRAD_GEMM_TILES;
            let rows = (fit / tiles_x)
                .min(band_buffer_rows as usize / WINOGRAD_TILE + 1)
                .min(options.max_winograd_tile_rows.unwrap_or(usize::MAX).max(1));
            if rows == 0 {
                return Err(too_large(format!(
                    "one Winograd tile row needs {} bytes of scratch, the limit is {winograd_scratch}",
                    per_tile * tiles_x as u64
                )));
            }
            chunk_tile_rows[li] = rows;
            let padded = (rows * tiles_x).next_multiple_of(WINOGRAD_GEMM_TILES) as u64;
            v_bytes = v_bytes.max(36 * GROUP_BYTES * slot.cin_groups as u64 * padded);
            m_bytes = m_bytes.max(36 * GROUP_BYTES * slot.cout_groups as u64 * padded);
        }
        let winograd_v = b.storage("dgor.opm.winograd_v", v_bytes)?;
        let winograd_m = b.storage("dgor.opm.winograd_m", m_bytes)?;
        let (h2, w2, h4, w4) = (nh / 2, nw / 2, nh / 4, nw / 4);
        let drm = &weights.drm;
        let half = |g: u32| (h2 * w2) as u64 * g as u64 * GROUP_BYTES;
        let conv1 = b.storage("dgor.drm.conv1", half(drm[0].cout_groups))?;
        let pre = b.storage("dgor.drm.pre", half(drm[1].cout_groups))?;
        let quarter = |g: u32| (h4 * w4) as u64 * g as u64 * GROUP_BYTES;
        let conv3 = b.storage("dgor.drm.conv3", quarter(drm[2].cout_groups))?;
        let low = b.storage("dgor.drm.low", quarter(drm[3].cout_groups))?;
        let post = b.storage("dgor.drm.post", half(drm[4].cout_groups))?;
        let up = b.storage(
            "dgor.drm.up",
            net_px * drm[5].cout_groups as u64 * GROUP_BYTES,
        )?;
        let scale_shift = b.storage("dgor.drm.scale_shift", net_px * GROUP_BYTES)?;
        let out_disparity = output_texture(res, "dgor.output.refined_disparity", width, height);
        let out_occlusion = output_texture(res, "dgor.output.occlusion", width, height);
        let out_inverse = output_texture(res, "dgor.output.refined_inverse_depth", width, height);
        b.bytes += 3 * px * 4;
        let view = |t: &wgpu::Texture| t.create_view(&wgpu::TextureViewDescriptor::default());
        let outputs = RefinedTextures {
            views: [
                view(&out_disparity),
                view(&out_occlusion),
                view(&out_inverse),
            ],
            refined_disparity: out_disparity,
            occlusion: out_occlusion,
            refined_inverse_depth: out_inverse,
        };

        let depth_is_inverse = (depth_kind == DepthKind::InverseDepth) as u32;
        let mut dispatches = Vec::new();
        let mut groups: Vec<(String, &wgpu::BindGroupLayout, Vec<&wgpu::Buffer>)> = Vec::new();
        macro_rules! add_group {
            ($label:expr, $layout:expr, $buffers:expr) => {{
                groups.push(($label.to_string(), $layout, $buffers));
                groups.len() - 1
            }};
        }
        let l = &kernels.layouts;
        let g_position = add_group!("dgor.bg.position", &l.position, vec![&position]);
        let w = &weights.buffer;
        let g_opm0 = add_group!(
            "dgor.bg.opm.input",
            &l.layer,
            vec![w, nf, &band_a, &position]
        );
        let g_ab = add_group!(
            "dgor.bg.opm.a_to_b",
            &l.layer,
            vec![w, &band_a, &band_b, &position]
        );
        let g_ba = add_group!(
            "dgor.bg.opm.b_to_a",
            &l.layer,
            vec![w, &band_b, &band_a, &position]
        );
        let g_win_in_a = add_group!(
            "dgor.bg.opm.winograd_input_a",
            &l.layer,
            vec![w, &band_a, &winograd_v, &position]
        );
        let g_win_in_b = add_group!(
            "dgor.bg.opm.winograd_input_b",
            &l.layer,
            vec![w, &band_b, &winograd_v, &position]
        );
        let g_win_gemm = add_group!(
            "dgor.bg.opm.winograd_gemm",
            &l.layer,
            vec![w, &winograd_v, &winograd_m, &position]
        );
        let g_win_out_a = add_group!(
            "dgor.bg.opm.winograd_output_a",
            &l.layer,
            vec![w, &winograd_m, &band_a, &position]
        );
        let g_win_out_b = add_group!(
            "dgor.bg.opm.winograd_output_b",
            &l.layer,
            vec![w, &winograd_m, &band_b, &position]
        );
        let last_band = if halo % 2 == 1 { &band_a } else { &band_b };
        let g_head = add_group!(
            "dgor.bg.opm.head",
            &l.layer,
            vec![w, last_band, nf, &position]
        );
        let g_conv1 = add_group!(
            "dgor.bg.drm.conv1",
            &l.layer,
            vec![w, nf, &conv1, &position]
        );
        let g_conv2 = add_group!(
            "dgor.bg.drm.conv2",
            &l.layer,
            vec![w, &conv1, &pre, &position]
        );
        let g_conv3 = add_group!(
            "dgor.bg.drm.conv3",
            &l.layer,
            vec![w, &pre, &conv3, &position]
        );
        let g_conv4 = add_group!(
            "dgor.bg.drm.conv4",
            &l.layer,
            vec![w, &conv3, &low, &position]
        );
        let g_conv5 = add_group!("dgor.bg.drm.conv5", &l.layer, vec![w, &low, &post, &pre]);
        // conv6 has no skip; `pre` only fills the binding.
        let g_conv6 = add_group!("dgor.bg.drm.conv6", &l.layer, vec![w, &post, &up, &pre]);
        let g_head_drm = add_group!(
            "dgor.bg.drm.head",
            &l.layer,
            vec![w, &up, &scale_shift, &position]
        );

        // One-off: position tables.
        let position_params = PositionParams {
            canvas_height: nh as u32,
            canvas_width: nw as u32,
            per_axis: n as u32,
            _pad: 0,
        };
        let setup = Dispatch {
            label: "position tables".into(),
            kernel: Kernel::Position,
            binding: Binding::Plan(g_position),
            params_offset: b.slot(&position_params),
            workgroups: [div_ceil_u32((nh + nw) * n, 64).max(1), 1, 1],
            macs: 0,
        };

        // Per frame: means, packing.
        let reduce = ReduceParams {
            pixel_count: px as u32,
            depth_is_inverse,
            pixels_per_workgroup: PIXELS_PER_REDUCE_WORKGROUP,
            partial_count: partial_count as u32,
            width: width as u32,
            _pad: [0; 3],
        };
        let reduce_offset = b.slot(&reduce);
        dispatches.push(Dispatch {
            label: "valid-pixel partial sums".into(),
            kernel: Kernel::ReducePartialBuffers,
            binding: Binding::InputReduce,
            params_offset: reduce_offset,
            workgroups: [partial_count as u32, 1, 1],
            macs: 0,
        });
        dispatches.push(Dispatch {
            label: "valid-pixel means".into(),
            kernel: Kernel::ReduceFinishBuffers,
            binding: Binding::InputReduce,
            params_offset: reduce_offset,
            workgroups: [1, 1, 1],
            macs: 0,
        });
        let cfg = &weights.config;
        let pack = PackParams {
            width: width as u32,
            height: height as u32,
            canvas_width: wp as u32,
            canvas_height: hp as u32,
            depth_is_inverse,
            _pad: [0; 3],
            mean: [cfg.image_mean[0], cfg.image_mean[1], cfg.image_mean[2], 0.0],
            std_dev: [cfg.image_std[0], cfg.image_std[1], cfg.image_std[2], 1.0],
        };
        dispatches.push(Dispatch {
            label: "normalise and pad".into(),
            kernel: Kernel::PackBuffers,
            binding: Binding::InputPack,
            params_offset: b.slot(&pack),
            workgroups: [div_ceil_u32(wp, 8), div_ceil_u32(hp, 8), 1],
            macs: 0,
        });
        let resample = ResampleParams {
            width: width as u32,
            height: height as u32,
            canvas_width: wp as u32,
            half_width: (wp / 2) as u32,
            half_height: (hp / 2) as u32,
            half_canvas_width: nw as u32,
            half_canvas_height: nh as u32,
            _pad: 0,
        };
        let resample_offset = b.slot(&resample);
        if half_resolution {
            dispatches.push(Dispatch {
                label: "downsample to half resolution".into(),
                kernel: Kernel::DownsampleFrame,
                binding: Binding::Plan(usize::MAX),
                params_offset: resample_offset,
                workgroups: [div_ceil_u32(nw, 8), div_ceil_u32(nh, 8), 1],
                macs: 0,
            });
        }
        let downsample_dispatch = dispatches.len().checked_sub(1).filter(|_| half_resolution);

        // OPM in bands: layer l computes its band rows widened by the halo still ahead of it.
        let cin_macs =
            |slot: &LayerSlot| slot.cin_groups as u64 * 4 * slot.cout_groups as u64 * 4 * 9;
        for band in 0..band_count {
            let r0 = band * band_rows;
            let r1 = (r0 + band_rows).min(nh);
            let mut in_row0 = 0;
            let mut in_row_end = nh;
            for (li, slot) in weights.opm.iter().enumerate() {
                let ext = halo - li;
                let lo = r0.saturating_sub(ext);
                let hi = (r1 + ext).min(nh);
                let is_head = li == opm_layers - 1;
                if let Some(winograd_weights) = winograd_offset(slot) {
                    let name = format!("opm.blocks.{li}");
                    let (g_in, g_out) = if li % 2 == 1 {
                        (g_win_in_a, g_win_out_b)
                    } else {
                        (g_win_in_b, g_win_out_a)
                    };
                    let rows_per_chunk = chunk_tile_rows[li] * WINOGRAD_TILE;
                    let mut c0 = lo;
                    while c0 < hi {
                        let c1 = (c0 + rows_per_chunk).min(hi);
                        let tile_count = tiles_x * (c1 - c0).div_ceil(WINOGRAD_TILE);
                        let padded = tile_count.next_multiple_of(WINOGRAD_GEMM_TILES);
                        let params = WinogradParams {
                            in_width: nw as u32,
                            in_height: nh as u32,
                            in_row0: in_row0 as u32,
                            cin_groups: slot.cin_groups,
                            out_width: nw as u32,
                            out_rows: (c1 - c0) as u32,
                            out_row0: c0 as u32,
                            cout_groups: slot.cout_groups,
                            out_buf_row0: lo as u32,
                            leaky: 1,
                            weight_offset: winograd_weights,
                            bias_offset: slot.bias_offset,
                            tiles_x: tiles_x as u32,
                            tiles_padded: padded as u32,
                            in_row_end: in_row_end as u32,
                            tile_count: tile_count as u32,
                        };
                        let offset = b.slot(&params);
                        let label = format!("{name} band {band} rows {c0}..{c1}");
                        let blocks = slot.cout_groups * 4 / WINOGRAD_OUT_CHANNELS as u32;
                        dispatches.push(Dispatch {
                            label: format!("{label} input transform"),
                            kernel: Kernel::WinogradInput,
                            binding: Binding::Plan(g_in),
                            params_offset: offset,
                            workgroups: [
                                div_ceil_u32(tile_count * slot.cin_groups as usize, 64),
                                1,
                                1,
                            ],
                            macs: 0,
                        });
                        dispatches.push(Dispatch {
                            label: format!("{label} gemm"),
                            kernel: Kernel::WinogradGemm32,
                            binding: Binding::Plan(g_win_gemm),
                            params_offset: offset,
                            workgroups: [blocks, 36, (padded / WINOGRAD_GEMM_TILES) as u32],
                            // Counted as the direct convolution's (what the layer computes).
                            macs: cin_macs(slot) * ((c1 - c0) * nw) as u64,
                        });
                        dispatches.push(Dispatch {
                            label: format!("{label} output transform"),
                            kernel: Kernel::WinogradOutput,
                            binding: Binding::Plan(g_out),
                            params_offset: offset,
                            workgroups: [
                                div_ceil_u32(tile_count * slot.cout_groups as usize, 64),
                                1,
                                1,
                            ],
                            macs: 0,
                        });
                        c0 = c1;
                    }
                    in_row0 = lo;
                    in_row_end = hi;
                    continue;
                }
                let tiled = match (conv_algorithm, slot.tiled_weight_offset) {
                    // Block 0's position groups must each lie in one table.
                    (ConvAlgorithm::Tiled | ConvAlgorithm::Winograd, Some(offset))
                        if li > 0 || n % 4 == 0 =>
                    {
                        Some(offset)
                    }
                    _ => None,
                };
                let params = ConvParams {
                    in_width: nw as u32,
                    in_height: nh as u32,
                    in_row0: in_row0 as u32,
                    cin_groups: slot.cin_groups,
                    out_width: nw as u32,
                    out_rows: (hi - lo) as u32,
                    out_row0: lo as u32,
                    cout_groups: slot.cout_groups,
                    out_buf_row0: if is_head { 0 } else { lo as u32 },
                    stride: 1,
                    leaky: (!is_head) as u32,
                    weight_offset: tiled.unwrap_or(slot.weight_offset),
                    bias_offset: slot.bias_offset,
                    pos_per_axis: n as u32,
                    pos_cols_offset: (nh * n) as u32,
                    skip: 0,
                };
                // 16 output channels per invocation where they divide the layer.
                let wide = tiled.is_some() && slot.cout_groups % 4 == 0;
                let inner = if wide {
                    Kernel::Conv3x3Tiled16
                } else if tiled.is_some() {
                    Kernel::Conv3x3Tiled
                } else {
                    Kernel::Conv3x3
                };
                let (kernel, group, name) = match li {
                    0 if wide => (
                        Kernel::Conv3x3Tiled16OpmInput,
                        g_opm0,
                        "opm.blocks.0".to_string(),
                    ),
                    0 if tiled.is_some() => (
                        Kernel::Conv3x3TiledOpmInput,
                        g_opm0,
                        "opm.blocks.0".to_string(),
                    ),
                    0 => (Kernel::Conv3x3OpmInput, g_opm0, "opm.blocks.0".to_string()),
                    _ if is_head => (Kernel::Conv3x3MaskHead, g_head, "opm.head".to_string()),
                    _ if li % 2 == 1 => (inner, g_ab, format!("opm.blocks.{li}")),
                    _ => (inner, g_ba, format!("opm.blocks.{li}")),
                };
                let workgroups = if wide {
                    let [x, y, z] = tiled_workgroups(nw, hi - lo, slot.cout_groups);
                    [x, y, z / 2]
                } else if tiled.is_some() {
                    tiled_workgroups(nw, hi - lo, slot.cout_groups)
                } else {
                    conv_workgroups(nw, hi - lo, slot.cout_groups)
                };
                dispatches.push(Dispatch {
                    label: format!("{name} band {band}"),
                    kernel,
                    binding: Binding::Plan(group),
                    params_offset: b.slot(&params),
                    workgroups,
                    macs: cin_macs(slot) * ((hi - lo) * nw) as u64,
                });
                in_row0 = lo;
                in_row_end = hi;
            }
        }

        // DRM on the whole canvas.
        let full = (nw, nh);
        let halfwh = (w2, h2);
        let quarterwh = (w4, h4);
        let drm_steps: [DrmStep<'_>; 7] = [
            (
                "drm.conv1",
                Kernel::Conv3x3,
                g_conv1,
                whole(&drm[0], full, halfwh, 2, true),
                halfwh,
            ),
            (
                "drm.conv2",
                Kernel::Conv3x3,
                g_conv2,
                whole(&drm[1], halfwh, halfwh, 1, true),
                halfwh,
            ),
            (
                "drm.conv3",
                Kernel::Conv3x3,
                g_conv3,
                whole(&drm[2], halfwh, quarterwh, 2, true),
                quarterwh,
            ),
            (
                "drm.conv4",
                Kernel::Conv3x3,
                g_conv4,
                whole(&drm[3], quarterwh, quarterwh, 1, true),
                quarterwh,
            ),
            (
                "drm.conv5",
                Kernel::Deconv4x4,
                g_conv5,
                ConvParams {
                    skip: 1,
                    ..whole(&drm[4], quarterwh, halfwh, 2, true)
                },
                halfwh,
            ),
            (
                "drm.conv6",
                Kernel::Deconv4x4,
                g_conv6,
                whole(&drm[5], halfwh, full, 2, true),
                full,
            ),
            (
                "drm.head",
                Kernel::Conv3x3,
                g_head_drm,
                whole(&drm[6], full, full, 1, false),
                full,
            ),
        ];
        for (i, (name, kernel, group, params, (ow, oh))) in drm_steps.into_iter().enumerate() {
            let slot = &drm[i];
            let (workgroups, taps) = match kernel {
                Kernel::Deconv4x4 => (
                    [div_ceil_u32(ow, 8), div_ceil_u32(oh, 8), slot.cout_groups],
                    4,
                ),
                _ => (conv_workgroups(ow, oh, slot.cout_groups), 9),
            };
            dispatches.push(Dispatch {
                label: name.into(),
                kernel,
                binding: Binding::Plan(group),
                params_offset: b.slot(&params),
                workgroups,
                macs: slot.cin_groups as u64
                    * 4
                    * slot.cout_groups as u64
                    * 4
                    * taps
                    * (ow * oh) as u64,
            });
        }

        let fuse = FuseParams {
            width: width as u32,
            height: height as u32,
            canvas_width: wp as u32,
            _pad: 0,
        };
        let fuse_dispatch = dispatches.len();
        let (fuse_kernel, fuse_offset, fuse_label) = if half_resolution {
            (
                Kernel::FuseUpsampled,
                resample_offset,
                "upsample, fuse and crop",
            )
        } else {
            (Kernel::Fuse, b.slot(&fuse), "fuse and crop")
        };
        dispatches.push(Dispatch {
            label: fuse_label.into(),
            kernel: fuse_kernel,
            binding: Binding::Plan(usize::MAX),
            params_offset: fuse_offset,
            workgroups: [div_ceil_u32(width, 8), div_ceil_u32(height, 8), 1],
            macs: 0,
        });

        let params = b.buffer(
            "dgor.params",
            b.params.len() as u64,
            U::UNIFORM | U::COPY_DST,
        )?;
        queue.write_buffer(&params, 0, &b.params);
        let mut bind_groups: Vec<wgpu::BindGroup> = groups
            .iter()
            .map(|(label, layout, buffers)| bind_group(res, label, layout, &params, buffers))
            .collect();
        drop(groups);
        // Fusion writes the output textures, so its bind group is built by hand.
        let mut fuse_entries = vec![params_entry(&params)];
        for (i, buffer) in [&stats, &frame, &scale_shift].into_iter().enumerate() {
            fuse_entries.push(wgpu::BindGroupEntry {
                binding: i as u32 + 1,
                resource: buffer.as_entire_binding(),
            });
        }
        for (i, view) in outputs.views.iter().enumerate() {
            fuse_entries.push(wgpu::BindGroupEntry {
                binding: i as u32 + 4,
                resource: wgpu::BindingResource::TextureView(view),
            });
        }
        if let Some(half) = &net_frame {
            fuse_entries.push(wgpu::BindGroupEntry {
                binding: 7,
                resource: half.as_entire_binding(),
            });
        }
        bind_groups.push(res.bind_group(&wgpu::BindGroupDescriptor {
            label: Some("dgor.bg.fuse"),
            layout: if half_resolution {
                &kernels.layouts.fuse_upsampled
            } else {
                &kernels.layouts.fuse
            },
            entries: &fuse_entries,
        }));
        dispatches[fuse_dispatch].binding = Binding::Plan(bind_groups.len() - 1);
        if let (Some(i), Some(half)) = (downsample_dispatch, &net_frame) {
            bind_groups.push(bind_group(
                res,
                "dgor.bg.downsample",
                &kernels.layouts.downsample,
                &params,
                &[&frame, half],
            ));
            dispatches[i].binding = Binding::Plan(bind_groups.len() - 1);
        }

        let mut encoder = res
            .device()
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("dgor.plan.setup"),
            });
        if n > 0 {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("dgor.plan.position"),
                timestamp_writes: None,
            });
            pass.set_pipeline(kernels.pipeline(setup.kernel));
            let Binding::Plan(g) = setup.binding else {
                unreachable!("setup uses a plan bind group")
            };
            pass.set_bind_group(0, &bind_groups[g], &[setup.params_offset]);
            let [x, y, z] = setup.workgroups;
            pass.dispatch_workgroups(x, y, z);
        }
        queue.submit([encoder.finish()]);

        b.owned.extend(net_frame);
        b.owned.extend([
            position,
            band_a,
            band_b,
            winograd_v,
            winograd_m,
            conv1,
            pre,
            conv3,
            low,
            post,
            up,
            scale_shift,
        ]);
        Ok(Self {
            width,
            height,
            canvas_width: wp,
            canvas_height: hp,
            depth_kind,
            band_rows,
            band_count,
            conv_algorithm,
            half_resolution,
            network_canvas: (nw, nh),
            device_bytes: b.bytes,
            outputs,
            dispatches,
            bind_groups,
            params,
            stats,
            partials,
            frame,
            inputs: Vec::new(),
            _owned: b.owned,
        })
    }

    /// The cached input bind groups for this frame's resources, built on first sight.
    fn input_groups(
        &mut self,
        res: &Resources,
        kernels: &Kernels,
        frame: &GpuFrame<'_>,
        textures: bool,
    ) -> usize {
        let key = InputKey {
            left: frame.left.clone(),
            disparity: frame.disparity.into(),
            depth: frame.depth.into(),
        };
        if let Some(i) = self.inputs.iter().position(|g| g.key == key) {
            return i;
        }
        if self.inputs.len() == INPUT_CACHE {
            self.inputs.remove(0);
        }
        let l = &kernels.layouts;
        let (reduce_layout, pack_layout, reduce_map0, pack_map0) = if textures {
            (&l.reduce_textures, &l.pack_textures, 5, 6)
        } else {
            (&l.reduce_buffers, &l.pack_buffers, 3, 4)
        };
        let reduce = res.bind_group(&wgpu::BindGroupDescriptor {
            label: Some("dgor.bg.reduce"),
            layout: reduce_layout,
            entries: &[
                params_entry(&self.params),
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: self.partials.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: self.stats.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: reduce_map0,
                    resource: map_resource(&key.disparity),
                },
                wgpu::BindGroupEntry {
                    binding: reduce_map0 + 1,
                    resource: map_resource(&key.depth),
                },
            ],
        });
        let pack = res.bind_group(&wgpu::BindGroupDescriptor {
            label: Some("dgor.bg.pack"),
            layout: pack_layout,
            entries: &[
                params_entry(&self.params),
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: self.stats.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::TextureView(&key.left),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: self.frame.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: pack_map0,
                    resource: map_resource(&key.disparity),
                },
                wgpu::BindGroupEntry {
                    binding: pack_map0 + 1,
                    resource: map_resource(&key.depth),
                },
            ],
        });
        self.inputs.push(InputGroups { key, reduce, pack });
        self.inputs.len() - 1
    }

    /// Records the frame's work into one compute pass of the caller's encoder.
    pub fn encode(
        &mut self,
        res: &Resources,
        kernels: &Kernels,
        encoder: &mut wgpu::CommandEncoder,
        frame: &GpuFrame<'_>,
    ) -> Result<()> {
        self.record(res, kernels, encoder, frame, None, 0..self.dispatches.len())
    }

    #[cfg(feature = "profiling")]
    /// Records only dispatches `range` (in one compute pass). Replaying every dispatch in order,
    /// each range in its own submission, computes the same frame; src/bench.rs times layers
    /// this way on adapters whose timestamps do not wait for the work (lavapipe).
    pub fn encode_range(
        &mut self,
        res: &Resources,
        kernels: &Kernels,
        encoder: &mut wgpu::CommandEncoder,
        frame: &GpuFrame<'_>,
        range: std::ops::Range<usize>,
    ) -> Result<()> {
        self.record(res, kernels, encoder, frame, None, range)
    }

    #[cfg(feature = "profiling")]
    /// Like [`Plan::encode`], but one compute pass per dispatch, with timestamps `2i` and
    /// `2i + 1` of `queries` written at the start and end of dispatch `i` (for src/bench.rs;
    /// needs `Features::TIMESTAMP_QUERY` and `2 · dispatches.len()` queries).
    pub fn encode_timed(
        &mut self,
        res: &Resources,
        kernels: &Kernels,
        encoder: &mut wgpu::CommandEncoder,
        frame: &GpuFrame<'_>,
        queries: &wgpu::QuerySet,
    ) -> Result<()> {
        self.record(
            res,
            kernels,
            encoder,
            frame,
            Some(queries),
            0..self.dispatches.len(),
        )
    }

    fn record(
        &mut self,
        res: &Resources,
        kernels: &Kernels,
        encoder: &mut wgpu::CommandEncoder,
        frame: &GpuFrame<'_>,
        queries: Option<&wgpu::QuerySet>,
        range: std::ops::Range<usize>,
    ) -> Result<()> {
        frame.validate()?;
        if (frame.width, frame.height, frame.depth_kind)
            != (self.width, self.height, self.depth_kind)
        {
            return Err(Error::InvalidInput(format!(
                "the plan is for {}×{} {:?} frames, got {}×{} {:?}",
                self.width,
                self.height,
                self.depth_kind,
                frame.width,
                frame.height,
                frame.depth_kind
            )));
        }
        let textures = frame.maps_are_textures()?;
        let index = self.input_groups(res, kernels, frame, textures);
        let inputs = &self.inputs[index];
        let work = |pass: &mut wgpu::ComputePass<'_>, d: &Dispatch| {
            let (kernel, group) = match d.binding {
                Binding::Plan(g) => (d.kernel, &self.bind_groups[g]),
                Binding::InputReduce => (d.kernel.for_inputs(textures), &inputs.reduce),
                Binding::InputPack => (d.kernel.for_inputs(textures), &inputs.pack),
            };
            pass.set_pipeline(kernels.pipeline(kernel));
            pass.set_bind_group(0, group, &[d.params_offset]);
            let [x, y, z] = d.workgroups;
            pass.dispatch_workgroups(x, y, z);
        };
        match queries {
            None => {
                let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("dgor.refine"),
                    timestamp_writes: None,
                });
                for d in &self.dispatches[range] {
                    work(&mut pass, d);
                }
            }
            Some(query_set) => {
                for (i, d) in self.dispatches.iter().enumerate() {
                    let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                        label: Some(&d.label),
                        timestamp_writes: Some(wgpu::ComputePassTimestampWrites {
                            query_set,
                            beginning_of_pass_write_index: Some(2 * i as u32),
                            end_of_pass_write_index: Some(2 * i as u32 + 1),
                        }),
                    });
                    work(&mut pass, d);
                }
            }
        }
        Ok(())
    }

    /// Total multiply-accumulates of one frame.
    pub fn macs(&self) -> u64 {
        self.dispatches.iter().map(|d| d.macs).sum()
    }
}
