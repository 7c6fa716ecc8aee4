//! The register-tiled 3×3 convolution (conv3x3_tiled.wgsl): 2×2 pixels × 8 or 16 output
//! channels per invocation, weights shared through subgroup broadcasts (ARCHITECTURE.md
//! "Kernels"). Runs the OPM layers that are not Winograd, and the DRM's 3×3 layers (stride 1
//! and 2), in `Tiled` and `Winograd` plans.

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
            kernel: Kernel::Conv3x3TiledStride2,
            name: "conv3x3_tiled_stride2",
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

/// True when the tiled kernel runs OPM layer `layer`: a 3×3 layer whose `cout` is a multiple
/// of [`OUT_CHANNELS`] (its weights are then packed for it too). The DRM's 3×3 layers run it
/// with their last output-channel pair padded (any `cout`).
pub fn eligible(layer: &LayerSpec) -> bool {
    matches!(layer.kind, LayerKind::Conv3x3 { .. }) && layer.cout % OUT_CHANNELS == 0
}

/// The entry point for a generic (not OPM-input) layer of `stride` with 8 output channels per
/// invocation.
pub fn kernel(stride: u32) -> Kernel {
    match stride {
        2 => Kernel::Conv3x3TiledStride2,
        _ => Kernel::Conv3x3Tiled,
    }
}

/// True when a layer with `cout_groups` output groups runs the 16-channel entry points.
pub fn wide(cout_groups: u32) -> bool {
    cout_groups % 4 == 0
}

/// Workgroups of a tiled dispatch: 2×2 px × 8 channels (16 when `wide`) per invocation, 8×8
/// invocations.
pub fn workgroups(out_width: usize, rows: usize, cout_groups: u32, wide: bool) -> [u32; 3] {
    let pairs = cout_groups.div_ceil(2);
    [
        out_width.div_ceil(2).div_ceil(8) as u32,
        rows.div_ceil(2).div_ceil(8) as u32,
        if wide { pairs / 2 } else { pairs },
    ]
}

/// Output channels one tiled-kernel invocation computes (conv3x3_tiled.wgsl).
pub const OUT_CHANNELS: usize = 8;

/// Weights for conv3x3_tiled.wgsl: `[pair][tap][g][lane 0..7] → vec4(input channels 4g … 4g+3)`
/// of output channel `8·pair + lane`, zero for channels beyond `cout` (the last pair of a layer
/// whose `cout` is not a multiple of 8).
pub fn pack_weights(layer: &FoldedLayer, lanes: &LaneMap) -> Vec<[f32; 4]> {
    let spec = &layer.spec;
    assert!(
        matches!(spec.kind, LayerKind::Conv3x3 { .. }),
        "tiled packing needs a 3×3 layer"
    );
    let (cin, cout) = (spec.cin, spec.cout);
    let cin_groups = lanes.len() / 4;
    let pairs = cout.div_ceil(OUT_CHANNELS);
    let mut out = Vec::with_capacity(pairs * OUT_CHANNELS * 9 * cin_groups);
    for pair in 0..pairs {
        for k in 0..9 {
            for g in 0..cin_groups {
                for lane in 0..OUT_CHANNELS {
                    let o = pair * OUT_CHANNELS + lane;
                    let mut v = [0.0f32; 4];
                    for (i, slot) in v.iter_mut().enumerate() {
                        if let (Some(c), true) = (lanes[g * 4 + i], o < cout) {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu::kernels::pack::identity_lanes;
    use crate::model::drm_layers;

    /// A DRM layer (12 → 12): two pairs, the second half padding, each weight where the
    /// shader reads it.
    #[test]
    fn drm_layers_pad_their_last_pair() {
        let spec = drm_layers()[1].clone();
        let (cin, cout) = (spec.cin, spec.cout);
        let weight: Vec<f32> = (0..spec.weight_len()).map(|i| i as f32 + 1.0).collect();
        let layer = FoldedLayer {
            spec,
            weight,
            bias: vec![0.0; cout],
        };
        let lanes = identity_lanes(cin);
        let packed = pack_weights(&layer, &lanes);
        let groups = lanes.len() / 4;
        assert_eq!(packed.len(), 2 * 9 * groups * OUT_CHANNELS);
        for pair in 0..2 {
            for k in 0..9 {
                for g in 0..groups {
                    for lane in 0..OUT_CHANNELS {
                        let v = packed[((pair * 9 + k) * groups + g) * OUT_CHANNELS + lane];
                        let o = pair * OUT_CHANNELS + lane;
                        for (i, &got) in v.iter().enumerate() {
                            let c = g * 4 + i;
                            let want = match o < cout && c < cin {
                                true => layer.weight[(o * cin + c) * 9 + k],
                                false => 0.0,
                            };
                            assert_eq!(got, want, "pair {pair} tap {k} group {g} lane {lane}");
                        }
                    }
                }
            }
        }
        assert_eq!(workgroups(10, 3, 3, false), [1, 1, 2]);
    }
}
