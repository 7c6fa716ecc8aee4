//! The precision of the network's activations and weights: what a host asks for, and what a
//! Refiner runs of it on its device and weights (docs/MODEL.md §8 states each one's tolerance).

use std::fmt;

/// How the OPM stores its activations and weights (docs/MODEL.md §8). Ordered by how much
/// is f16 (`F32 < F16`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Precision {
    /// Everything in f32: the contract, and the default.
    #[default]
    F32,
    /// The OPM's activations between its layers in f16 (two `pack2x16float` words per 4
    /// channels, half the bytes of f32) and its convolution weights rounded to f16 after
    /// BatchNorm is folded in f32; every product is summed in f32, and the preprocessing, the
    /// depth fit, the DRM, the heads' outputs and the fusion stay f32. It needs the subgroup
    /// kernels (`ConvAlgorithm::Tiled` or `Winograd`) and a position map whose channels per axis
    /// are a multiple of 4; where either is missing a Refiner runs f32 and says why
    /// ([`crate::Refiner::precision_fallback`]). It needs no `Features::SHADER_F16`.
    F16,
}

impl fmt::Display for Precision {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Precision::F32 => "f32",
            Precision::F16 => "f16",
        })
    }
}
