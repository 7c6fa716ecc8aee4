//! The register-tiled 4×4 stride-2 transposed convolution (deconv4x4_tiled.wgsl): four 2×2
//! output blocks × 8 output channels per invocation (× 12 for a layer of 3 channel groups),
//! weights shared through subgroup broadcasts. Runs the DRM's conv5 and conv6 in `Tiled` and
//! `Winograd` plans; `Direct` plans keep deconv4x4.wgsl.

use super::pack::LaneMap;
use super::storage::Halves;
use super::tiled::OUT_CHANNELS;
use super::{EntryPoint, Family, Kernel, LayoutKind};
use crate::model::LayerKind;
use crate::weights::FoldedLayer;

/// deconv4x4_tiled.wgsl (needs subgroups of at least 8 lanes): 8 output channels per
/// invocation.
pub const FAMILY: Family = Family {
    file: "deconv4x4_tiled.wgsl",
    defines: &[],
    storage: true,
    halves: Halves::ALL,
    needs_subgroups: true,
    cooperative: false,
    entry_points: &[EntryPoint {
        kernel: Kernel::Deconv4x4Tiled,
        name: "deconv4x4_tiled",
        layout: LayoutKind::Layer,
    }],
};

/// deconv4x4_tiled.wgsl with `CHANNELS_12`: a layer of 3 output channel groups.
pub const CHANNELS_12: Family = Family {
    file: "deconv4x4_tiled.wgsl",
    defines: &["CHANNELS_12"],
    storage: true,
    halves: Halves::ALL,
    needs_subgroups: true,
    cooperative: false,
    entry_points: &[EntryPoint {
        kernel: Kernel::Deconv4x4Tiled12,
        name: "deconv4x4_tiled12",
        layout: LayoutKind::Layer,
    }],
};

/// Every variant of deconv4x4_tiled.wgsl.
pub const FAMILIES: &[Family] = &[FAMILY, CHANNELS_12];

/// The entry point for a layer of `cout_groups`: all 12 channels in one invocation for 3
/// groups, a pair (8 channels) per invocation otherwise.
pub fn kernel(cout_groups: u32) -> Kernel {
    match cout_groups {
        3 => Kernel::Deconv4x4Tiled12,
        _ => Kernel::Deconv4x4Tiled,
    }
}

/// 2×2 output blocks side by side in one invocation (deconv4x4_tiled.wgsl).
pub const BLOCKS: usize = 4;

/// Output-channel pairs (8 channels, the last one padded) of a layer with `cout_groups`.
pub fn pairs(cout_groups: u32) -> u32 {
    cout_groups.div_ceil(2)
}

/// Workgroups of a dispatch computing output rows `out_row0 .. out_row0 + rows`: the 2-row
/// blocks that hold them (the first starts at an even row), [`BLOCKS`] blocks × the channels
/// of [`kernel`]`(cout_groups)` per invocation, 8×8 invocations.
pub fn workgroups(out_width: usize, out_row0: usize, rows: usize, cout_groups: u32) -> [u32; 3] {
    let block_rows = (out_row0 + rows).div_ceil(2) - out_row0 / 2;
    let channel_blocks = match kernel(cout_groups) {
        Kernel::Deconv4x4Tiled12 => 1,
        _ => pairs(cout_groups),
    };
    [
        out_width.div_ceil(2 * BLOCKS).div_ceil(8) as u32,
        block_rows.div_ceil(8) as u32,
        channel_blocks,
    ]
}

/// Weights for deconv4x4_tiled.wgsl: `[pair][tap ky·4 + kx][g][lane 0..7] → vec4(input channels
/// 4g … 4g+3)` of output channel `8·pair + lane`, zero for channels beyond `cout`.
pub fn pack_weights(layer: &FoldedLayer, lanes: &LaneMap) -> Vec<[f32; 4]> {
    let spec = &layer.spec;
    assert!(
        matches!(spec.kind, LayerKind::Deconv4x4),
        "tiled deconvolution packing needs a 4×4 transposed layer"
    );
    let cout = spec.cout;
    let cin_groups = lanes.len() / 4;
    let pair_count = cout.div_ceil(OUT_CHANNELS);
    let mut out = Vec::with_capacity(pair_count * 16 * cin_groups * OUT_CHANNELS);
    for pair in 0..pair_count {
        for k in 0..16 {
            for g in 0..cin_groups {
                for lane in 0..OUT_CHANNELS {
                    let o = pair * OUT_CHANNELS + lane;
                    let mut v = [0.0f32; 4];
                    for (i, slot) in v.iter_mut().enumerate() {
                        if let (Some(c), true) = (lanes[g * 4 + i], o < cout) {
                            *slot = layer.weight[(c * cout + o) * 16 + k];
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

    /// conv6 (12 → 6): one pair, lanes 6 and 7 padding, each weight where the shader reads it.
    #[test]
    fn conv6_packs_one_padded_pair() {
        let spec = drm_layers()[5].clone();
        let (cin, cout) = (spec.cin, spec.cout);
        let layer = FoldedLayer::from_fn(spec, |i| i as f32 + 1.0);
        let lanes = identity_lanes(cin);
        let packed = pack_weights(&layer, &lanes);
        let groups = lanes.len() / 4;
        assert_eq!(packed.len(), 16 * groups * OUT_CHANNELS);
        for k in 0..16 {
            for g in 0..groups {
                for (o, v) in packed[(k * groups + g) * OUT_CHANNELS..][..OUT_CHANNELS]
                    .iter()
                    .enumerate()
                {
                    for (i, &got) in v.iter().enumerate() {
                        let c = g * 4 + i;
                        let want = match o < cout {
                            true => layer.weight[(c * cout + o) * 16 + k],
                            false => 0.0,
                        };
                        assert_eq!(got, want, "tap {k} group {g} channel {o}");
                    }
                }
            }
        }
    }

    #[test]
    fn workgroups_cover_blocks_that_hold_the_rows() {
        // rows 0..8: blocks 0..4; rows 3..8: blocks 1..4 (row 2 computed, not stored)
        assert_eq!(workgroups(64, 0, 8, 2), [1, 1, 1]);
        assert_eq!(workgroups(65, 3, 5, 2), [2, 1, 1]);
        // 3 groups (conv5's 12 channels): one invocation for all; 4 groups: one per pair.
        assert_eq!(kernel(3), Kernel::Deconv4x4Tiled12);
        assert_eq!(workgroups(64, 0, 8, 3), [1, 1, 1]);
        assert_eq!(kernel(4), Kernel::Deconv4x4Tiled);
        assert_eq!(workgroups(64, 0, 8, 4), [1, 1, 2]);
        // 17 rows from row 1: blocks 0..9 (rows 0..18), two workgroup rows
        assert_eq!(workgroups(8, 1, 17, 3)[1], 2);
        assert_eq!(workgroups(8, 1, 15, 3)[1], 1);
    }
}
