//! Creation of device objects through one door, so that per-frame allocations can be counted.
//!
//! Every buffer, texture and bind group the engine makes goes through [`Resources`]; tests read
//! [`Resources::created`] to prove that frames after the first allocate nothing.

use std::sync::atomic::{AtomicU64, Ordering};

use wgpu::util::DeviceExt;

/// The borrowed device plus a counter of the objects made on it.
pub struct Resources {
    device: wgpu::Device,
    created: AtomicU64,
}

impl Resources {
    /// Wraps the host's device (a cheap handle clone).
    pub fn new(device: &wgpu::Device) -> Self {
        Self {
            device: device.clone(),
            created: AtomicU64::new(0),
        }
    }

    /// The device.
    pub fn device(&self) -> &wgpu::Device {
        &self.device
    }

    /// Buffers, textures and bind groups created so far.
    pub fn created(&self) -> u64 {
        self.created.load(Ordering::Relaxed)
    }

    fn count(&self) {
        self.created.fetch_add(1, Ordering::Relaxed);
    }

    /// Creates a buffer.
    pub fn buffer(&self, desc: &wgpu::BufferDescriptor<'_>) -> wgpu::Buffer {
        self.count();
        self.device.create_buffer(desc)
    }

    /// Creates a buffer holding `contents`.
    pub fn buffer_init(
        &self,
        label: &str,
        contents: &[u8],
        usage: wgpu::BufferUsages,
    ) -> wgpu::Buffer {
        self.count();
        self.device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents,
                usage,
            })
    }

    /// Creates a texture.
    pub fn texture(&self, desc: &wgpu::TextureDescriptor<'_>) -> wgpu::Texture {
        self.count();
        self.device.create_texture(desc)
    }

    /// Creates a texture holding `data` (every mip level and layer, as
    /// `wgpu::util::DeviceExt::create_texture_with_data` lays them out), written through `queue`.
    pub fn texture_init(
        &self,
        queue: &wgpu::Queue,
        desc: &wgpu::TextureDescriptor<'_>,
        data: &[u8],
    ) -> wgpu::Texture {
        self.count();
        self.device.create_texture_with_data(
            queue,
            desc,
            wgpu::util::TextureDataOrder::LayerMajor,
            data,
        )
    }

    /// Creates a bind group.
    pub fn bind_group(&self, desc: &wgpu::BindGroupDescriptor<'_>) -> wgpu::BindGroup {
        self.count();
        self.device.create_bind_group(desc)
    }
}
