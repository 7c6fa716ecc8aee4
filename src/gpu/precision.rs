//! The precision of the network's activations and weights: what a host asks for, and what a
//! Refiner runs of it on its device and weights (docs/MODEL.md §8 states each one's tolerance).

use std::fmt;

use super::device::COOPERATIVE_MATRIX_FEATURES;
use super::kernels::{coop, Halves, Kernel};
use super::plan::ConvAlgorithm;
use super::selection;
use super::subgroups::Subgroups;
use crate::model::ModelConfig;
use crate::{Error, RefinerOptions, Result};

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
    /// kernels (`ConvAlgorithm` `Tiled`, `Winograd` or `Cooperative`) and a position map whose
    /// channels per axis are a multiple of 4; where either is missing a Refiner runs f32 and
    /// says why (`Refiner::precision_fallback`). Only `Cooperative` needs `SHADER_F16`.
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

/// What a Refiner runs for its options on its device and weights: the convolution algorithm
/// (never `Auto`), the precision, the cooperative tile edge, the f16 kernel variants to compile,
/// and why f32 runs where F16 was asked for.
#[derive(Clone, Debug)]
pub(crate) struct Resolved {
    pub conv: ConvAlgorithm,
    pub precision: Precision,
    pub cooperative_tile: u32,
    pub variants: Vec<(Kernel, Halves)>,
    pub fallback: Option<String>,
}

impl Resolved {
    /// Resolves `options` on `device` (created with `subgroups`) for weights of `config`.
    /// `Cooperative` fails where it cannot run (with f32, or without cooperative matrices);
    /// `Tiled` or `Winograd` without subgroups are left to the first frame's plan, which refuses
    /// them; `F16` falls back to f32, saying why, where no f16 kernels can run the network.
    pub fn new(
        options: &RefinerOptions,
        device: &wgpu::Device,
        subgroups: Subgroups,
        config: &ModelConfig,
    ) -> Result<Self> {
        let broadcasts = subgroups.broadcast_kernels();
        let cooperative = cooperative_tile(options.cooperative_tile, device);
        let gpu = device.adapter_info().device_type != wgpu::DeviceType::Cpu;
        let half = options.precision == Precision::F16;
        let conv = match options.conv_algorithm {
            ConvAlgorithm::Cooperative if !half => {
                return Err(Error::InvalidInput(
                    "ConvAlgorithm::Cooperative computes in f16: set Precision::F16".into(),
                ))
            }
            ConvAlgorithm::Cooperative => {
                if let Err(why) = &cooperative {
                    return Err(Error::DeviceLimit(format!(
                        "ConvAlgorithm::Cooperative: {why}"
                    )));
                }
                ConvAlgorithm::Cooperative.resolve(broadcasts)?
            }
            ConvAlgorithm::Auto if half && gpu && cooperative.is_ok() && broadcasts.is_ok() => {
                ConvAlgorithm::Cooperative
            }
            other => match other.resolve(broadcasts) {
                Ok(algorithm) => algorithm,
                // The plan of the first frame refuses it with this error, as it always has; no
                // f16 kernels are compiled for it.
                Err(e) => {
                    return Ok(Self {
                        conv: other,
                        precision: Precision::F32,
                        cooperative_tile: coop::TILE_EDGES[0],
                        variants: Vec::new(),
                        fallback: half.then(|| e.to_string()),
                    })
                }
            },
        };
        let tile = cooperative.unwrap_or(coop::TILE_EDGES[0]);
        let f32 = |fallback| Self {
            conv,
            precision: Precision::F32,
            cooperative_tile: tile,
            variants: Vec::new(),
            fallback,
        };
        if !half {
            return Ok(f32(None));
        }
        Ok(match selection::half_precision(conv, tile, config) {
            Ok(variants) => Self {
                conv,
                precision: Precision::F16,
                cooperative_tile: tile,
                variants,
                fallback: None,
            },
            Err(why) => f32(Some(why)),
        })
    }
}

/// The cooperative tile edge the host gave, if `device` can run the cooperative kernels at it,
/// or why not.
fn cooperative_tile(tile: Option<u32>, device: &wgpu::Device) -> std::result::Result<u32, String> {
    let tile = tile.ok_or(
        "RefinerOptions::cooperative_tile is not set (gpu::cooperative_tile reads it from the adapter)",
    )?;
    if !device.features().contains(COOPERATIVE_MATRIX_FEATURES) {
        return Err("the device was created without COOPERATIVE_MATRIX_FEATURES".into());
    }
    let edges = coop::runnable_edges(&device.adapter_info(), &[tile])?;
    match edges.contains(&tile) {
        true => Ok(tile),
        false => Err(format!(
            "tile edge {tile} is not one of {:?}",
            coop::TILE_EDGES
        )),
    }
}
