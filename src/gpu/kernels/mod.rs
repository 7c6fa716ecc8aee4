//! The compiled kernels: one module per kernel family, one pipeline table, built once per
//! Refiner.
//!
//! A family module owns its shader variants (its [`Family`] rows: a file of shaders/, the
//! defines it is assembled with, its entry points), its uniform struct, its workgroup maths
//! and, for convolutions, its weight packing and the rule for which layers it can run. A
//! module's WGSL is assembled by [`compose`] from the embedded file and what it `#import`s
//! (shaders/common.wgsl in every one), with the row's defines and, for the families that read
//! storage through shaders/storage.wgsl, `STORAGE_U64` where the kernels use 64-bit words
//! ([`StorageWords`]). Adding a variant is a row in its family's module and a [`Kernel`].

pub mod compose;
pub mod coop;
pub mod deconv;
pub mod deconv_tiled;
pub mod direct;
pub mod fuse;
pub mod pack;
pub mod position;
pub mod reduce;
pub mod resample;
pub mod storage;
pub mod tiled;
pub mod winograd;

#[cfg(test)]
mod tests;

use crate::gpu::subgroups::Subgroups;
use std::borrow::Cow;

use std::collections::HashMap;
pub use storage::Halves;
use storage::StorageWords;

/// Which pipeline a dispatch uses (each is one [`EntryPoint`] of one [`Family`]).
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
    /// reduce.wgsl `align_partials_buffers` (depth alignment, docs/MODEL.md §2 step 3b).
    AlignPartialBuffers,
    /// reduce.wgsl `align_partials_textures`.
    AlignPartialTextures,
    /// reduce.wgsl `finish_align` (layout of the buffer inputs).
    AlignFinishBuffers,
    /// reduce.wgsl `finish_align` (layout of the texture inputs).
    AlignFinishTextures,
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
    /// conv3x3.wgsl `conv3x3_mask_head` (assembled with `MASK_HEAD`).
    Conv3x3MaskHead,
    /// conv3x3.wgsl `conv3x3_narrow` (stride 1, one output channel group: the DRM head).
    Conv3x3Narrow,
    /// deconv4x4.wgsl.
    Deconv4x4,
    /// fuse.wgsl.
    Fuse,
    /// conv3x3_tiled.wgsl `conv3x3_tiled16` (16 output channels per invocation; needs subgroups
    /// of at least 8 lanes).
    Conv3x3Tiled16,
    /// conv3x3_tiled.wgsl `conv3x3_tiled16_opm_input` (assembled with `OPM_INPUT`).
    Conv3x3Tiled16OpmInput,
    /// conv3x3_tiled.wgsl `conv3x3_tiled16_opm_input_paired` (assembled with `OPM_INPUT` and
    /// `PIXEL_PAIRS`: the same, writing its output in pixel pairs for a Winograd block 1).
    Conv3x3Tiled16OpmInputPaired,
    /// conv3x3_tiled.wgsl `conv3x3_tiled16_stride2` (the DRM's 12-channel stride-2 layers).
    Conv3x3Tiled16Stride2,
    /// conv3x3_tiled_head.wgsl `conv3x3_tiled_head` (stride 1, 2 output channels: the DRM head).
    Conv3x3TiledHead,
    /// deconv4x4_tiled.wgsl `deconv4x4_tiled` (8 output channels per invocation; needs
    /// subgroups of at least 8 lanes).
    Deconv4x4Tiled,
    /// deconv4x4_tiled.wgsl `deconv4x4_tiled12` (assembled with `CHANNELS_12`: a layer of 3
    /// output channel groups, all 12 channels per invocation: the DRM's conv5).
    Deconv4x4Tiled12,
    /// winograd_input.wgsl `winograd_input` (input tiles to the transformed domain).
    WinogradInput,
    /// winograd_input.wgsl `winograd_input_paired` (assembled with `PIXEL_PAIRS`: the same,
    /// reading a tensor in pixel pairs, the output of a Winograd layer or of the tiled block 0).
    WinogradInputPaired,
    /// winograd_gemm.wgsl `winograd_gemm32` (needs subgroups of at least 8 lanes).
    WinogradGemm32,
    /// winograd_gemm.wgsl `winograd_gemm64` (64 output channels per invocation; layers with
    /// `cout` a multiple of 64).
    WinogradGemm64,
    /// winograd_output.wgsl `winograd_output` (back to pixels, bias, LeakyReLU).
    WinogradOutput,
    /// winograd_output.wgsl `winograd_output_paired` (assembled with `PIXEL_PAIRS`: the same,
    /// writing the tensor in pixel pairs for a Winograd layer next).
    WinogradOutputPaired,
    /// conv3x3_coop.wgsl at tile edge 8 (cooperative matrices, f16 tensors: OPM blocks 1–5
    /// under `ConvAlgorithm::Cooperative`).
    Conv3x3Coop8,
    /// conv3x3_coop.wgsl at tile edge 16 (assembled with `TILE_16`).
    Conv3x3Coop16,
    /// resample.wgsl `downsample_frame` (half-resolution mode).
    DownsampleFrame,
    /// resample.wgsl `fuse_upsampled` (half-resolution mode).
    FuseUpsampled,
}

impl Kernel {
    /// How many kernels there are (the pipeline table's length).
    const COUNT: usize = Kernel::FuseUpsampled as usize + 1;

    /// The activation bindings its family's shader can take in f16 ([`Family::halves`]).
    pub fn accepted_halves(self) -> Halves {
        families()
            .find(|f| f.entry_points.iter().any(|e| e.kernel == self))
            .map_or(Halves::NONE, |f| f.halves)
    }

    /// The variant of an input-reading kernel for texture or buffer maps.
    pub fn for_inputs(self, textures: bool) -> Self {
        match (self, textures) {
            (Kernel::ReducePartialBuffers, true) => Kernel::ReducePartialTextures,
            (Kernel::ReduceFinishBuffers, true) => Kernel::ReduceFinishTextures,
            (Kernel::AlignPartialBuffers, true) => Kernel::AlignPartialTextures,
            (Kernel::AlignFinishBuffers, true) => Kernel::AlignFinishTextures,
            (Kernel::PackBuffers, true) => Kernel::PackTextures,
            (other, _) => other,
        }
    }
}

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
    /// [`Layouts::fuse`].
    Fuse,
    /// [`Layouts::downsample`].
    Downsample,
    /// [`Layouts::fuse_upsampled`].
    FuseUpsampled,
}

impl LayoutKind {
    /// Every kind, in declaration order (`kind as usize` indexes it).
    pub const ALL: [LayoutKind; 9] = [
        LayoutKind::Layer,
        LayoutKind::ReduceBuffers,
        LayoutKind::ReduceTextures,
        LayoutKind::PackBuffers,
        LayoutKind::PackTextures,
        LayoutKind::Position,
        LayoutKind::Fuse,
        LayoutKind::Downsample,
        LayoutKind::FuseUpsampled,
    ];
}

/// One pipeline of a family: the kernel, its WGSL entry point and its bind-group layout.
#[derive(Clone, Copy, Debug)]
pub struct EntryPoint {
    /// The kernel it implements.
    pub kernel: Kernel,
    /// The `@compute` function.
    pub name: &'static str,
    /// Its bindings.
    pub layout: LayoutKind,
}

/// One shader variant of a kernel family: a WGSL module and the pipelines built from it.
#[derive(Clone, Copy, Debug)]
pub struct Family {
    /// The shader file in shaders/ the module is assembled from ([`compose`]).
    pub file: &'static str,
    /// The defines it is assembled with (the variant: `PIXEL_PAIRS`, `MASK_HEAD`, …); empty
    /// for a file's only module.
    pub defines: &'static [&'static str],
    /// The file reads its storage through shaders/storage.wgsl, so the module is assembled with
    /// `STORAGE_U64` where the kernels use [`StorageWords::U64`]; the other families compile
    /// the same source whatever the word size.
    pub storage: bool,
    /// The activation bindings the module can take in f16: its source reads `INPUT_F16`,
    /// `OUTPUT_F16` and `EXTRA_F16` for these ([`Halves`]; every storage family, and the OPM
    /// head's input).
    pub halves: Halves,
    /// The module uses subgroup operations (compiled only where [`supports_tiled`] holds).
    pub needs_subgroups: bool,
    /// The module uses cooperative matrices and f16 (`COOPERATIVE_MATRIX_FEATURES`): compiled
    /// only as a half-precision variant ([`Kernels::add_half_variants`]), with its workgroup of
    /// one subgroup (`LANES`).
    pub cooperative: bool,
    /// Its pipelines.
    pub entry_points: &'static [EntryPoint],
}

/// The define that selects shaders/storage_u64.wgsl in shaders/storage.wgsl.
const STORAGE_U64: &str = "STORAGE_U64";

impl Family {
    /// The defines of the module for `words` (never `Auto`) and `halves` (within
    /// [`Family::halves`]): the row's, `STORAGE_U64` for a storage family on 64-bit words, and
    /// one per f16 binding.
    pub fn defines(&self, words: StorageWords, halves: Halves) -> Vec<&'static str> {
        assert!(
            halves.within(self.halves),
            "{} cannot take {halves:?} in f16",
            self.file
        );
        let u64 = self.storage && words == StorageWords::U64;
        let storage = u64.then_some(STORAGE_U64);
        let defines = self.defines.iter().copied().chain(storage);
        defines.chain(halves.defines()).collect()
    }

    /// The assembled WGSL of the module for `words` and `halves`.
    pub fn source(&self, words: StorageWords, halves: Halves) -> String {
        compose::compose(
            self.file.trim_end_matches(".wgsl"),
            &self.defines(words, halves),
        )
    }

    /// The module's label: `dgor.shader.<file>` and its defines in lower case, dot-separated
    /// (`dgor.shader.winograd_output.pixel_pairs.storage_u64.output_f16`).
    pub fn label(&self, words: StorageWords, halves: Halves) -> String {
        let name = self.file.trim_end_matches(".wgsl");
        let defines = self.defines(words, halves);
        let variant = defines.iter().map(|d| format!(".{}", d.to_lowercase()));
        format!("dgor.shader.{name}{}", variant.collect::<String>())
    }

    /// The word sizes the module is assembled for: both for a storage family, else one.
    #[cfg(test)]
    pub fn word_sizes(&self) -> &'static [StorageWords] {
        match self.storage {
            true => &[StorageWords::F32, StorageWords::U64],
            false => &[StorageWords::F32],
        }
    }
}

/// Every shader variant of the engine, family module by family module, in compilation order.
pub const FAMILIES: [&[Family]; 11] = [
    &[reduce::FAMILY],
    &[pack::FAMILY],
    &[position::FAMILY],
    direct::FAMILIES,
    &[deconv::FAMILY],
    &[fuse::FAMILY],
    &[resample::FAMILY],
    tiled::FAMILIES,
    deconv_tiled::FAMILIES,
    winograd::FAMILIES,
    coop::FAMILIES,
];

/// Every row of [`FAMILIES`].
pub fn families() -> impl Iterator<Item = &'static Family> {
    FAMILIES.iter().flat_map(|rows| rows.iter())
}

/// Shader sources, assembled from the files embedded at compile time, so the binary needs no
/// files at run time.
pub mod source {
    #[cfg(test)]
    use super::Halves;

    /// Every module the engine can compile, labelled, for validation tests: each family row for
    /// each word size it is assembled for and each set of f16 bindings it accepts (the profiling
    /// side's FMA-peak kernel is `bench::FMA_PEAK_SOURCE`).
    #[cfg(test)]
    pub fn all() -> impl Iterator<Item = (String, String)> {
        super::families().flat_map(|f| {
            let halves: Vec<Halves> = (0..8u8)
                .map(|bits| Halves {
                    input: bits & 1 != 0,
                    output: bits & 2 != 0,
                    extra: bits & 4 != 0,
                })
                .filter(|h| h.within(f.halves))
                .collect();
            f.word_sizes().iter().flat_map(move |&words| {
                let halves = halves.clone();
                halves
                    .into_iter()
                    .map(move |h| (f.label(words, h), f.source(words, h)))
            })
        })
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
    /// fuse: params, stats, frame, scale_shift, three output storage textures.
    pub fuse: wgpu::BindGroupLayout,
    /// downsample: params, full-resolution frame, half-resolution frame.
    pub downsample: wgpu::BindGroupLayout,
    /// fuse_upsampled: fuse's bindings plus the half-resolution frame (7).
    pub fuse_upsampled: wgpu::BindGroupLayout,
}

impl Layouts {
    fn new(device: &wgpu::Device) -> Self {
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
            LayoutKind::Fuse => &self.fuse,
            LayoutKind::Downsample => &self.downsample,
            LayoutKind::FuseUpsampled => &self.fuse_upsampled,
        }
    }
}

/// All pipelines of the engine.
pub struct Kernels {
    /// The layouts the plan builds bind groups against.
    pub layouts: Layouts,
    /// Indexed by `Kernel as usize`; `None` only for subgroup kernels on devices without them.
    pipelines: Vec<Option<wgpu::ComputePipeline>>,
    /// The f16 variants a half-precision plan dispatches ([`Kernels::add_half_variants`]).
    half_pipelines: HashMap<(Kernel, Halves), wgpu::ComputePipeline>,
    /// One per [`LayoutKind`], for variants compiled later.
    pipeline_layouts: Vec<wgpu::PipelineLayout>,
    subgroups: Subgroups,
    storage_words: StorageWords,
}

/// True when `device` can run the subgroup families (conv3x3_tiled*.wgsl, winograd_*.wgsl,
/// deconv4x4_tiled.wgsl): subgroup operations whose every subgroup has at least 8 lanes, as the
/// adapter reports and the probe measures ([`Subgroups`]).
pub fn supports_tiled(device: &wgpu::Device, queue: &wgpu::Queue) -> bool {
    Subgroups::probe(device, queue).broadcast_kernels().is_ok()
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
fn pipeline_layouts(device: &wgpu::Device, layouts: &Layouts) -> Vec<wgpu::PipelineLayout> {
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

/// The shader module of `family` for `words` and `halves`, labelled.
fn module(
    device: &wgpu::Device,
    family: &Family,
    words: StorageWords,
    halves: Halves,
) -> wgpu::ShaderModule {
    device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(&family.label(words, halves)),
        source: wgpu::ShaderSource::Wgsl(Cow::Owned(family.source(words, halves))),
    })
}

fn pipeline(
    device: &wgpu::Device,
    module: &wgpu::ShaderModule,
    layout: &wgpu::PipelineLayout,
    entry: &str,
    halves: Halves,
    constants: &[(&str, f64)],
) -> wgpu::ComputePipeline {
    let variant: String = halves
        .defines()
        .map(|d| format!(".{}", d.to_lowercase()))
        .collect();
    let label = format!("dgor.pipeline.{entry}{variant}");
    device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(&label),
        layout: Some(layout),
        module,
        entry_point: Some(entry),
        compilation_options: wgpu::PipelineCompilationOptions {
            constants,
            ..Default::default()
        },
        cache: None,
    })
}

impl Kernels {
    /// Assembles and compiles every family row the device supports (the slow part of creating
    /// a Refiner), the storage families with `storage_words` (resolved: never `Auto`), the
    /// subgroup families only where `subgroups` allows them.
    pub fn new(device: &wgpu::Device, storage_words: StorageWords, subgroups: Subgroups) -> Self {
        let layouts = Layouts::new(device);
        let pipeline_layouts = pipeline_layouts(device, &layouts);
        let tiled = subgroups.broadcast_kernels().is_ok();
        let mut pipelines: Vec<Option<wgpu::ComputePipeline>> =
            (0..Kernel::COUNT).map(|_| None).collect();
        for family in families().filter(|f| (tiled || !f.needs_subgroups) && !f.cooperative) {
            let module = module(device, family, storage_words, Halves::NONE);
            for entry in family.entry_points {
                let layout = &pipeline_layouts[entry.layout as usize];
                pipelines[entry.kernel as usize] = Some(pipeline(
                    device,
                    &module,
                    layout,
                    entry.name,
                    Halves::NONE,
                    &[],
                ));
            }
        }
        Self {
            layouts,
            pipelines,
            half_pipelines: HashMap::new(),
            pipeline_layouts,
            subgroups,
            storage_words,
        }
    }

    /// Compiles the f16 variants among `variants` that are not compiled yet: each (kernel, the
    /// bindings it holds in f16) a half-precision plan dispatches (`selection::half_variants`).
    /// A kernel whose family cannot take those bindings in f16 is a bug in the selection.
    pub fn add_half_variants(&mut self, device: &wgpu::Device, variants: &[(Kernel, Halves)]) {
        for &(kernel, halves) in variants {
            if halves.is_none() || self.half_pipelines.contains_key(&(kernel, halves)) {
                continue;
            }
            let (family, entry) = families()
                .find_map(|f| {
                    let entry = f.entry_points.iter().find(|e| e.kernel == kernel)?;
                    Some((f, entry))
                })
                .expect("every kernel has a family row");
            let module = module(device, family, self.storage_words, halves);
            let layout = &self.pipeline_layouts[entry.layout as usize];
            // A cooperative workgroup is one subgroup (the selection runs it only where the
            // subgroup size is fixed).
            let lanes = [("LANES", f64::from(self.subgroups.reported_max))];
            let constants: &[(&str, f64)] = if family.cooperative { &lanes } else { &[] };
            let pipeline = pipeline(device, &module, layout, entry.name, halves, constants);
            self.half_pipelines.insert((kernel, halves), pipeline);
        }
    }

    /// The subgroup facts the families were chosen by.
    pub fn subgroups(&self) -> Subgroups {
        self.subgroups
    }

    /// The word size the storage-prelude families were compiled with (never `Auto`).
    pub fn storage_words(&self) -> StorageWords {
        self.storage_words
    }

    /// The pipeline for a kernel. Plans resolve their [`ConvAlgorithm`] against
    /// [`Kernels::subgroups`] before they dispatch anything, so every kernel a plan names was
    /// compiled.
    ///
    /// [`ConvAlgorithm`]: crate::ConvAlgorithm
    pub fn pipeline(&self, kernel: Kernel, halves: Halves) -> &wgpu::ComputePipeline {
        match halves.is_none() {
            true => self.pipelines[kernel as usize].as_ref(),
            false => self.half_pipelines.get(&(kernel, halves)),
        }
        .expect("plans dispatch only kernels the device compiled")
    }
}
