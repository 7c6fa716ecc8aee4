//! The compiled kernels: shader modules, bind-group layouts and pipelines, built once per Refiner.

use std::borrow::Cow;

/// Shader sources, embedded so the binary needs no files at run time.
pub mod source {
    /// 3×3 convolutions.
    pub const CONV3X3: &str = include_str!("../../shaders/conv3x3.wgsl");
    /// 4×4 transposed convolutions.
    pub const DECONV4X4: &str = include_str!("../../shaders/deconv4x4.wgsl");
    /// Valid-pixel means.
    pub const REDUCE: &str = include_str!("../../shaders/reduce.wgsl");
    /// Normalise, pad and pack the frame.
    pub const PACK: &str = include_str!("../../shaders/pack.wgsl");
    /// Position tables.
    pub const POSITION: &str = include_str!("../../shaders/position.wgsl");
    /// Fusion and crop.
    pub const FUSE: &str = include_str!("../../shaders/fuse.wgsl");
    /// Register-tiled 3×3 convolutions with subgroup-shared weights.
    pub const CONV3X3_TILED: &str = include_str!("../../shaders/conv3x3_tiled.wgsl");
    /// Winograd F(4×4, 3×3) convolutions: input transform, GEMM, output transform.
    pub const CONV3X3_WINOGRAD: &str = include_str!("../../shaders/conv3x3_winograd.wgsl");
    /// Half-resolution mode: downsampling the packed frame, upsampling fusion.
    pub const RESAMPLE: &str = include_str!("../../shaders/resample.wgsl");
    /// Every shader of the engine with its file name, for validation tests (the profiling
    /// side's FMA-peak kernel is `bench::FMA_PEAK_SOURCE`).
    pub const ALL: [(&str, &str); 9] = [
        ("conv3x3.wgsl", CONV3X3),
        ("deconv4x4.wgsl", DECONV4X4),
        ("reduce.wgsl", REDUCE),
        ("pack.wgsl", PACK),
        ("position.wgsl", POSITION),
        ("fuse.wgsl", FUSE),
        ("conv3x3_tiled.wgsl", CONV3X3_TILED),
        ("conv3x3_winograd.wgsl", CONV3X3_WINOGRAD),
        ("resample.wgsl", RESAMPLE),
    ];
}

/// Which pipeline a dispatch uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Kernel {
    /// reduce.wgsl `partial_sums_buffers`.
    ReducePartialBuffers,
    /// reduce.wgsl `partial_sums_textures`.
    ReducePartialTextures,
    /// reduce.wgsl `finish_means` (layout of the buffer inputs).
    ReduceFinishBuffers,
    /// reduce.wgsl `finish_means` (layout of the texture inputs).
    ReduceFinishTextures,
    /// pack.wgsl `pack_frame_buffers`.
    PackBuffers,
    /// pack.wgsl `pack_frame_textures`.
    PackTextures,
    /// position.wgsl.
    Position,
    /// conv3x3.wgsl `conv3x3`.
    Conv3x3,
    /// conv3x3.wgsl `conv3x3_opm_input`.
    Conv3x3OpmInput,
    /// conv3x3.wgsl `conv3x3_mask_head`.
    Conv3x3MaskHead,
    /// deconv4x4.wgsl.
    Deconv4x4,
    /// fuse.wgsl.
    Fuse,
    /// conv3x3_tiled.wgsl `conv3x3_tiled` (needs subgroups of at least 8 lanes).
    Conv3x3Tiled,
    /// conv3x3_tiled.wgsl `conv3x3_tiled_opm_input`.
    Conv3x3TiledOpmInput,
    /// conv3x3_tiled.wgsl `conv3x3_tiled16` (16 output channels per invocation).
    Conv3x3Tiled16,
    /// conv3x3_tiled.wgsl `conv3x3_tiled16_opm_input`.
    Conv3x3Tiled16OpmInput,
    /// conv3x3_winograd.wgsl `winograd_input` (input tiles to the transformed domain).
    WinogradInput,
    /// conv3x3_winograd.wgsl `winograd_gemm32` (needs subgroups of at least 8 lanes).
    WinogradGemm32,
    /// conv3x3_winograd.wgsl `winograd_output` (back to pixels, bias, LeakyReLU).
    WinogradOutput,
    /// resample.wgsl `downsample_frame` (half-resolution mode).
    DownsampleFrame,
    /// resample.wgsl `fuse_upsampled` (half-resolution mode).
    FuseUpsampled,
}

impl Kernel {
    /// The variant of an input-reading kernel for texture or buffer maps.
    pub fn for_inputs(self, textures: bool) -> Self {
        match (self, textures) {
            (Kernel::ReducePartialBuffers, true) => Kernel::ReducePartialTextures,
            (Kernel::ReduceFinishBuffers, true) => Kernel::ReduceFinishTextures,
            (Kernel::PackBuffers, true) => Kernel::PackTextures,
            (other, _) => other,
        }
    }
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
}

/// Bind-group layouts, one per binding shape; binding 0 is always the dynamic-offset uniform.
pub struct Layouts {
    /// conv3x3 and deconv4x4: params, weights, input, output, extra (position or skip).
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
    /// fuse: params, stats, frame, scale_shift, three output storage textures.
    pub fuse: wgpu::BindGroupLayout,
    /// downsample: params, full-resolution frame, half-resolution frame.
    pub downsample: wgpu::BindGroupLayout,
    /// fuse_upsampled: fuse's bindings plus the half-resolution frame (7).
    pub fuse_upsampled: wgpu::BindGroupLayout,
}

/// All pipelines of the engine.
pub struct Kernels {
    /// The layouts the plan builds bind groups against.
    pub layouts: Layouts,
    pipelines: Vec<(Kernel, wgpu::ComputePipeline)>,
    tiled: bool,
}

/// True when `device` can run conv3x3_tiled.wgsl: subgroup operations with at least 8 lanes.
pub fn supports_tiled(device: &wgpu::Device) -> bool {
    device.features().contains(wgpu::Features::SUBGROUP)
        && device.adapter_info().subgroup_min_size >= 8
}

/// Bytes of the largest uniform struct; every slot binds this much.
pub const PARAMS_BINDING_SIZE: u64 = 64;

fn layout(device: &wgpu::Device, label: &str, slots: &[(u32, Slot)]) -> wgpu::BindGroupLayout {
    let entries: Vec<_> = slots
        .iter()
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

fn pipeline(
    device: &wgpu::Device,
    module: &wgpu::ShaderModule,
    bgl: &wgpu::BindGroupLayout,
    entry: &str,
) -> wgpu::ComputePipeline {
    let label = format!("dgor.pipeline.{entry}");
    let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(&label),
        bind_group_layouts: &[Some(bgl)],
        immediate_size: 0,
    });
    device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(&label),
        layout: Some(&layout),
        module,
        entry_point: Some(entry),
        compilation_options: Default::default(),
        cache: None,
    })
}

fn module(device: &wgpu::Device, name: &str, src: &'static str) -> wgpu::ShaderModule {
    device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(&format!("dgor.shader.{name}")),
        source: wgpu::ShaderSource::Wgsl(Cow::Borrowed(src)),
    })
}

impl Kernels {
    /// Compiles every shader and pipeline (the slow part of creating a Refiner).
    pub fn new(device: &wgpu::Device) -> Self {
        use Slot::*;
        let layouts = Layouts {
            layer: layout(
                device,
                "dgor.bgl.layer",
                &[
                    (0, Uniform),
                    (1, Read),
                    (2, Read),
                    (3, ReadWrite),
                    (4, Read),
                ],
            ),
            reduce_buffers: layout(
                device,
                "dgor.bgl.reduce_buffers",
                &[
                    (0, Uniform),
                    (1, ReadWrite),
                    (2, ReadWrite),
                    (3, Read),
                    (4, Read),
                ],
            ),
            reduce_textures: layout(
                device,
                "dgor.bgl.reduce_textures",
                &[
                    (0, Uniform),
                    (1, ReadWrite),
                    (2, ReadWrite),
                    (5, Texture),
                    (6, Texture),
                ],
            ),
            pack_buffers: layout(
                device,
                "dgor.bgl.pack_buffers",
                &[
                    (0, Uniform),
                    (1, Read),
                    (2, Texture),
                    (3, ReadWrite),
                    (4, Read),
                    (5, Read),
                ],
            ),
            pack_textures: layout(
                device,
                "dgor.bgl.pack_textures",
                &[
                    (0, Uniform),
                    (1, Read),
                    (2, Texture),
                    (3, ReadWrite),
                    (6, Texture),
                    (7, Texture),
                ],
            ),
            position: layout(device, "dgor.bgl.position", &[(0, Uniform), (1, ReadWrite)]),
            fuse: layout(
                device,
                "dgor.bgl.fuse",
                &[
                    (0, Uniform),
                    (1, Read),
                    (2, Read),
                    (3, Read),
                    (4, StoreR32),
                    (5, StoreR32),
                    (6, StoreR32),
                ],
            ),
            downsample: layout(
                device,
                "dgor.bgl.downsample",
                &[(0, Uniform), (1, Read), (2, ReadWrite)],
            ),
            fuse_upsampled: layout(
                device,
                "dgor.bgl.fuse_upsampled",
                &[
                    (0, Uniform),
                    (1, Read),
                    (2, Read),
                    (3, Read),
                    (4, StoreR32),
                    (5, StoreR32),
                    (6, StoreR32),
                    (7, Read),
                ],
            ),
        };
        let conv = module(device, "conv3x3", source::CONV3X3);
        let deconv = module(device, "deconv4x4", source::DECONV4X4);
        let reduce = module(device, "reduce", source::REDUCE);
        let pack = module(device, "pack", source::PACK);
        let position = module(device, "position", source::POSITION);
        let fuse = module(device, "fuse", source::FUSE);
        let resample = module(device, "resample", source::RESAMPLE);
        let l = &layouts;
        let mut pipelines = vec![
            (
                Kernel::ReducePartialBuffers,
                pipeline(device, &reduce, &l.reduce_buffers, "partial_sums_buffers"),
            ),
            (
                Kernel::ReducePartialTextures,
                pipeline(device, &reduce, &l.reduce_textures, "partial_sums_textures"),
            ),
            (
                Kernel::ReduceFinishBuffers,
                pipeline(device, &reduce, &l.reduce_buffers, "finish_means"),
            ),
            (
                Kernel::ReduceFinishTextures,
                pipeline(device, &reduce, &l.reduce_textures, "finish_means"),
            ),
            (
                Kernel::PackBuffers,
                pipeline(device, &pack, &l.pack_buffers, "pack_frame_buffers"),
            ),
            (
                Kernel::PackTextures,
                pipeline(device, &pack, &l.pack_textures, "pack_frame_textures"),
            ),
            (
                Kernel::Position,
                pipeline(device, &position, &l.position, "position_tables"),
            ),
            (
                Kernel::Conv3x3,
                pipeline(device, &conv, &l.layer, "conv3x3"),
            ),
            (
                Kernel::Conv3x3OpmInput,
                pipeline(device, &conv, &l.layer, "conv3x3_opm_input"),
            ),
            (
                Kernel::Conv3x3MaskHead,
                pipeline(device, &conv, &l.layer, "conv3x3_mask_head"),
            ),
            (
                Kernel::Deconv4x4,
                pipeline(device, &deconv, &l.layer, "deconv4x4"),
            ),
            (Kernel::Fuse, pipeline(device, &fuse, &l.fuse, "fuse")),
            (
                Kernel::DownsampleFrame,
                pipeline(device, &resample, &l.downsample, "downsample_frame"),
            ),
            (
                Kernel::FuseUpsampled,
                pipeline(device, &resample, &l.fuse_upsampled, "fuse_upsampled"),
            ),
        ];
        let tiled = supports_tiled(device);
        if tiled {
            let conv_tiled = module(device, "conv3x3_tiled", source::CONV3X3_TILED);
            pipelines.push((
                Kernel::Conv3x3Tiled,
                pipeline(device, &conv_tiled, &l.layer, "conv3x3_tiled"),
            ));
            pipelines.push((
                Kernel::Conv3x3TiledOpmInput,
                pipeline(device, &conv_tiled, &l.layer, "conv3x3_tiled_opm_input"),
            ));
            pipelines.push((
                Kernel::Conv3x3Tiled16,
                pipeline(device, &conv_tiled, &l.layer, "conv3x3_tiled16"),
            ));
            pipelines.push((
                Kernel::Conv3x3Tiled16OpmInput,
                pipeline(device, &conv_tiled, &l.layer, "conv3x3_tiled16_opm_input"),
            ));
            let winograd = module(device, "conv3x3_winograd", source::CONV3X3_WINOGRAD);
            for (kernel, entry) in [
                (Kernel::WinogradInput, "winograd_input"),
                (Kernel::WinogradGemm32, "winograd_gemm32"),
                (Kernel::WinogradOutput, "winograd_output"),
            ] {
                pipelines.push((kernel, pipeline(device, &winograd, &l.layer, entry)));
            }
        }
        Self {
            layouts,
            pipelines,
            tiled,
        }
    }

    /// True when the tiled convolution was compiled (see [`supports_tiled`]).
    pub fn has_tiled(&self) -> bool {
        self.tiled
    }

    /// The pipeline for a kernel.
    pub fn pipeline(&self, kernel: Kernel) -> &wgpu::ComputePipeline {
        &self
            .pipelines
            .iter()
            .find(|(k, _)| *k == kernel)
            .expect("every kernel has a pipeline")
            .1
    }
}
