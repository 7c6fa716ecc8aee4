//! The plan's device memory: every buffer by name, the output textures, and the uniform arena
//! that holds each dispatch's parameters at an aligned dynamic offset.

use bytemuck::Pod;

use super::layout::{BandLayout, GROUP_BYTES};
use crate::frame::Size;
use crate::gpu::gpu_frame::RefinedTextures;
use crate::gpu::kernels::PARAMS_BINDING_SIZE;
use crate::gpu::resources::Resources;
use crate::gpu::weights::DeviceWeights;
use crate::{Error, Result};

/// Creates the plan's buffers, refusing any storage binding over the device's limit, and
/// counts their bytes.
pub(super) struct Allocator<'a> {
    res: &'a Resources,
    max_binding: u64,
    /// Bytes of every buffer and texture created so far.
    pub bytes: u64,
}

impl<'a> Allocator<'a> {
    pub fn new(res: &'a Resources, max_binding: u64) -> Self {
        Self {
            res,
            max_binding,
            bytes: 0,
        }
    }

    pub fn buffer(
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

    pub fn storage(&mut self, label: &str, size: u64) -> Result<wgpu::Buffer> {
        self.buffer(label, size, wgpu::BufferUsages::STORAGE)
    }

    /// One R32Float output texture of the frame's size.
    fn output(&mut self, label: &str, frame: Size) -> wgpu::Texture {
        self.bytes += frame.pixels() * 4;
        self.res.texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size: wgpu::Extent3d {
                width: frame.width as u32,
                height: frame.height as u32,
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

    /// The three result textures.
    pub fn outputs(&mut self, frame: Size) -> RefinedTextures {
        let disparity = self.output("dgor.output.refined_disparity", frame);
        let occlusion = self.output("dgor.output.occlusion", frame);
        let inverse_depth = self.output("dgor.output.refined_inverse_depth", frame);
        RefinedTextures::new(disparity, occlusion, inverse_depth)
    }
}

/// The DRM's activations (whole canvas, no bands).
pub(super) struct DrmBuffers {
    /// conv1's output (half resolution).
    pub conv1: wgpu::Buffer,
    /// conv2's output, the skip tensor of conv5 (half resolution).
    pub pre: wgpu::Buffer,
    /// conv3's output (quarter resolution).
    pub conv3: wgpu::Buffer,
    /// conv4's output (quarter resolution).
    pub low: wgpu::Buffer,
    /// conv5's output after the skip-add (half resolution).
    pub post: wgpu::Buffer,
    /// conv6's output (network resolution).
    pub up: wgpu::Buffer,
    /// The head's K and B per pixel.
    pub scale_shift: wgpu::Buffer,
}

/// Every buffer of a plan.
pub(super) struct PlanBuffers {
    /// Pass 1 of the mean reduction: one partial sum per workgroup.
    pub partials: wgpu::Buffer,
    /// (μS, μD, nS, nD).
    pub stats: wgpu::Buffer,
    /// The packed canvas, `[r g b d | s M 0 0]` per pixel.
    pub frame: wgpu::Buffer,
    /// The position tables (rows, then columns).
    pub position: wgpu::Buffer,
    /// The packed half-resolution canvas (half mode only).
    pub half_frame: Option<wgpu::Buffer>,
    /// OPM band ping-pong buffer A (block 0 writes it).
    pub band_a: wgpu::Buffer,
    /// OPM band ping-pong buffer B.
    pub band_b: wgpu::Buffer,
    /// Winograd V of one chunk.
    pub winograd_v: wgpu::Buffer,
    /// Winograd M of one chunk.
    pub winograd_m: wgpu::Buffer,
    /// The DRM's activations.
    pub drm: DrmBuffers,
}

impl PlanBuffers {
    /// Allocates every buffer `layout` needs.
    pub fn new(
        alloc: &mut Allocator<'_>,
        layout: &BandLayout,
        weights: &DeviceWeights,
    ) -> Result<Self> {
        let network = layout.network;
        let per_axis = weights.config.position_channels_per_axis;
        let band_bytes = layout.band_buffer_rows as u64 * layout.row_bytes;
        Ok(Self {
            partials: alloc.storage("dgor.reduce.partials", layout.partial_count as u64 * 16)?,
            stats: alloc.storage("dgor.reduce.stats", 16)?,
            frame: alloc.storage(
                "dgor.frame.packed",
                layout.canvas.pixels() * 2 * GROUP_BYTES,
            )?,
            position: alloc.storage(
                "dgor.position.tables",
                ((network.height + network.width) * per_axis.max(1) * 4) as u64,
            )?,
            half_frame: if layout.half_resolution {
                Some(alloc.storage("dgor.frame.half", network.pixels() * 2 * GROUP_BYTES)?)
            } else {
                None
            },
            band_a: alloc.storage("dgor.opm.band_a", band_bytes)?,
            band_b: alloc.storage("dgor.opm.band_b", band_bytes)?,
            winograd_v: alloc.storage("dgor.opm.winograd_v", layout.winograd.v_bytes)?,
            winograd_m: alloc.storage("dgor.opm.winograd_m", layout.winograd.m_bytes)?,
            drm: DrmBuffers::new(alloc, network, weights)?,
        })
    }

    /// The packed canvas the network reads: the half-resolution one in half mode.
    pub fn network_frame(&self) -> &wgpu::Buffer {
        self.half_frame.as_ref().unwrap_or(&self.frame)
    }
}

impl DrmBuffers {
    fn new(alloc: &mut Allocator<'_>, network: Size, weights: &DeviceWeights) -> Result<Self> {
        let drm = &weights.drm;
        let half = (network.width / 2 * (network.height / 2)) as u64 * GROUP_BYTES;
        let quarter = (network.width / 4 * (network.height / 4)) as u64 * GROUP_BYTES;
        let full = network.pixels() * GROUP_BYTES;
        let groups = |layer: usize| drm[layer].cout_groups as u64;
        Ok(Self {
            conv1: alloc.storage("dgor.drm.conv1", half * groups(0))?,
            pre: alloc.storage("dgor.drm.pre", half * groups(1))?,
            conv3: alloc.storage("dgor.drm.conv3", quarter * groups(2))?,
            low: alloc.storage("dgor.drm.low", quarter * groups(3))?,
            post: alloc.storage("dgor.drm.post", half * groups(4))?,
            up: alloc.storage("dgor.drm.up", full * groups(5))?,
            scale_shift: alloc.storage("dgor.drm.scale_shift", full)?,
        })
    }
}

/// Every dispatch's parameters, back to back at the device's uniform offset alignment, uploaded
/// as one uniform buffer read through dynamic offsets.
pub(super) struct ParamsArena {
    align: u64,
    bytes: Vec<u8>,
}

impl ParamsArena {
    pub fn new(limits: &wgpu::Limits) -> Self {
        Self {
            align: limits.min_uniform_buffer_offset_alignment.max(1) as u64,
            bytes: Vec::new(),
        }
    }

    /// Appends parameters in their own aligned slot and returns its dynamic offset.
    pub fn push<T: Pod>(&mut self, value: &T) -> u32 {
        let offset = self.bytes.len();
        self.bytes.extend_from_slice(bytemuck::bytes_of(value));
        let end = (offset as u64 + PARAMS_BINDING_SIZE).next_multiple_of(self.align);
        self.bytes.resize(end as usize, 0);
        offset as u32
    }

    /// The uniform buffer holding every slot (written with `queue.write_buffer`).
    pub fn upload(&self, alloc: &mut Allocator<'_>, queue: &wgpu::Queue) -> Result<wgpu::Buffer> {
        use wgpu::BufferUsages as Usage;
        let buffer = alloc.buffer(
            "dgor.params",
            self.bytes.len() as u64,
            Usage::UNIFORM | Usage::COPY_DST,
        )?;
        queue.write_buffer(&buffer, 0, &self.bytes);
        Ok(buffer)
    }
}
