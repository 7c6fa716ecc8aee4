//! Repacks folded PyTorch-layout weights into the vec4 layouts the shaders read.
//!
//! Conv: `[og][ky·3+kx][g][lane] → vec4(out channels 4·og … 4·og+3)`; deconv the same with 16 taps.
//! Winograd: `U = G·g·Gᵀ` per (output, input) channel pair, in conv3x3_winograd.wgsl's layout.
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

/// Output channels per block of the Winograd GEMM (conv3x3_winograd.wgsl `winograd_gemm32`).
pub const WINOGRAD_OUT_CHANNELS: usize = 32;

/// Winograd F(4×4, 3×3) at the points 0, 1, −1, 1/2, −2 and ∞ (measured in f32 with 128
/// channels: half the rounding error of the usual 0, ±1, ±2, whose Bᵀ has a 5 and Aᵀ an 8 in
/// every row). The kernel transform G (6×3); rows are the 6 points of the transformed tile.
pub const WINOGRAD_G: [[f64; 3]; 6] = [
    [1.0, 0.0, 0.0],
    [1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0],
    [-1.0 / 3.0, 1.0 / 3.0, -1.0 / 3.0],
    [-16.0 / 15.0, -8.0 / 15.0, -4.0 / 15.0],
    [1.0 / 15.0, -2.0 / 15.0, 4.0 / 15.0],
    [0.0, 0.0, 1.0],
];

/// The input transform Bᵀ (6×6) conv3x3_winograd.wgsl `input_line` applies.
pub const WINOGRAD_BT: [[f64; 6]; 6] = [
    [1.0, -1.5, -2.0, 1.5, 1.0, 0.0],
    [0.0, -1.0, 0.5, 2.5, 1.0, 0.0],
    [0.0, 1.0, -2.5, 0.5, 1.0, 0.0],
    [0.0, -2.0, -1.0, 2.0, 1.0, 0.0],
    [0.0, 0.5, -1.0, -0.5, 1.0, 0.0],
    [0.0, 1.0, -1.5, -2.0, 1.5, 1.0],
];

/// The output transform Aᵀ (4×6) conv3x3_winograd.wgsl `output_line` applies.
pub const WINOGRAD_AT: [[f64; 6]; 4] = [
    [1.0, 1.0, 1.0, 1.0, 1.0, 0.0],
    [0.0, 1.0, -1.0, 0.5, -2.0, 0.0],
    [0.0, 1.0, 1.0, 0.25, 4.0, 0.0],
    [0.0, 1.0, -1.0, 0.125, -8.0, 1.0],
];

/// `G·g·Gᵀ` of one 3×3 kernel `g[ky·3 + kx]`, as 36 values `ξ = 6a + b`, in f64.
pub fn winograd_kernel(g: &[f64; 9]) -> [f64; 36] {
    // t = G·g (6×3), then u = t·Gᵀ (6×6).
    let mut t = [[0.0f64; 3]; 6];
    for (a, row) in t.iter_mut().enumerate() {
        for (kx, v) in row.iter_mut().enumerate() {
            *v = (0..3).map(|ky| WINOGRAD_G[a][ky] * g[ky * 3 + kx]).sum();
        }
    }
    let mut u = [0.0f64; 36];
    for a in 0..6 {
        for b in 0..6 {
            u[a * 6 + b] = (0..3).map(|kx| t[a][kx] * WINOGRAD_G[b][kx]).sum();
        }
    }
    u
}

/// Transformed weights for conv3x3_winograd.wgsl: `[block][ξ][g][lane 0..7][k 0..3] →
/// vec4(output channels 32·block + 16·(k / 2) + 8·(lane % 2) + 4·(k % 2) …)` of input lane
/// `4g + lane / 2`. Only for stride-1 3×3 layers with `cout` a multiple of 32.
// `xi` indexes the innermost array of `u` inside the closure; an iterator would obscure the layout.
#[allow(clippy::needless_range_loop)]
pub fn pack_weights_winograd(layer: &FoldedLayer, lanes: &LaneMap) -> Vec<[f32; 4]> {
    let spec = &layer.spec;
    let block_channels = WINOGRAD_OUT_CHANNELS;
    assert!(
        matches!(spec.kind, LayerKind::Conv3x3 { stride: 1 }) && spec.cout % block_channels == 0,
        "Winograd packing needs a stride-1 3×3 layer with cout a multiple of {WINOGRAD_OUT_CHANNELS}"
    );
    let (cin, cout) = (spec.cin, spec.cout);
    let cin_groups = lanes.len() / 4;
    // u[o][lane] = the 36 transformed values of output channel o, input lane `lane`.
    let u: Vec<Vec<[f64; 36]>> = (0..cout)
        .map(|o| {
            lanes
                .iter()
                .map(|lane| match *lane {
                    Some(c) => {
                        let mut g = [0.0f64; 9];
                        for (k, v) in g.iter_mut().enumerate() {
                            *v = layer.weight[(o * cin + c) * 9 + k] as f64;
                        }
                        winograd_kernel(&g)
                    }
                    None => [0.0; 36],
                })
                .collect()
        })
        .collect();
    let blocks = cout / block_channels;
    let mut out = Vec::with_capacity(blocks * 36 * cin_groups * block_channels);
    for block in 0..blocks {
        for xi in 0..36 {
            for g in 0..cin_groups {
                for lane in 0..8 {
                    let input = g * 4 + lane / 2;
                    for k in 0..block_channels / 8 {
                        let o0 =
                            block * block_channels + 16 * (k / 2) + 8 * (lane % 2) + 4 * (k % 2);
                        let v: [f32; 4] = std::array::from_fn(|i| u[o0 + i][input][xi] as f32);
                        out.push(v);
                    }
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod winograd_tests {
    use super::*;

    /// Aᵀ[(G·g) ⊙ (Bᵀ·d)] is the 4-output correlation of a 6-sample line with a 3-tap kernel;
    /// the 2-D transform is this applied along both axes.
    #[test]
    fn winograd_matrices_compute_a_correlation() {
        let d = [0.3, -1.2, 2.5, 0.7, -0.4, 1.9];
        let g = [0.8, -0.5, 1.3];
        let gg: Vec<f64> = WINOGRAD_G
            .iter()
            .map(|r| r.iter().zip(&g).map(|(a, b)| a * b).sum())
            .collect();
        let bd: Vec<f64> = WINOGRAD_BT
            .iter()
            .map(|r| r.iter().zip(&d).map(|(a, b)| a * b).sum())
            .collect();
        for (i, row) in WINOGRAD_AT.iter().enumerate() {
            let y: f64 = (0..6).map(|k| row[k] * gg[k] * bd[k]).sum();
            let direct: f64 = (0..3).map(|k| g[k] * d[i + k]).sum();
            assert!((y - direct).abs() < 1e-12, "output {i}: {y} vs {direct}");
        }
    }

    #[test]
    fn winograd_kernel_is_separable_transform() {
        let g: [f64; 9] = std::array::from_fn(|k| (k as f64 - 3.7) * 0.31);
        let u = winograd_kernel(&g);
        // A 6×6 input patch, transformed, multiplied, transformed back = the direct 4×4 output.
        let d: [[f64; 6]; 6] =
            std::array::from_fn(|a| std::array::from_fn(|b| ((a * 7 + b * 3) % 11) as f64 - 5.0));
        let mut v = [[0.0; 6]; 6];
        for i in 0..6 {
            for j in 0..6 {
                v[i][j] = (0..6)
                    .map(|a| {
                        (0..6)
                            .map(|b| WINOGRAD_BT[i][a] * d[a][b] * WINOGRAD_BT[j][b])
                            .sum::<f64>()
                    })
                    .sum();
            }
        }
        for y in 0..4 {
            for x in 0..4 {
                let out: f64 = (0..6)
                    .map(|a| {
                        (0..6)
                            .map(|b| WINOGRAD_AT[y][a] * u[a * 6 + b] * v[a][b] * WINOGRAD_AT[x][b])
                            .sum::<f64>()
                    })
                    .sum();
                let direct: f64 = (0..3)
                    .map(|ky| {
                        (0..3)
                            .map(|kx| g[ky * 3 + kx] * d[y + ky][x + kx])
                            .sum::<f64>()
                    })
                    .sum();
                assert!((out - direct).abs() < 1e-9, "({y},{x}): {out} vs {direct}");
            }
        }
    }
}
