//! The bind-group layouts the kernels are compiled against, one per binding shape, and the
//! pipeline layouts built from them.

/// Which bind-group layout an entry point is compiled against.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LayoutKind {
    /// [`Layouts::layer`].
    Layer,
    /// [`Layouts::reduce_buffers`].
    ReduceBuffers,
    /// [`Layouts::reduce_textures`].
    ReduceTextures,
    /// [`Layouts::pack_buffers`].
    PackBuffers,
    /// [`Layouts::pack_textures`].
    PackTextures,
    /// [`Layouts::position`].
    Position,
    /// [`Layouts::fill_fit`].
    FillFit,
    /// [`Layouts::fill_fit_upsampled`].
    FillFitUpsampled,
    /// [`Layouts::fuse`].
    Fuse,
    /// [`Layouts::downsample`].
    Downsample,
    /// [`Layouts::fuse_upsampled`].
    FuseUpsampled,
}

impl LayoutKind {
    /// Every kind, in declaration order (`kind as usize` indexes it).
    pub const ALL: [LayoutKind; 11] = [
        LayoutKind::Layer,
        LayoutKind::ReduceBuffers,
        LayoutKind::ReduceTextures,
        LayoutKind::PackBuffers,
        LayoutKind::PackTextures,
        LayoutKind::Position,
        LayoutKind::FillFit,
        LayoutKind::FillFitUpsampled,
        LayoutKind::Fuse,
        LayoutKind::Downsample,
        LayoutKind::FuseUpsampled,
    ];
}

#[derive(Clone, Copy)]
enum Slot {
    Uniform,
    Read,
    ReadWrite,
    /// A float texture read with textureLoad (any float format, filterable or not).
    Texture,
    /// A write-only R32Float storage texture.
    StoreR32,
    /// A read-only Rgba32Float storage texture (the weight texels).
    ReadTexels,
}

/// Bind-group layouts, one per binding shape; binding 0 is always the dynamic-offset uniform.
pub struct Layouts {
    /// conv3x3 and deconv4x4: params, weights, input, output, extra (position or skip), the
    /// weights as texels (5).
    pub layer: wgpu::BindGroupLayout,
    /// reduce from buffers: params, partials, stats, disparity (3), depth (4).
    pub reduce_buffers: wgpu::BindGroupLayout,
    /// reduce from textures: params, partials, stats, disparity (5), depth (6).
    pub reduce_textures: wgpu::BindGroupLayout,
    /// pack from buffers: params, stats, left, frame, disparity (4), depth (5).
    pub pack_buffers: wgpu::BindGroupLayout,
    /// pack from textures: params, stats, left, frame, disparity (6), depth (7).
    pub pack_textures: wgpu::BindGroupLayout,
    /// position: params, table.
    pub position: wgpu::BindGroupLayout,
    /// fill_fit: params, stats, frame, scale_shift, partials.
    pub fill_fit: wgpu::BindGroupLayout,
    /// fill_fit_upsampled: fill_fit's bindings plus the half-resolution frame (5).
    pub fill_fit_upsampled: wgpu::BindGroupLayout,
    /// fuse: params, stats, frame, scale_shift, three output storage textures.
    pub fuse: wgpu::BindGroupLayout,
    /// downsample: params, full-resolution frame, half-resolution frame.
    pub downsample: wgpu::BindGroupLayout,
    /// fuse_upsampled: fuse's bindings plus the half-resolution frame (7).
    pub fuse_upsampled: wgpu::BindGroupLayout,
}

impl Layouts {
    pub(super) fn new(device: &wgpu::Device) -> Self {
        use Slot::*;
        let layer = [
            (1, Read),
            (2, Read),
            (3, ReadWrite),
            (4, Read),
            (5, ReadTexels),
        ];
        let fuse = [
            (1, Read),
            (2, Read),
            (3, Read),
            (4, StoreR32),
            (5, StoreR32),
            (6, StoreR32),
        ];
        let fill_fit = [(1, ReadWrite), (2, Read), (3, Read), (4, ReadWrite)];
        let mut fill_fit_upsampled = fill_fit.to_vec();
        fill_fit_upsampled.push((5, Read));
        let mut fuse_upsampled = fuse.to_vec();
        fuse_upsampled.push((7, Read));
        let reduce =
            |maps: u32, map: Slot| [(1, ReadWrite), (2, ReadWrite), (maps, map), (maps + 1, map)];
        let pack = |maps: u32, map: Slot| {
            [
                (1, Read),
                (2, Texture),
                (3, ReadWrite),
                (maps, map),
                (maps + 1, map),
            ]
        };
        Self {
            layer: layout(device, "dgor.bgl.layer", &layer),
            reduce_buffers: layout(device, "dgor.bgl.reduce_buffers", &reduce(3, Read)),
            reduce_textures: layout(device, "dgor.bgl.reduce_textures", &reduce(5, Texture)),
            pack_buffers: layout(device, "dgor.bgl.pack_buffers", &pack(4, Read)),
            pack_textures: layout(device, "dgor.bgl.pack_textures", &pack(6, Texture)),
            position: layout(device, "dgor.bgl.position", &[(1, ReadWrite)]),
            fill_fit: layout(device, "dgor.bgl.fill_fit", &fill_fit),
            fill_fit_upsampled: layout(device, "dgor.bgl.fill_fit_upsampled", &fill_fit_upsampled),
            fuse: layout(device, "dgor.bgl.fuse", &fuse),
            downsample: layout(device, "dgor.bgl.downsample", &[(1, Read), (2, ReadWrite)]),
            fuse_upsampled: layout(device, "dgor.bgl.fuse_upsampled", &fuse_upsampled),
        }
    }

    /// The layout of `kind`.
    pub fn get(&self, kind: LayoutKind) -> &wgpu::BindGroupLayout {
        match kind {
            LayoutKind::Layer => &self.layer,
            LayoutKind::ReduceBuffers => &self.reduce_buffers,
            LayoutKind::ReduceTextures => &self.reduce_textures,
            LayoutKind::PackBuffers => &self.pack_buffers,
            LayoutKind::PackTextures => &self.pack_textures,
            LayoutKind::Position => &self.position,
            LayoutKind::FillFit => &self.fill_fit,
            LayoutKind::FillFitUpsampled => &self.fill_fit_upsampled,
            LayoutKind::Fuse => &self.fuse,
            LayoutKind::Downsample => &self.downsample,
            LayoutKind::FuseUpsampled => &self.fuse_upsampled,
        }
    }
}

/// Bytes of the largest uniform struct; every slot binds this much.
pub const PARAMS_BINDING_SIZE: u64 = 64;

/// A layout of the dynamic-offset params uniform at binding 0 and `slots` after it.
fn layout(device: &wgpu::Device, label: &str, slots: &[(u32, Slot)]) -> wgpu::BindGroupLayout {
    let entries: Vec<_> = std::iter::once(&(0, Slot::Uniform))
        .chain(slots)
        .map(|&(binding, slot)| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: match slot {
                Slot::Texture => wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Float { filterable: false },
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: false,
                },
                Slot::StoreR32 => wgpu::BindingType::StorageTexture {
                    access: wgpu::StorageTextureAccess::WriteOnly,
                    format: wgpu::TextureFormat::R32Float,
                    view_dimension: wgpu::TextureViewDimension::D2,
                },
                Slot::ReadTexels => wgpu::BindingType::StorageTexture {
                    access: wgpu::StorageTextureAccess::ReadOnly,
                    format: wgpu::TextureFormat::Rgba32Float,
                    view_dimension: wgpu::TextureViewDimension::D2,
                },
                buffer => wgpu::BindingType::Buffer {
                    ty: match buffer {
                        Slot::Uniform => wgpu::BufferBindingType::Uniform,
                        Slot::Read => wgpu::BufferBindingType::Storage { read_only: true },
                        _ => wgpu::BufferBindingType::Storage { read_only: false },
                    },
                    has_dynamic_offset: matches!(buffer, Slot::Uniform),
                    min_binding_size: None,
                },
            },
            count: None,
        })
        .collect();
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some(label),
        entries: &entries,
    })
}

/// One pipeline layout per bind-group layout, shared by every pipeline of that shape (wgpu
/// re-checks the bound groups when consecutive dispatches change pipeline layout; on lavapipe
/// the encode time did not change measurably, docs/PERFORMANCE.md).
pub(super) fn pipeline_layouts(
    device: &wgpu::Device,
    layouts: &Layouts,
) -> Vec<wgpu::PipelineLayout> {
    LayoutKind::ALL
        .iter()
        .map(|&kind| {
            device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some(&format!("dgor.pipeline_layout.{kind:?}")),
                bind_group_layouts: &[Some(layouts.get(kind))],
                immediate_size: 0,
            })
        })
        .collect()
}
