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
    /// Every shader with its file name, for validation tests.
    pub const ALL: [(&str, &str); 6] = [
        ("conv3x3.wgsl", CONV3X3),
        ("deconv4x4.wgsl", DECONV4X4),
        ("reduce.wgsl", REDUCE),
        ("pack.wgsl", PACK),
        ("position.wgsl", POSITION),
        ("fuse.wgsl", FUSE),
    ];
}

/// Which pipeline a dispatch uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kernel {
    /// reduce.wgsl `partial_sums`.
    ReducePartial,
    /// reduce.wgsl `finish_means`.
    ReduceFinish,
    /// pack.wgsl.
    Pack,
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
}

#[derive(Clone, Copy)]
enum Slot {
    Uniform,
    Read,
    ReadWrite,
}

/// Bind-group layouts, one per binding shape; binding 0 is always the dynamic-offset uniform.
pub struct Layouts {
    /// conv3x3 and deconv4x4: params, weights, input, output, extra (position or skip).
    pub layer: wgpu::BindGroupLayout,
    /// reduce: params, disparity, depth, partials, stats.
    pub reduce: wgpu::BindGroupLayout,
    /// pack: params, stats, rgb, disparity, depth, frame.
    pub pack: wgpu::BindGroupLayout,
    /// position: params, table.
    pub position: wgpu::BindGroupLayout,
    /// fuse: params, stats, frame, scale_shift, outputs.
    pub fuse: wgpu::BindGroupLayout,
}

/// All pipelines of the engine.
pub struct Kernels {
    /// The layouts the plan builds bind groups against.
    pub layouts: Layouts,
    reduce_partial: wgpu::ComputePipeline,
    reduce_finish: wgpu::ComputePipeline,
    pack: wgpu::ComputePipeline,
    position: wgpu::ComputePipeline,
    conv3x3: wgpu::ComputePipeline,
    conv3x3_opm_input: wgpu::ComputePipeline,
    conv3x3_mask_head: wgpu::ComputePipeline,
    deconv4x4: wgpu::ComputePipeline,
    fuse: wgpu::ComputePipeline,
}

/// Bytes of the largest uniform struct; every slot binds this much.
pub const PARAMS_BINDING_SIZE: u64 = 64;

fn layout(device: &wgpu::Device, label: &str, slots: &[Slot]) -> wgpu::BindGroupLayout {
    let entries: Vec<_> = slots
        .iter()
        .enumerate()
        .map(|(i, slot)| wgpu::BindGroupLayoutEntry {
            binding: i as u32,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: match slot {
                    Slot::Uniform => wgpu::BufferBindingType::Uniform,
                    Slot::Read => wgpu::BufferBindingType::Storage { read_only: true },
                    Slot::ReadWrite => wgpu::BufferBindingType::Storage { read_only: false },
                },
                has_dynamic_offset: matches!(slot, Slot::Uniform),
                min_binding_size: None,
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
                &[Uniform, Read, Read, ReadWrite, Read],
            ),
            reduce: layout(
                device,
                "dgor.bgl.reduce",
                &[Uniform, Read, Read, ReadWrite, ReadWrite],
            ),
            pack: layout(
                device,
                "dgor.bgl.pack",
                &[Uniform, Read, Read, Read, Read, ReadWrite],
            ),
            position: layout(device, "dgor.bgl.position", &[Uniform, ReadWrite]),
            fuse: layout(
                device,
                "dgor.bgl.fuse",
                &[Uniform, Read, Read, Read, ReadWrite],
            ),
        };
        let conv = module(device, "conv3x3", source::CONV3X3);
        let deconv = module(device, "deconv4x4", source::DECONV4X4);
        let reduce = module(device, "reduce", source::REDUCE);
        let pack = module(device, "pack", source::PACK);
        let position = module(device, "position", source::POSITION);
        let fuse = module(device, "fuse", source::FUSE);
        Self {
            reduce_partial: pipeline(device, &reduce, &layouts.reduce, "partial_sums"),
            reduce_finish: pipeline(device, &reduce, &layouts.reduce, "finish_means"),
            pack: pipeline(device, &pack, &layouts.pack, "pack_frame"),
            position: pipeline(device, &position, &layouts.position, "position_tables"),
            conv3x3: pipeline(device, &conv, &layouts.layer, "conv3x3"),
            conv3x3_opm_input: pipeline(device, &conv, &layouts.layer, "conv3x3_opm_input"),
            conv3x3_mask_head: pipeline(device, &conv, &layouts.layer, "conv3x3_mask_head"),
            deconv4x4: pipeline(device, &deconv, &layouts.layer, "deconv4x4"),
            fuse: pipeline(device, &fuse, &layouts.fuse, "fuse"),
            layouts,
        }
    }

    /// The pipeline for a kernel.
    pub fn pipeline(&self, kernel: Kernel) -> &wgpu::ComputePipeline {
        match kernel {
            Kernel::ReducePartial => &self.reduce_partial,
            Kernel::ReduceFinish => &self.reduce_finish,
            Kernel::Pack => &self.pack,
            Kernel::Position => &self.position,
            Kernel::Conv3x3 => &self.conv3x3,
            Kernel::Conv3x3OpmInput => &self.conv3x3_opm_input,
            Kernel::Conv3x3MaskHead => &self.conv3x3_mask_head,
            Kernel::Deconv4x4 => &self.deconv4x4,
            Kernel::Fuse => &self.fuse,
        }
    }
}
