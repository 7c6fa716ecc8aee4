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
pub mod fill_fit;
pub mod fuse;
mod layouts;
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

use layouts::pipeline_layouts;
pub use layouts::{LayoutKind, Layouts, PARAMS_BINDING_SIZE};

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
    /// fill_fit.wgsl `fill_partials` (fill alignment, docs/MODEL.md §4.4).
    FillPartials,
    /// fill_fit.wgsl `fill_partials_upsampled` (half-resolution mode).
    FillPartialsUpsampled,
    /// fill_fit.wgsl `finish_fill`.
    FillFinish,
    /// fill_fit.wgsl `finish_fill` (layout of the half-resolution mode's bindings).
    FillFinishUpsampled,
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
pub const FAMILIES: [&[Family]; 12] = [
    &[reduce::FAMILY],
    &[fill_fit::FAMILY],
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
