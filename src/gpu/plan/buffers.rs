//! The plan's device memory: every buffer by name, the output textures, and the uniform arena
//! that holds each dispatch's parameters at an aligned dynamic offset.

use bytemuck::Pod;

use super::layout::BandLayout;
use crate::frame::Size;
use crate::gpu::gpu_frame::RefinedTextures;
use crate::gpu::kernels::PARAMS_BINDING_SIZE;
use crate::gpu::resources::Resources;
use crate::model::{DrmLayer, LayerId};
use crate::{Error, Result};

/// Creates the plan's buffers, refusing any buffer over the device's limit, and counts their
/// bytes. Bindings are checked by the layout (a buffer larger than one binding is bound in row
/// windows, windows.rs).
pub(super) struct Allocator<'a> {
    res: &'a Resources,
    max_buffer: u64,
    /// Bytes of every buffer and texture created so far.
    pub bytes: u64,
}

impl<'a> Allocator<'a> {
    pub fn new(res: &'a Resources, max_buffer: u64) -> Self {
        Self {
            res,
            max_buffer,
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
        if size > self.max_buffer {
            return Err(Error::DeviceLimit(format!(
                "frame too large for this adapter: `{label}` needs a {size}-byte buffer, the adapter allows {}",
                self.max_buffer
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

/// The DRM's activations (whole canvas, bound in row windows where they exceed a binding): each
/// layer's output, in `model::drm_layers` order; the head's is K and B per pixel.
pub(super) struct DrmBuffers {
    outputs: Vec<wgpu::Buffer>,
}

impl DrmBuffers {
    /// What `layer` writes.
    pub fn output(&self, layer: DrmLayer) -> &wgpu::Buffer {
        &self.outputs[layer.index()]
    }

    /// K and B per pixel (the head's output).
    pub fn scale_shift(&self) -> &wgpu::Buffer {
        self.output(DrmLayer::Head)
    }
}

/// The label of the buffer DRM layer `id` writes: `dgor.drm.<layer>`, the head's
/// `dgor.drm.scale_shift` (`id` is a DRM layer).
pub(super) fn drm_buffer_label(id: LayerId) -> &'static str {
    match id {
        LayerId::Drm(DrmLayer::Conv1) => "dgor.drm.conv1",
        LayerId::Drm(DrmLayer::Conv2) => "dgor.drm.conv2",
        LayerId::Drm(DrmLayer::Conv3) => "dgor.drm.conv3",
        LayerId::Drm(DrmLayer::Conv4) => "dgor.drm.conv4",
        LayerId::Drm(DrmLayer::Conv5) => "dgor.drm.conv5",
        LayerId::Drm(DrmLayer::Conv6) => "dgor.drm.conv6",
        LayerId::Drm(DrmLayer::Head) => "dgor.drm.scale_shift",
        other => unreachable!("{other:?} is not a DRM layer"),
    }
}

/// Every buffer of a plan.
pub(super) struct PlanBuffers {
    /// Pass 1 of the mean reduction: one partial sum per workgroup.
    pub partials: wgpu::Buffer,
    /// (μS, μD, nS, nD).
    pub stats: wgpu::Buffer,
    /// The packed canvas, `[r g b d | s M 0 0]` per pixel.
    pub frame: wgpu::Buffer,
    /// The position tables (rows, then columns), then block 0's position terms.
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
    pub fn new(alloc: &mut Allocator<'_>, layout: &BandLayout) -> Result<Self> {
        // block 0's position terms are written by the host when the plan is built
        let position = alloc.buffer(
            "dgor.position.tables",
            layout.bytes_of("dgor.position.tables"),
            wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
        )?;
        let mut drm = Vec::with_capacity(DrmLayer::ALL.len());
        for layer in DrmLayer::ALL {
            let label = drm_buffer_label(LayerId::Drm(layer));
            // K/B is written by the host once where the DRM's head is constant (plan/mod.rs).
            let usage = match layer {
                DrmLayer::Head => wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
                _ => wgpu::BufferUsages::STORAGE,
            };
            drm.push(alloc.buffer(label, layout.bytes_of(label), usage)?);
        }
        let mut storage = |label: &str| alloc.storage(label, layout.bytes_of(label));
        Ok(Self {
            partials: storage("dgor.reduce.partials")?,
            stats: storage("dgor.reduce.stats")?,
            frame: storage("dgor.frame.packed")?,
            position,
            half_frame: match layout.half_resolution {
                true => Some(storage("dgor.frame.half")?),
                false => None,
            },
            band_a: storage("dgor.opm.band_a")?,
            band_b: storage("dgor.opm.band_b")?,
            winograd_v: storage("dgor.opm.winograd_v")?,
            winograd_m: storage("dgor.opm.winograd_m")?,
            drm: DrmBuffers { outputs: drm },
        })
    }

    /// The packed canvas the network reads: the half-resolution one in half mode.
    pub fn network_frame(&self) -> &wgpu::Buffer {
        self.half_frame.as_ref().unwrap_or(&self.frame)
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
