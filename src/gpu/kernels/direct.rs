//! The direct 3×3 convolution (conv3x3.wgsl): 4 pixels × 4 output channels per invocation; the
//! reference variant (the OPM and the DRM in `Direct` plans), and the OPM head
//! (`conv3x3_mask_head`, which writes σ(logit) into lane M of the packed frame). Its weight layout is also the deconvolution's.

use super::storage::Halves;
use bytemuck::{Pod, Zeroable};

use super::pack::{groups, LaneMap};
use super::{EntryPoint, Family, Kernel, LayoutKind};
use crate::model::LayerKind;
use crate::weights::FoldedLayer;

/// conv3x3.wgsl: the generic layer, block 0 and the DRM head (`conv3x3_narrow`).
pub const FAMILY: Family = Family {
    file: "conv3x3.wgsl",
    defines: &[],
    storage: false,
    halves: Halves::NONE,
    needs_subgroups: false,
    cooperative: false,
    entry_points: &[
        EntryPoint {
            kernel: Kernel::Conv3x3,
            name: "conv3x3",
            layout: LayoutKind::Layer,
        },
        EntryPoint {
            kernel: Kernel::Conv3x3OpmInput,
            name: "conv3x3_opm_input",
            layout: LayoutKind::Layer,
        },
        EntryPoint {
            kernel: Kernel::Conv3x3Narrow,
            name: "conv3x3_narrow",
            layout: LayoutKind::Layer,
        },
    ],
};

/// conv3x3.wgsl with `MASK_HEAD`: the OPM head.
pub const MASK_HEAD: Family = Family {
    file: "conv3x3.wgsl",
    defines: &["MASK_HEAD"],
    storage: false,
    halves: Halves::INPUT,
    needs_subgroups: false,
    cooperative: false,
    entry_points: &[EntryPoint {
        kernel: Kernel::Conv3x3MaskHead,
        name: "conv3x3_mask_head",
        layout: LayoutKind::Layer,
    }],
};

/// Every variant of conv3x3.wgsl.
pub const FAMILIES: &[Family] = &[FAMILY, MASK_HEAD];

/// Workgroups of a conv3x3 dispatch: 4 px × 4 channels per invocation, 8×8 invocations.
pub fn workgroups(out_width: usize, rows: usize, cout_groups: u32) -> [u32; 3] {
    [
        out_width.div_ceil(4).div_ceil(8) as u32,
        rows.div_ceil(8) as u32,
        cout_groups,
    ]
}

/// Workgroups of the OPM head (`conv3x3_mask_head`: 4×4 px of its one channel per invocation)
/// and of `conv3x3_narrow` (4×4 px of its one channel group): 8×8 invocations.
pub fn head_workgroups(out_width: usize, rows: usize) -> [u32; 3] {
    [
        out_width.div_ceil(4).div_ceil(8) as u32,
        rows.div_ceil(4).div_ceil(8) as u32,
        1,
    ]
}

/// Parameters of one 3×3 convolution or 4×4 deconvolution dispatch (conv3x3.wgsl,
/// conv3x3_tiled.wgsl, deconv4x4.wgsl); keep in sync with `ConvParams` in shaders/common.wgsl
/// (checked by the kernel tests).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct ConvParams {
    /// Input tensor width.
    pub in_width: u32,
    /// Input tensor full height (zero padding starts beyond it).
    pub in_height: u32,
    /// Canvas row held in row 0 of the input buffer (bands).
    pub in_row0: u32,
    /// Input channel groups of 4.
    pub cin_groups: u32,
    /// Output width.
    pub out_width: u32,
    /// Output rows computed by this dispatch.
    pub out_rows: u32,
    /// First output row computed.
    pub out_row0: u32,
    /// Output channel groups of 4.
    pub cout_groups: u32,
    /// Canvas row held in row 0 of the output buffer.
    pub out_buf_row0: u32,
    /// Convolution stride (1 or 2).
    pub stride: u32,
    /// Non-zero applies LeakyReLU 0.1.
    pub leaky: u32,
    /// Offset of the packed weights in the weights buffer, in vec4.
    pub weight_offset: u32,
    /// Offset of the bias, in vec4.
    pub bias_offset: u32,
    /// N, position channels per axis (OPM input only).
    pub pos_per_axis: u32,
    /// Where the column table starts in the position buffer (`Hp·N`).
    pub pos_cols_offset: u32,
    /// Non-zero adds the skip tensor (deconvolution only).
    pub skip: u32,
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
