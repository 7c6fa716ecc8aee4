//! The CPU convenience path's own GPU resources: upload targets for a [`crate::Frame`] and the
//! staging buffer its results are read back through. Built per frame size, then reused.

use super::gpu_frame::{GpuFrame, GpuMap, RefinedTextures};
use super::readback::read_f32;
use super::resources::Resources;
use crate::frame::{Frame, Refined};
use crate::Result;

/// `copy_texture_to_buffer` rows must start at multiples of this.
const ROW_ALIGN: usize = wgpu::COPY_BYTES_PER_ROW_ALIGNMENT as usize;

/// Upload and readback resources for CPU frames of one size.
pub struct CpuUpload {
    width: usize,
    height: usize,
    left: wgpu::Texture,
    left_view: wgpu::TextureView,
    disparity: wgpu::Buffer,
    depth: wgpu::Buffer,
    staging: wgpu::Buffer,
    /// RGB expanded to RGBA for the Rgba32Float texture; kept to avoid a per-frame allocation.
    rgba: Vec<f32>,
}

impl CpuUpload {
    fn padded_row_floats(width: usize) -> usize {
        (width * 4).next_multiple_of(ROW_ALIGN) / 4
    }

    /// Creates the resources for `width×height` frames.
    pub fn new(res: &Resources, width: usize, height: usize) -> Self {
        let size = wgpu::Extent3d {
            width: width as u32,
            height: height as u32,
            depth_or_array_layers: 1,
        };
        let left = res.texture(&wgpu::TextureDescriptor {
            label: Some("dgor.upload.left"),
            size,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            // f32 keeps 16-bit images exact; the shaders accept any float format.
            format: wgpu::TextureFormat::Rgba32Float,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        let left_view = left.create_view(&wgpu::TextureViewDescriptor::default());
        let map = |label: &str| {
            res.buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: (width * height * 4) as u64,
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        };
        let disparity = map("dgor.upload.disparity");
        let depth = map("dgor.upload.depth");
        let staging = res.buffer(&wgpu::BufferDescriptor {
            label: Some("dgor.readback.staging"),
            size: (3 * height * Self::padded_row_floats(width) * 4) as u64,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Self {
            width,
            height,
            left,
            left_view,
            disparity,
            depth,
            staging,
            rgba: vec![0.0; width * height * 4],
        }
    }

    /// True when these resources serve frames of this size.
    pub fn fits(&self, width: usize, height: usize) -> bool {
        (self.width, self.height) == (width, height)
    }

    /// Writes the frame's data into the upload resources (queued, no allocation).
    pub fn write(&mut self, queue: &wgpu::Queue, frame: &Frame<'_>) {
        for (rgba, rgb) in self.rgba.chunks_exact_mut(4).zip(frame.rgb.chunks_exact(3)) {
            rgba[..3].copy_from_slice(rgb);
            rgba[3] = 1.0;
        }
        queue.write_texture(
            self.left.as_image_copy(),
            bytemuck::cast_slice(&self.rgba),
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some((self.width * 16) as u32),
                rows_per_image: Some(self.height as u32),
            },
            self.left.size(),
        );
        queue.write_buffer(&self.disparity, 0, bytemuck::cast_slice(frame.disparity));
        queue.write_buffer(&self.depth, 0, bytemuck::cast_slice(frame.depth));
    }

    /// The uploaded frame as the GPU-resident API sees it.
    pub fn gpu_frame(&self, frame: &Frame<'_>) -> GpuFrame<'_> {
        GpuFrame {
            width: self.width as u32,
            height: self.height as u32,
            left: &self.left_view,
            disparity: GpuMap::Buffer(&self.disparity),
            depth: GpuMap::Buffer(&self.depth),
            depth_kind: frame.depth_kind,
        }
    }

    /// Records copies of the three output textures into the staging buffer.
    pub fn copy_out(&self, encoder: &mut wgpu::CommandEncoder, outputs: &RefinedTextures) {
        let row_bytes = Self::padded_row_floats(self.width) * 4;
        let plane_bytes = row_bytes * self.height;
        for (i, output) in outputs.all().into_iter().enumerate() {
            let texture = &output.texture;
            encoder.copy_texture_to_buffer(
                texture.as_image_copy(),
                wgpu::TexelCopyBufferInfo {
                    buffer: &self.staging,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset: (i * plane_bytes) as u64,
                        bytes_per_row: Some(row_bytes as u32),
                        rows_per_image: Some(self.height as u32),
                    },
                },
                texture.size(),
            );
        }
    }

    /// Waits for the submitted frame and unpacks the staging rows into a [`Refined`].
    pub fn read(&self, device: &wgpu::Device) -> Result<Refined> {
        let pitch = Self::padded_row_floats(self.width);
        let values = read_f32(device, &self.staging, 3 * self.height * pitch)?;
        let plane = |i: usize| -> Vec<f32> {
            values[i * self.height * pitch..(i + 1) * self.height * pitch]
                .chunks_exact(pitch)
                .flat_map(|row| &row[..self.width])
                .copied()
                .collect()
        };
        Ok(Refined {
            width: self.width,
            height: self.height,
            refined_disparity: plane(0),
            occlusion: plane(1),
            refined_inverse_depth: plane(2),
        })
    }
}
