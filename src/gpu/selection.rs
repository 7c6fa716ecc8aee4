//! Which kernel runs each layer of the network: the one place that decides, asked by the plan's
//! emitters (what to dispatch) and by weight packing (which layouts to upload).
//!
//! A layer's choice depends on the layer ([`LayerSpec`]), on what the device and the options
//! allow ([`Capabilities`]) and, for the pixel-pair layout, on its neighbours' choices, so
//! [`network_kernels`] decides a whole network at once. ARCHITECTURE.md "Kernel selection"
//! holds the table this module produces; a unit test keeps the two the same.

use super::kernels::{coop, deconv, deconv_tiled, direct, tiled, winograd, Halves, Kernel};
use super::plan::{ConvAlgorithm, Step};
use super::precision::Precision;
use crate::model::{opm_layers, LayerId, LayerKind, LayerSpec, ModelConfig};

#[cfg(test)]
mod tests;

/// What a plan may use: the convolution algorithm resolved against the device's subgroups
/// (never [`ConvAlgorithm::Auto`]) and the model settings the kernels depend on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Capabilities {
    /// `Direct`, `Tiled`, `Winograd` or `Cooperative` (`ConvAlgorithm::resolve`).
    pub algorithm: ConvAlgorithm,
    /// N, the position-map channels per axis (block 0's tiled kernel reads its position
    /// terms in groups of 4, so it needs a multiple of 4).
    pub position_channels_per_axis: usize,
    /// Where the OPM's activations live between its layers ([`half_precision`] says whether
    /// F16 can run).
    pub precision: Precision,
    /// The cooperative-matrix tile edge (8 or 16) under `Cooperative`.
    pub cooperative_tile: u32,
}

impl Capabilities {
    /// The subgroup families (tiled, Winograd, tiled deconv) may run.
    fn subgroup_kernels(self) -> bool {
        matches!(
            self.algorithm,
            ConvAlgorithm::Tiled | ConvAlgorithm::Winograd | ConvAlgorithm::Cooperative
        )
    }
}

/// Which packed copy of a layer's weights a kernel reads (gpu/weights.rs uploads each layout a
/// layer can be chosen with, [`weight_layouts`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum WeightLayout {
    /// conv3x3.wgsl's and deconv4x4.wgsl's (`direct::pack_weights`), packed for every layer.
    Direct,
    /// conv3x3_tiled.wgsl's 16-channel layout (`tiled::pack_weights`).
    Tiled,
    /// `conv3x3_tiled_head`'s 2-channel layout (`tiled::pack_head_weights`).
    TiledHead,
    /// deconv4x4_tiled.wgsl's (`deconv_tiled::pack_weights`).
    DeconvTiled,
    /// winograd_gemm.wgsl's transformed weights (`winograd::pack_weights`).
    Winograd,
    /// conv3x3_coop.wgsl's f16 `[tap][ci][co]` and two-part biases (`coop::pack_weights`).
    Coop,
}

impl WeightLayout {
    /// Every layout, in the order a layer's copies are packed.
    pub const ALL: [Self; 6] = [
        Self::Direct,
        Self::Tiled,
        Self::TiledHead,
        Self::DeconvTiled,
        Self::Winograd,
        Self::Coop,
    ];
}

/// How the workgroups of a single-pass kernel cover its output rows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Grid {
    /// `direct::workgroups`: 4 px × 4 channels per invocation.
    Direct,
    /// `direct::head_workgroups`: 4×4 px of one channel group per invocation.
    Head,
    /// `tiled::workgroups`: 2×2 px × 16 channels per invocation.
    Tiled,
    /// `deconv::workgroups`.
    Deconv,
    /// `deconv_tiled::workgroups`: 2-row blocks from an even row.
    DeconvTiled,
    /// `coop::workgroups`: E pixels × every channel per workgroup at tile edge E.
    Coop(u32),
}

impl Grid {
    /// The workgroups computing output rows `row0 .. row0 + rows` of a `width`-wide tensor of
    /// `cout_groups` channel groups.
    pub fn workgroups(self, width: usize, row0: usize, rows: usize, cout_groups: u32) -> [u32; 3] {
        match self {
            Self::Direct => direct::workgroups(width, rows, cout_groups),
            Self::Head => direct::head_workgroups(width, rows),
            Self::Tiled => tiled::workgroups(width, rows, cout_groups),
            Self::Deconv => deconv::workgroups(width, rows, cout_groups),
            Self::DeconvTiled => deconv_tiled::workgroups(width, row0, rows, cout_groups),
            Self::Coop(edge) => coop::workgroups(width, rows, edge),
        }
    }
}

/// The dispatches of one layer (per band and row chunk).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Passes {
    /// One kernel.
    Single {
        /// The pipeline.
        kernel: Kernel,
        /// Its workgroups.
        grid: Grid,
    },
    /// Winograd F(6×6, 3×3): per chunk of tile rows, the input transform, the GEMM and the
    /// output transform (`winograd::workgroups`).
    Winograd {
        /// `winograd_input` or, reading pixel pairs, `winograd_input_paired`.
        input: Kernel,
        /// `winograd_gemm32` or `winograd_gemm64`.
        gemm: Kernel,
        /// `winograd_output` or, writing pixel pairs, `winograd_output_paired`.
        output: Kernel,
    },
}

/// How one layer runs in a plan.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LayerKernel {
    /// Its dispatches.
    pub passes: Passes,
    /// The weights they read.
    pub weights: WeightLayout,
    /// The layer's input tensor is in pixel pairs (written so by the previous layer).
    pub pairs_in: bool,
    /// The layer writes its output in pixel pairs (the next layer reads them).
    pub pairs_out: bool,
    /// Which of its tensors are f16 (input, output, skip): under [`Precision::F16`] every OPM
    /// tensor between two layers, not the packed frame block 0 reads nor the M the head writes
    /// into it; the Winograd passes' transformed tiles stay f32 ([`LayerKernel::pass_halves`]).
    pub halves: Halves,
}

impl LayerKernel {
    fn single(kernel: Kernel, grid: Grid, weights: WeightLayout) -> Self {
        Self {
            passes: Passes::Single { kernel, grid },
            weights,
            pairs_in: false,
            pairs_out: false,
            halves: Halves::NONE,
        }
    }

    /// The f16 bindings of each of its dispatches, in [`LayerKernel::kernels`] order: the
    /// layer's own for one kernel; for Winograd the input transform's input and the output
    /// transform's output (the GEMM's V and M are f32).
    pub fn pass_halves(&self) -> Vec<Halves> {
        let h = self.halves;
        match self.passes {
            Passes::Single { .. } => vec![h],
            Passes::Winograd { .. } => vec![
                Halves {
                    input: h.input,
                    ..Halves::NONE
                },
                Halves::NONE,
                Halves {
                    output: h.output,
                    ..Halves::NONE
                },
            ],
        }
    }

    /// Each dispatch's kernel with its f16 bindings.
    pub fn variants(&self) -> Vec<(Kernel, Halves)> {
        self.kernels().into_iter().zip(self.pass_halves()).collect()
    }

    /// The layer runs as Winograd.
    pub fn is_winograd(&self) -> bool {
        matches!(self.passes, Passes::Winograd { .. })
    }

    /// The kernels it dispatches, in order.
    pub fn kernels(&self) -> Vec<Kernel> {
        match self.passes {
            Passes::Single { kernel, .. } => vec![kernel],
            Passes::Winograd {
                input,
                gemm,
                output,
            } => vec![input, gemm, output],
        }
    }
}

/// The kernel of one layer, pixel pairs aside (they depend on the neighbours:
/// [`network_kernels`]).
pub fn layer_kernel(spec: &LayerSpec, caps: Capabilities) -> LayerKernel {
    let mut kernel = kernel_of(spec, caps);
    if caps.precision == Precision::F16 {
        kernel.halves = activation_halves(spec.id);
    }
    kernel
}

/// Which tensors of layer `id` are f16 in a half-precision plan: the OPM's, between its layers.
fn activation_halves(id: LayerId) -> Halves {
    match id {
        LayerId::OpmBlock(0) => Halves::OUTPUT,
        LayerId::OpmBlock(_) => Halves::INPUT_OUTPUT,
        LayerId::OpmHead => Halves::INPUT,
        LayerId::Drm(_) => Halves::NONE,
    }
}

fn kernel_of(spec: &LayerSpec, caps: Capabilities) -> LayerKernel {
    use WeightLayout as W;
    let subgroups = caps.subgroup_kernels();
    let cout_groups = spec.cout.div_ceil(4) as u32;
    match (spec.id, spec.kind) {
        // Block 0 reads the packed frame and the position tables where they lie, which only the
        // direct and tiled kernels do; its position groups must each lie in one table.
        (LayerId::OpmBlock(0), _) => {
            match subgroups && tiled::eligible(spec) && caps.position_channels_per_axis % 4 == 0 {
                true => LayerKernel::single(Kernel::Conv3x3Tiled16OpmInput, Grid::Tiled, W::Tiled),
                false => LayerKernel::single(Kernel::Conv3x3OpmInput, Grid::Direct, W::Direct),
            }
        }
        (LayerId::OpmHead, _) => {
            LayerKernel::single(Kernel::Conv3x3MaskHead, Grid::Head, W::Direct)
        }
        // Cooperative matrices take f16 operands: only a half-precision plan runs them.
        (LayerId::OpmBlock(_), _)
            if caps.algorithm == ConvAlgorithm::Cooperative
                && caps.precision == Precision::F16
                && coop::eligible(spec, caps.cooperative_tile) =>
        {
            let edge = caps.cooperative_tile;
            LayerKernel::single(coop::kernel(edge), Grid::Coop(edge), W::Coop)
        }
        (LayerId::OpmBlock(_), _)
            if caps.algorithm == ConvAlgorithm::Winograd && winograd::eligible(spec, true) =>
        {
            LayerKernel {
                passes: Passes::Winograd {
                    input: Kernel::WinogradInput,
                    gemm: winograd::gemm_kernel(cout_groups),
                    output: Kernel::WinogradOutput,
                },
                weights: W::Winograd,
                pairs_in: false,
                pairs_out: false,
                halves: Halves::NONE,
            }
        }
        (LayerId::OpmBlock(_), _) if subgroups && tiled::eligible(spec) => {
            LayerKernel::single(tiled::kernel(1), Grid::Tiled, W::Tiled)
        }
        (LayerId::OpmBlock(_), _) => LayerKernel::single(Kernel::Conv3x3, Grid::Direct, W::Direct),
        // The DRM: every layer tiled where subgroups allow (the 3×3 layers' last pair padded),
        // the head (2 channels, 4×4 px per invocation) on its own entry points.
        (LayerId::Drm(_), LayerKind::Deconv4x4) => match subgroups {
            true => LayerKernel::single(
                deconv_tiled::kernel(cout_groups),
                Grid::DeconvTiled,
                W::DeconvTiled,
            ),
            false => LayerKernel::single(Kernel::Deconv4x4, Grid::Deconv, W::Direct),
        },
        (LayerId::Drm(_), LayerKind::Conv3x3 { stride: 1 }) if cout_groups == 1 => {
            match subgroups && tiled::head_eligible(spec) {
                true => LayerKernel::single(Kernel::Conv3x3TiledHead, Grid::Head, W::TiledHead),
                false => LayerKernel::single(Kernel::Conv3x3Narrow, Grid::Head, W::Direct),
            }
        }
        (LayerId::Drm(_), LayerKind::Conv3x3 { stride }) => match subgroups {
            true => LayerKernel::single(tiled::kernel(stride as u32), Grid::Tiled, W::Tiled),
            false => LayerKernel::single(Kernel::Conv3x3, Grid::Direct, W::Direct),
        },
    }
}

/// The kernels of a network's layers (the OPM's or the DRM's, in order), with the pixel-pair
/// layout between them: a layer writes pairs where the next runs as Winograd and it can write
/// them (a Winograd layer, or block 0 on the tiled kernel); only `winograd_input_paired` reads
/// them (ARCHITECTURE.md "Winograd").
pub fn network_kernels(specs: &[LayerSpec], caps: Capabilities) -> Vec<LayerKernel> {
    let mut kernels: Vec<_> = specs.iter().map(|s| layer_kernel(s, caps)).collect();
    for l in 0..kernels.len() {
        let next_winograd = kernels.get(l + 1).is_some_and(LayerKernel::is_winograd);
        let this = &mut kernels[l];
        let can_write = match &mut this.passes {
            Passes::Winograd { output, .. } if next_winograd => {
                *output = Kernel::WinogradOutputPaired;
                true
            }
            Passes::Single { kernel, .. }
                if next_winograd && *kernel == Kernel::Conv3x3Tiled16OpmInput =>
            {
                *kernel = Kernel::Conv3x3Tiled16OpmInputPaired;
                true
            }
            _ => false,
        };
        this.pairs_out = can_write;
        if let Some(next) = kernels.get_mut(l + 1).filter(|_| can_write) {
            next.pairs_in = true;
            if let Passes::Winograd { input, .. } = &mut next.passes {
                *input = Kernel::WinogradInputPaired;
            }
        }
    }
    kernels
}

/// Every weight layout some plan may run `spec` with (the direct one always: `Direct` plans),
/// in [`WeightLayout::ALL`] order: what gpu/weights.rs packs for the layer.
pub fn weight_layouts(spec: &LayerSpec, position_channels_per_axis: usize) -> Vec<WeightLayout> {
    let chosen: Vec<WeightLayout> = [
        ConvAlgorithm::Direct,
        ConvAlgorithm::Tiled,
        ConvAlgorithm::Winograd,
        ConvAlgorithm::Cooperative,
    ]
    .into_iter()
    .map(|algorithm| {
        // The cooperative kernel's layout is the same at both edges.
        let caps = Capabilities {
            algorithm,
            position_channels_per_axis,
            precision: match algorithm {
                ConvAlgorithm::Cooperative => Precision::F16,
                _ => Precision::F32,
            },
            cooperative_tile: coop::TILE_EDGES[0],
        };
        layer_kernel(spec, caps).weights
    })
    .collect();
    WeightLayout::ALL
        .into_iter()
        .filter(|w| *w == WeightLayout::Direct || chosen.contains(w))
        .collect()
}

/// Whether the OPM of a checkpoint of `config` can run in f16 on `algorithm` (resolved): the
/// kernel variants a half-precision plan then dispatches (each kernel with its f16 bindings,
/// for `Kernels::add_half_variants`), or why it cannot, in one line. Every layer must run on a
/// kernel whose shader takes its tensors in f16: the subgroup families, and the OPM head.
pub fn half_precision(
    algorithm: ConvAlgorithm,
    cooperative_tile: u32,
    config: &ModelConfig,
) -> Result<Vec<(Kernel, Halves)>, String> {
    if algorithm == ConvAlgorithm::Direct {
        return Err(
            "the direct kernels (no subgroup kernels on this device or by option) are f32 only"
                .into(),
        );
    }
    let caps = Capabilities {
        algorithm,
        position_channels_per_axis: config.position_channels_per_axis,
        precision: Precision::F16,
        cooperative_tile,
    };
    let mut variants = Vec::new();
    for (spec, kernel) in opm_layers(config)
        .iter()
        .zip(network_kernels(&opm_layers(config), caps))
    {
        for (k, halves) in kernel.variants() {
            if !halves.within(k.accepted_halves()) {
                return Err(format!(
                    "{} runs on {k:?}, which has no f16 variant",
                    Step::Layer(spec.id).name()
                ));
            }
            if !halves.is_none() && !variants.contains(&(k, halves)) {
                variants.push((k, halves));
            }
        }
    }
    Ok(variants)
}
