//! The register-tiled 3×3 convolution (conv3x3_tiled.wgsl): 2×2 pixels × 16 output channels
//! (two pairs of 8) per invocation, weights shared through subgroup broadcasts (ARCHITECTURE.md
//! "Kernels"). Runs the OPM layers that are not Winograd, and the DRM's 3×3 layers (stride 1
//! and 2), in `Tiled` and `Winograd` plans; the DRM head on its own kernel
//! (conv3x3_tiled_head.wgsl), 4×4 pixels × its 2 channels.

use super::pack::LaneMap;
use super::storage::Halves;
use super::{EntryPoint, Family, Kernel, LayoutKind};
use crate::model::{LayerKind, LayerSpec};
use crate::weights::FoldedLayer;

/// conv3x3_tiled.wgsl (needs subgroups of at least 8 lanes): the generic stride-1 and
/// stride-2 layers.
pub const FAMILY: Family = Family {
    file: "conv3x3_tiled.wgsl",
    defines: &[],
    storage: true,
    halves: Halves::ALL,
    needs_subgroups: true,
    cooperative: false,
    entry_points: &[
        EntryPoint {
            kernel: Kernel::Conv3x3Tiled16,
            name: "conv3x3_tiled16",
            layout: LayoutKind::Layer,
        },
        EntryPoint {
            kernel: Kernel::Conv3x3Tiled16Stride2,
            name: "conv3x3_tiled16_stride2",
            layout: LayoutKind::Layer,
        },
    ],
};

/// conv3x3_tiled.wgsl with `OPM_INPUT`: OPM block 0, reading the packed frame.
pub const OPM_INPUT: Family = Family {
    file: "conv3x3_tiled.wgsl",
    defines: &["OPM_INPUT"],
    storage: true,
    halves: Halves::ALL,
    needs_subgroups: true,
    cooperative: false,
    entry_points: &[EntryPoint {
        kernel: Kernel::Conv3x3Tiled16OpmInput,
        name: "conv3x3_tiled16_opm_input",
        layout: LayoutKind::Layer,
    }],
};

/// conv3x3_tiled.wgsl with `OPM_INPUT` and `PIXEL_PAIRS`: block 0 writing pixel pairs.
pub const OPM_INPUT_PAIRED: Family = Family {
    file: "conv3x3_tiled.wgsl",
    defines: &["OPM_INPUT", "PIXEL_PAIRS"],
    storage: true,
    halves: Halves::ALL,
    needs_subgroups: true,
    cooperative: false,
    entry_points: &[EntryPoint {
        kernel: Kernel::Conv3x3Tiled16OpmInputPaired,
        name: "conv3x3_tiled16_opm_input_paired",
        layout: LayoutKind::Layer,
    }],
};

/// conv3x3_tiled_head.wgsl: the DRM head.
pub const HEAD: Family = Family {
    file: "conv3x3_tiled_head.wgsl",
    defines: &[],
    storage: true,
    halves: Halves::ALL,
    needs_subgroups: true,
    cooperative: false,
    entry_points: &[EntryPoint {
        kernel: Kernel::Conv3x3TiledHead,
        name: "conv3x3_tiled_head",
        layout: LayoutKind::Layer,
    }],
};

/// Every variant of the tiled family.
pub const FAMILIES: &[Family] = &[FAMILY, OPM_INPUT, OPM_INPUT_PAIRED, HEAD];

/// True when the tiled kernel runs OPM layer `layer`: a 3×3 layer whose `cout` is a multiple
/// of [`OUT_CHANNELS`] (its weights are then packed for it too). The DRM's 3×3 layers run it
/// with their last output-channel pairs padded (any `cout`).
pub fn eligible(layer: &LayerSpec) -> bool {
    matches!(layer.kind, LayerKind::Conv3x3 { .. }) && layer.cout % OUT_CHANNELS == 0
}

/// The entry point for a generic (not OPM-input) layer of `stride`.
pub fn kernel(stride: u32) -> Kernel {
    match stride {
        2 => Kernel::Conv3x3Tiled16Stride2,
        _ => Kernel::Conv3x3Tiled16,
    }
}

/// Workgroups of a tiled dispatch: 2×2 px × 16 channels (two pairs) per invocation, 8×8
/// invocations.
pub fn workgroups(out_width: usize, rows: usize, cout_groups: u32) -> [u32; 3] {
    [
        out_width.div_ceil(2).div_ceil(8) as u32,
        rows.div_ceil(2).div_ceil(8) as u32,
        cout_groups.div_ceil(4),
    ]
}

/// Output channels one tiled-kernel invocation computes (conv3x3_tiled.wgsl).
pub const OUT_CHANNELS: usize = 8;

/// Weights for conv3x3_tiled.wgsl: `[pair][tap][g][lane 0..7] → vec4(input channels 4g … 4g+3)`
/// of output channel `8·pair + lane`, for an even number of pairs (an invocation computes two),
/// zero for channels beyond `cout` (the last pairs of a layer whose `cout` is not a multiple of
/// 16).
pub fn pack_weights(layer: &FoldedLayer, lanes: &LaneMap) -> Vec<[f32; 4]> {
    let spec = &layer.spec;
    assert!(
        matches!(spec.kind, LayerKind::Conv3x3 { .. }),
        "tiled packing needs a 3×3 layer"
    );
    let (cin, cout) = (spec.cin, spec.cout);
    let cin_groups = lanes.len() / 4;
    let pairs = cout.div_ceil(2 * OUT_CHANNELS) * 2;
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

/// Output channels of `conv3x3_tiled_head`: a stride-1 3×3 layer with at most this many runs
/// it (the DRM head, K and B).
pub const HEAD_CHANNELS: usize = 2;

/// Weight vec4 per input group in `conv3x3_tiled_head`'s layout: 9 taps × [`HEAD_CHANNELS`],
/// padded to 3 per lane of 8 (`HEAD_WEIGHTS_PER_GROUP` in conv3x3_tiled.wgsl).
pub const HEAD_WEIGHTS_PER_GROUP: usize = 24;

/// True when `conv3x3_tiled_head` can run `layer`: stride 1, at most [`HEAD_CHANNELS`] outputs.
pub fn head_eligible(layer: &LayerSpec) -> bool {
    matches!(layer.kind, LayerKind::Conv3x3 { stride: 1 }) && layer.cout <= HEAD_CHANNELS
}

/// Weights for `conv3x3_tiled_head`: `[g][tap·2 + o] → vec4(input channels 4g … 4g+3)` of
/// output channel `o`, [`HEAD_WEIGHTS_PER_GROUP`] vec4 per group (the last 6, and any output
/// channel beyond `cout`, zero).
pub fn pack_head_weights(layer: &FoldedLayer, lanes: &LaneMap) -> Vec<[f32; 4]> {
    let spec = &layer.spec;
    assert!(
        head_eligible(spec),
        "head packing needs a stride-1 3×3 layer of ≤ 2 outputs"
    );
    let (cin, cout) = (spec.cin, spec.cout);
    let cin_groups = lanes.len() / 4;
    let mut out = Vec::with_capacity(cin_groups * HEAD_WEIGHTS_PER_GROUP);
    for g in 0..cin_groups {
        for k in 0..9 {
            for o in 0..HEAD_CHANNELS {
                let mut v = [0.0f32; 4];
                for (i, slot) in v.iter_mut().enumerate() {
                    if let (Some(c), true) = (lanes[g * 4 + i], o < cout) {
                        *slot = layer.weight[(o * cin + c) * 9 + k];
                    }
                }
                out.push(v);
            }
        }
        out.resize((g + 1) * HEAD_WEIGHTS_PER_GROUP, [0.0; 4]);
    }
    out
}

/// OPM block 0's weights on the position channels, kept on the host (`[o][n][tap]`, n over the
/// N row channels then the N column channels) to precompute the position terms per plan.
#[derive(Clone, Debug)]
pub struct PositionWeights {
    cout: usize,
    per_axis: usize,
    weight: Vec<f32>,
}

impl PositionWeights {
    /// Block 0's (`layer`) weights on its 2N position inputs (PyTorch channels 3 … 3 + 2N).
    pub fn of(layer: &FoldedLayer, per_axis: usize) -> Self {
        let (cin, cout) = (layer.spec.cin, layer.spec.cout);
        let mut weight = Vec::with_capacity(cout * 2 * per_axis * 9);
        for o in 0..cout {
            for n in 0..2 * per_axis {
                for k in 0..9 {
                    weight.push(layer.weight[(o * cin + 3 + n) * 9 + k]);
                }
            }
        }
        Self {
            cout,
            per_axis,
            weight,
        }
    }
}

/// Where a line's own index sits among its neighbours: the taps `kx` (or `ky`) that stay
/// inside the canvas, for edge case 0 (first line), 1 (interior), 2 (last line).
const EDGE_TAPS: [[bool; 3]; 3] = [[false, true, true], [true; 3], [true, true, false]];

/// Block 0's position terms for a `height × width` network canvas, for conv3x3_tiled16_opm_input:
/// the position map is separable (rows carry N channels, columns N), so the 3×3 convolution of
/// its row channels at (y, x) depends on x only through which column taps stay inside the
/// canvas, and likewise for the columns. Rows first, `[(y·3 + e)·cout_groups + og]` for the
/// column edge case e of x, then columns, `[height·3·cout_groups + (x·3 + e)·cout_groups + og]`
/// for the row edge case e of y; each vec4 holds 4 output channels. Summed in f64.
pub fn position_terms(w: &PositionWeights, height: usize, width: usize) -> Vec<[f32; 4]> {
    let n = w.per_axis;
    let groups = w.cout.div_ceil(4);
    let mut out = Vec::with_capacity((height + width) * 3 * groups);
    // axis 0: rows (the line varies with ky, the edge case selects kx); axis 1: columns
    for (axis, len) in [(0, height), (1, width)] {
        for line in 0..len {
            // the N values of the neighbouring lines line − 1, line, line + 1 (None outside)
            let near: Vec<Option<Vec<f64>>> = (0..3)
                .map(|t| {
                    let i = (line + t).checked_sub(1).filter(|&i| i < len)?;
                    Some(crate::preprocess::position_line(i, len, n))
                })
                .collect();
            for taps in EDGE_TAPS {
                for og in 0..groups {
                    let mut v = [0.0f32; 4];
                    for (i, slot) in v.iter_mut().enumerate() {
                        let o = og * 4 + i;
                        if o >= w.cout {
                            continue;
                        }
                        let mut sum = 0.0f64;
                        for (t, values) in near.iter().enumerate() {
                            let Some(values) = values else { continue };
                            for (u, _) in taps.iter().enumerate().filter(|(_, &on)| on) {
                                let k = match axis {
                                    0 => t * 3 + u,
                                    _ => u * 3 + t,
                                };
                                for (c, value) in values.iter().enumerate() {
                                    let weight = w.weight[(o * 2 * n + axis * n + c) * 9 + k];
                                    sum += weight as f64 * value;
                                }
                            }
                        }
                        *slot = sum as f32;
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
        let layer = FoldedLayer::from_fn(spec, |i| i as f32 + 1.0);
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
        // 12 channels: both pairs in one invocation; 8: one invocation, its second pair padding.
        assert_eq!(workgroups(10, 3, 3), [1, 1, 1]);
        assert_eq!(workgroups(10, 3, 2), [1, 1, 1]);
        assert_eq!(workgroups(40, 17, 16), [3, 2, 4]);
    }

    /// The DRM head (6 → 2): per input group its 9 taps × 2 output channels where
    /// `conv3x3_tiled_head` reads them, padded with zeros to 24 vec4, the padded input channels
    /// zero.
    #[test]
    fn the_head_packs_its_two_channels_per_group() {
        let spec = drm_layers().last().unwrap().clone();
        assert!(head_eligible(&spec));
        assert!(
            !head_eligible(&drm_layers()[1]),
            "a 12-channel layer is no head"
        );
        let (cin, cout) = (spec.cin, spec.cout);
        let lanes = identity_lanes(cin);
        let layer = FoldedLayer::from_fn(spec, |i| i as f32 + 1.0);
        let packed = pack_head_weights(&layer, &lanes);
        let groups = lanes.len() / 4;
        assert_eq!(packed.len(), groups * HEAD_WEIGHTS_PER_GROUP);
        for g in 0..groups {
            let block = &packed[g * HEAD_WEIGHTS_PER_GROUP..(g + 1) * HEAD_WEIGHTS_PER_GROUP];
            for (j, v) in block.iter().enumerate() {
                let (k, o) = (j / HEAD_CHANNELS, j % HEAD_CHANNELS);
                for (i, &got) in v.iter().enumerate() {
                    let c = g * 4 + i;
                    let want = match k < 9 && o < cout && c < cin {
                        true => layer.weight[(o * cin + c) * 9 + k],
                        false => 0.0,
                    };
                    assert_eq!(got, want, "group {g} vec4 {j} component {i}");
                }
            }
        }
    }

    /// The edge case of line `i` of `len` (conv3x3_tiled.wgsl `edge`).
    fn edge(i: usize, len: usize) -> usize {
        match i {
            0 => 0,
            _ if i + 1 == len => 2,
            _ => 1,
        }
    }

    /// The precomputed terms equal the 3×3 convolution of the position channels of the
    /// position map itself (zero padding), at every pixel of a small canvas.
    #[test]
    fn position_terms_equal_the_convolution_of_the_map() {
        use crate::model::{opm_layers, ModelConfig};
        use crate::preprocess::position_map;
        let n = 4;
        let spec = opm_layers(&ModelConfig::default())[0].clone();
        let (cin, cout) = (spec.cin, spec.cout);
        let layer = FoldedLayer::from_fn(spec, |i| ((i * 7919) % 101) as f32 / 50.0 - 1.0);
        let w = PositionWeights::of(&layer, n);
        let (h, wd) = (5, 7);
        let terms = position_terms(&w, h, wd);
        let groups = cout / 4;
        assert_eq!(terms.len(), (h + wd) * 3 * groups);
        let map = position_map(h, wd, n);
        for y in 0..h {
            for x in 0..wd {
                for o in 0..cout {
                    let mut want = 0.0f64;
                    for c in 0..2 * n {
                        for ky in 0..3 {
                            for kx in 0..3 {
                                let (yy, xx) = (y + ky, x + kx);
                                if yy < 1 || xx < 1 || yy > h || xx > wd {
                                    continue;
                                }
                                let value = map[(c * h + yy - 1) * wd + xx - 1] as f64;
                                want += layer.weight[(o * cin + 3 + c) * 9 + ky * 3 + kx] as f64
                                    * value;
                            }
                        }
                    }
                    let row = terms[(y * 3 + edge(x, wd)) * groups + o / 4][o % 4];
                    let col = terms[h * 3 * groups + (x * 3 + edge(y, h)) * groups + o / 4][o % 4];
                    let got = (row + col) as f64;
                    assert!(
                        (got - want).abs() < 1e-5,
                        "({y}, {x}) channel {o}: {got} vs {want}"
                    );
                }
            }
        }
    }
}
