//! Repacks folded PyTorch-layout weights into the vec4 layouts the shaders read.
//!
//! Conv: `[og][ky·3+kx][g][lane] → vec4(out channels 4·og … 4·og+3)`; deconv the same with 16 taps.
//! The input lanes follow the tensor's channel groups, so a layer reading the packed frame
//! `[r g b d | s M 0 0]` gets its PyTorch input channels permuted into those lanes here.

use crate::model::LayerKind;
use crate::weights::FoldedLayer;

/// Groups of 4 needed for `channels`.
pub fn groups(channels: usize) -> usize {
    channels.div_ceil(4)
}

/// For each input lane of the tensor a layer reads, the PyTorch input channel it carries.
pub type LaneMap = Vec<Option<usize>>;

/// Lanes map one to one onto the layer's own input channels (ordinary tensors).
pub fn identity_lanes(cin: usize) -> LaneMap {
    (0..groups(cin) * 4)
        .map(|c| (c < cin).then_some(c))
        .collect()
}

/// OPM block 0 reads `[r g b d | s M 0 0 | pos…]`; PyTorch order is `[r g b, pos(2N), d, s]`.
pub fn opm_input_lanes(per_axis: usize) -> LaneMap {
    let pos = 2 * per_axis;
    let mut lanes = vec![
        Some(0),
        Some(1),
        Some(2),
        Some(3 + pos),
        Some(4 + pos),
        None,
        None,
        None,
    ];
    lanes.extend((0..groups(pos) * 4).map(|k| (k < pos).then_some(3 + k)));
    lanes
}

/// DRM conv1 reads `[r g b d | s M 0 0]`; PyTorch order is `[r g b, M, d, s]`.
pub fn drm_input_lanes() -> LaneMap {
    vec![
        Some(0),
        Some(1),
        Some(2),
        Some(4),
        Some(5),
        Some(3),
        None,
        None,
    ]
}

/// The packed weights (then nothing else) of one layer, as f32 quadruples.
pub fn pack_weights(layer: &FoldedLayer, lanes: &LaneMap) -> Vec<[f32; 4]> {
    let spec = &layer.spec;
    let (cin, cout) = (spec.cin, spec.cout);
    let taps = match spec.kind {
        LayerKind::Conv3x3 { .. } => 9,
        LayerKind::Deconv4x4 => 16,
    };
    let cout_groups = groups(cout);
    let mut out = Vec::with_capacity(cout_groups * taps * lanes.len());
    for og in 0..cout_groups {
        for k in 0..taps {
            for lane in lanes {
                let mut v = [0.0f32; 4];
                if let Some(c) = *lane {
                    for (i, slot) in v.iter_mut().enumerate() {
                        let o = og * 4 + i;
                        if o < cout {
                            *slot = match spec.kind {
                                LayerKind::Conv3x3 { .. } => layer.weight[(o * cin + c) * 9 + k],
                                LayerKind::Deconv4x4 => layer.weight[(c * cout + o) * 16 + k],
                            };
                        }
                    }
                }
                out.push(v);
            }
        }
    }
    out
}

/// The bias padded to whole groups.
pub fn pack_bias(layer: &FoldedLayer) -> Vec<[f32; 4]> {
    let mut padded = layer.bias.clone();
    padded.resize(groups(layer.spec.cout) * 4, 0.0);
    padded
        .chunks_exact(4)
        .map(|c| [c[0], c[1], c[2], c[3]])
        .collect()
}

/// Output channels one tiled-kernel invocation computes (conv3x3_tiled.wgsl).
pub const TILED_OUT_CHANNELS: usize = 8;

/// Weights for conv3x3_tiled.wgsl: `[pair][tap][g][lane 0..7] → vec4(input channels 4g … 4g+3)`
/// of output channel `8·pair + lane`. Only for 3×3 layers whose `cout` is a multiple of 8.
pub fn pack_weights_tiled(layer: &FoldedLayer, lanes: &LaneMap) -> Vec<[f32; 4]> {
    let spec = &layer.spec;
    assert!(
        matches!(spec.kind, LayerKind::Conv3x3 { .. }) && spec.cout % TILED_OUT_CHANNELS == 0,
        "tiled packing needs a 3×3 layer with cout a multiple of {TILED_OUT_CHANNELS}"
    );
    let (cin, cout) = (spec.cin, spec.cout);
    let cin_groups = lanes.len() / 4;
    let mut out = Vec::with_capacity(cout * 9 * cin_groups);
    for pair in 0..cout / TILED_OUT_CHANNELS {
        for k in 0..9 {
            for g in 0..cin_groups {
                for lane in 0..TILED_OUT_CHANNELS {
                    let o = pair * TILED_OUT_CHANNELS + lane;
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
