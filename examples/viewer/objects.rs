//! The viewer's GPU objects are created through here and counted, so that a frame loop which
//! allocates shows up (the Refiner counts its own: `Refiner::resources_created`).

use std::cell::Cell;

/// Creates labelled GPU objects on the host's device and counts them.
pub struct Objects {
    device: wgpu::Device,
    created: Cell<u64>,
}

impl Objects {
    pub fn new(device: &wgpu::Device) -> Self {
        Self {
            device: device.clone(),
            created: Cell::new(0),
        }
    }

    pub fn device(&self) -> &wgpu::Device {
        &self.device
    }

    /// Objects created so far.
    pub fn created(&self) -> u64 {
        self.created.get()
    }

    fn count<T>(&self, object: T) -> T {
        self.created.set(self.created.get() + 1);
        object
    }

    pub fn texture(&self, desc: &wgpu::TextureDescriptor<'_>) -> wgpu::Texture {
        self.count(self.device.create_texture(desc))
    }

    pub fn view(&self, texture: &wgpu::Texture, label: &str) -> wgpu::TextureView {
        self.count(texture.create_view(&wgpu::TextureViewDescriptor {
            label: Some(label),
            ..Default::default()
        }))
    }

    pub fn buffer(&self, desc: &wgpu::BufferDescriptor<'_>) -> wgpu::Buffer {
        self.count(self.device.create_buffer(desc))
    }

    pub fn bind_group(&self, desc: &wgpu::BindGroupDescriptor<'_>) -> wgpu::BindGroup {
        self.count(self.device.create_bind_group(desc))
    }

    /// A uniform buffer of `size` bytes that the host writes.
    pub fn uniform(&self, label: &str, size: usize) -> wgpu::Buffer {
        self.buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: size as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        })
    }

    /// A bind group of `uniform` at binding 0 and `textures` at bindings 1, 2, …, the shape of
    /// every viewer pipeline's group.
    pub fn uniform_and_textures(
        &self,
        label: &str,
        layout: &wgpu::BindGroupLayout,
        uniform: &wgpu::Buffer,
        textures: &[&wgpu::TextureView],
    ) -> wgpu::BindGroup {
        let entries: Vec<wgpu::BindGroupEntry<'_>> = std::iter::once(uniform.as_entire_binding())
            .chain(
                textures
                    .iter()
                    .map(|view| wgpu::BindingResource::TextureView(view)),
            )
            .zip(0..)
            .map(|(resource, binding)| wgpu::BindGroupEntry { binding, resource })
            .collect();
        self.bind_group(&wgpu::BindGroupDescriptor {
            label: Some(label),
            layout,
            entries: &entries,
        })
    }

    pub fn query_set(&self, desc: &wgpu::QuerySetDescriptor<'_>) -> wgpu::QuerySet {
        self.count(self.device.create_query_set(desc))
    }

    pub fn bind_group_layout(
        &self,
        desc: &wgpu::BindGroupLayoutDescriptor<'_>,
    ) -> wgpu::BindGroupLayout {
        self.count(self.device.create_bind_group_layout(desc))
    }

    pub fn shader(&self, label: &str, source: &str) -> wgpu::ShaderModule {
        self.count(
            self.device
                .create_shader_module(wgpu::ShaderModuleDescriptor {
                    label: Some(label),
                    source: wgpu::ShaderSource::Wgsl(source.into()),
                }),
        )
    }

    /// A render pipeline with one bind group, no vertex buffers, drawing into `target` with a
    /// `depth` attachment (every pipeline of the viewer draws in the one pass that has it).
    pub fn render_pipeline(&self, desc: &PipelineDesc<'_>) -> wgpu::RenderPipeline {
        let layout = self.count(self.device.create_pipeline_layout(
            &wgpu::PipelineLayoutDescriptor {
                label: Some(desc.label),
                bind_group_layouts: &[Some(desc.bind_group_layout)],
                immediate_size: 0,
            },
        ));
        self.count(
            self.device
                .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                    label: Some(desc.label),
                    layout: Some(&layout),
                    vertex: wgpu::VertexState {
                        module: desc.shader,
                        entry_point: Some("vs_main"),
                        compilation_options: Default::default(),
                        buffers: &[],
                    },
                    fragment: Some(wgpu::FragmentState {
                        module: desc.shader,
                        entry_point: Some("fs_main"),
                        compilation_options: Default::default(),
                        targets: &[Some(wgpu::ColorTargetState {
                            format: desc.target,
                            blend: desc.blend,
                            write_mask: wgpu::ColorWrites::ALL,
                        })],
                    }),
                    primitive: wgpu::PrimitiveState::default(),
                    depth_stencil: Some(wgpu::DepthStencilState {
                        format: DEPTH_FORMAT,
                        depth_write_enabled: Some(desc.depth_test),
                        depth_compare: Some(if desc.depth_test {
                            wgpu::CompareFunction::Less
                        } else {
                            wgpu::CompareFunction::Always
                        }),
                        stencil: Default::default(),
                        bias: Default::default(),
                    }),
                    multisample: Default::default(),
                    multiview_mask: None,
                    cache: None,
                }),
        )
    }
}

/// The depth buffer's format.
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// What differs between the viewer's render pipelines.
pub struct PipelineDesc<'a> {
    pub label: &'a str,
    pub shader: &'a wgpu::ShaderModule,
    pub bind_group_layout: &'a wgpu::BindGroupLayout,
    pub target: wgpu::TextureFormat,
    pub blend: Option<wgpu::BlendState>,
    /// Depth-tested and depth-writing (the 3D surface), or drawn over everything (2D, text).
    pub depth_test: bool,
}

/// A bind group layout entry visible to both stages.
pub fn entry(binding: u32, ty: wgpu::BindingType) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
        ty,
        count: None,
    }
}

/// A uniform buffer binding.
pub const UNIFORM: wgpu::BindingType = wgpu::BindingType::Buffer {
    ty: wgpu::BufferBindingType::Uniform,
    has_dynamic_offset: false,
    min_binding_size: None,
};

/// A 2-D float texture read with `textureLoad` (R32Float is not filterable).
pub const TEXTURE: wgpu::BindingType = wgpu::BindingType::Texture {
    sample_type: wgpu::TextureSampleType::Float { filterable: false },
    view_dimension: wgpu::TextureViewDimension::D2,
    multisampled: false,
};
