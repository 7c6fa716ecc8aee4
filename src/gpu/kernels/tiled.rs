//! The register-tiled 3×3 convolution (conv3x3_tiled.wgsl): 2×2 pixels × 8 or 16 output
//! channels per invocation, weights shared through subgroup broadcasts (ARCHITECTURE.md
//! "Kernels"). Runs the OPM layers that are not Winograd in `Tiled` and `Winograd` plans.

use super::pack::LaneMap;
use super::{EntryPoint, Family, Kernel, LayoutKind};
use crate::model::{LayerKind, LayerSpec};
use crate::weights::FoldedLayer;

/// conv3x3_tiled.wgsl (needs subgroups of at least 8 lanes).
pub const FAMILY: Family = Family {
    file: "conv3x3_tiled.wgsl",
    source: shader!(broadcast "conv3x3_tiled.wgsl"),
    needs_subgroups: true,
    entry_points: &[
        EntryPoint {
            kernel: Kernel::Conv3x3Tiled,
            name: "conv3x3_tiled",
            layout: LayoutKind::Layer,
        },
        EntryPoint {
            kernel: Kernel::Conv3x3TiledOpmInput,
            name: "conv3x3_tiled_opm_input",
            layout: LayoutKind::Layer,
        },
        EntryPoint {
            kernel: Kernel::Conv3x3Tiled16,
            name: "conv3x3_tiled16",
            layout: LayoutKind::Layer,
        },
        EntryPoint {
            kernel: Kernel::Conv3x3Tiled16OpmInput,
            name: "conv3x3_tiled16_opm_input",
            layout: LayoutKind::Layer,
        },
    ],
};

/// True when the tiled kernel can run `layer`: a 3×3 layer whose `cout` is a multiple of
/// [`OUT_CHANNELS`] (its weights are then packed for it too).
pub fn eligible(layer: &LayerSpec) -> bool {
    matches!(layer.kind, LayerKind::Conv3x3 { .. }) && layer.cout % OUT_CHANNELS == 0
}

/// True when a layer with `cout_groups` output groups runs the 16-channel entry points.
pub fn wide(cout_groups: u32) -> bool {
    cout_groups % 4 == 0
}

/// Workgroups of a tiled dispatch: 2×2 px × 8 channels (16 when `wide`) per invocation, 8×8
/// invocations.
pub fn workgroups(out_width: usize, rows: usize, cout_groups: u32, wide: bool) -> [u32; 3] {
    let pairs = cout_groups / 2;
    [
        out_width.div_ceil(2).div_ceil(8) as u32,
        rows.div_ceil(2).div_ceil(8) as u32,
        if wide { pairs / 2 } else { pairs },
    ]
}

/// Output channels one tiled-kernel invocation computes (conv3x3_tiled.wgsl).
pub const OUT_CHANNELS: usize = 8;

/// Weights for conv3x3_tiled.wgsl: `[pair][tap][g][lane 0..7] → vec4(input channels 4g … 4g+3)`
/// of output channel `8·pair + lane`. Only for 3×3 layers whose `cout` is a multiple of 8.
pub fn pack_weights(layer: &FoldedLayer, lanes: &LaneMap) -> Vec<[f32; 4]> {
    let spec = &layer.spec;
    assert!(
        matches!(spec.kind, LayerKind::Conv3x3 { .. }) && spec.cout % OUT_CHANNELS == 0,
        "tiled packing needs a 3×3 layer with cout a multiple of {OUT_CHANNELS}"
    );
    let (cin, cout) = (spec.cin, spec.cout);
    let cin_groups = lanes.len() / 4;
    let mut out = Vec::with_capacity(cout * 9 * cin_groups);
    for pair in 0..cout / OUT_CHANNELS {
        for k in 0..9 {
            for g in 0..cin_groups {
                for lane in 0..OUT_CHANNELS {
                    let o = pair * OUT_CHANNELS + lane;
                    let mut v = [0.0f32; 4];
                    for (i, slot) in v.iter_mut().enumerate() {
                        if let Some(c) = lanes[g * 4 + i] {
                            *slot = layer.weight[(o * cin + c) * 9 + k];
                        }
                    }
                    out.push(v);
                }
            }
        }
    }
    out
}
