//! The convolution algorithm a plan runs its layers with, as a host asks for it and as it
//! resolves on a device (src/gpu/selection.rs turns it into each layer's kernel).

use crate::gpu::subgroups::Unsupported;
use crate::{Error, Result};

/// How the OPM's wide 3×3 convolutions are computed (the small DRM layers always run direct).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum ConvAlgorithm {
    /// The fastest variant the device supports: [`ConvAlgorithm::Winograd`] where the device
    /// has subgroups of at least 8 lanes (measured fastest on lavapipe, docs/PERFORMANCE.md),
    /// else [`ConvAlgorithm::Direct`].
    #[default]
    Auto,
    /// conv3x3.wgsl: 4 pixels × 4 output channels per invocation; the reference variant.
    Direct,
    /// conv3x3_tiled.wgsl: 2×2 pixels × 16 output channels per invocation, weights shared
    /// through subgroup broadcasts (the DRM's 3×3 layers too, their last pair padded); the
    /// DRM's transposed convolutions with deconv4x4_tiled.wgsl (four 2×2 output blocks × 8
    /// channels). Needs `Features::SUBGROUP` with subgroups of ≥ 8 lanes.
    Tiled,
    /// Winograd F(6×6, 3×3) in three passes (winograd_input.wgsl, winograd_gemm.wgsl,
    /// winograd_output.wgsl) for the OPM's stride-1 layers whose channels allow it (blocks 1–4:
    /// `cout` a multiple of 32); the other layers run
    /// [`ConvAlgorithm::Tiled`]. A fifth of the multiplies; same device needs as `Tiled`.
    Winograd,
    /// OPM blocks 1–5 as implicit GEMMs on cooperative matrices (conv3x3_coop.wgsl: tensor
    /// cores on NVIDIA, AMD RDNA3 and Intel Arc), f16 in and f32 sums; the other layers as
    /// `Tiled`. Needs `Precision::F16`, a device with `COOPERATIVE_MATRIX_FEATURES` and
    /// `RefinerOptions::cooperative_tile`. `Auto` picks it for f16 on GPUs that have all three
    /// (not on CPU adapters, where it was measured slower than Winograd).
    Cooperative,
}

impl std::str::FromStr for ConvAlgorithm {
    type Err = Error;

    /// `auto`, `direct`, `tiled`, `winograd` or `cooperative` (the command line's spelling).
    fn from_str(text: &str) -> Result<Self> {
        match text.trim().to_ascii_lowercase().as_str() {
            "auto" => Ok(Self::Auto),
            "direct" => Ok(Self::Direct),
            "tiled" => Ok(Self::Tiled),
            "winograd" => Ok(Self::Winograd),
            "cooperative" => Ok(Self::Cooperative),
            other => Err(Error::InvalidInput(format!(
                "convolution variant {other:?}: expected auto, direct, tiled, winograd or cooperative"
            ))),
        }
    }
}

impl ConvAlgorithm {
    /// The variant a plan runs on a device (never `Auto`), or why the device cannot run it.
    pub(crate) fn resolve(self, subgroups: std::result::Result<(), Unsupported>) -> Result<Self> {
        match (self, subgroups) {
            (Self::Auto, Ok(())) => Ok(Self::Winograd),
            (Self::Auto, Err(_)) => Ok(Self::Direct),
            (Self::Tiled | Self::Winograd | Self::Cooperative, Err(why)) => {
                Err(Error::DeviceLimit(format!(
                    "ConvAlgorithm::{self:?} needs subgroups of at least 8 lanes: {why}"
                )))
            }
            (other, _) => Ok(other),
        }
    }
}
