//! Uniform structs shared with the shaders; each mirrors a WGSL struct of the same name.
//!
//! Keep in sync with `shaders/*.wgsl`: `tests/shaders.rs` compares sizes and member offsets
//! through naga reflection.

use bytemuck::{Pod, Zeroable};

/// Parameters of one 3×3 convolution or 4×4 deconvolution dispatch (conv3x3.wgsl, deconv4x4.wgsl).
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

/// Parameters of one chunk of a Winograd F(4×4, 3×3) layer (conv3x3_winograd.wgsl): the same
/// tensors as [`ConvParams`] plus the chunk's tile grid.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct WinogradParams {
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
    /// Output rows of this chunk.
    pub out_rows: u32,
    /// First output row of this chunk.
    pub out_row0: u32,
    /// Output channel groups of 4.
    pub cout_groups: u32,
    /// Canvas row held in row 0 of the output buffer.
    pub out_buf_row0: u32,
    /// Non-zero applies LeakyReLU 0.1.
    pub leaky: u32,
    /// Offset of the transformed weights U in the weights buffer, in vec4.
    pub weight_offset: u32,
    /// Offset of the bias, in vec4.
    pub bias_offset: u32,
    /// Tiles per tile row (`⌈out_width / 4⌉`).
    pub tiles_x: u32,
    /// Tile slots per (ξ, group) in V and M: `tile_count` rounded up to the 256 tiles of one GEMM workgroup.
    pub tiles_padded: u32,
    /// First canvas row past the rows the input buffer holds (reads beyond it are zero).
    pub in_row_end: u32,
    /// Tiles in this chunk.
    pub tile_count: u32,
}

/// Parameters of the valid-pixel mean reduction (reduce.wgsl).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct ReduceParams {
    /// Pixels in the frame.
    pub pixel_count: u32,
    /// Non-zero when the monocular map is already inverse depth.
    pub depth_is_inverse: u32,
    /// Pixels summed by one workgroup of pass 1.
    pub pixels_per_workgroup: u32,
    /// Workgroups of pass 1 (partials to fold in pass 2).
    pub partial_count: u32,
    /// Frame width (texture inputs are addressed by column and row).
    pub width: u32,
    /// Padding to 16-byte multiples.
    pub _pad: [u32; 3],
}

/// Parameters of the normalise-and-pad kernel (pack.wgsl).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct PackParams {
    /// Frame width.
    pub width: u32,
    /// Frame height.
    pub height: u32,
    /// Canvas width (multiple of 4).
    pub canvas_width: u32,
    /// Canvas height (multiple of 4).
    pub canvas_height: u32,
    /// Non-zero when the monocular map is already inverse depth.
    pub depth_is_inverse: u32,
    /// Padding to the vec4 alignment of `mean`.
    pub _pad: [u32; 3],
    /// RGB mean (the fourth lane is 0).
    pub mean: [f32; 4],
    /// RGB std (the fourth lane is 1).
    pub std_dev: [f32; 4],
}

/// Parameters of the position-table kernel (position.wgsl).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct PositionParams {
    /// Canvas height.
    pub canvas_height: u32,
    /// Canvas width.
    pub canvas_width: u32,
    /// N.
    pub per_axis: u32,
    /// Padding to 16 bytes.
    pub _pad: u32,
}

/// Parameters of the fusion kernel (fuse.wgsl).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct FuseParams {
    /// Frame width.
    pub width: u32,
    /// Frame height.
    pub height: u32,
    /// Canvas width.
    pub canvas_width: u32,
    /// Padding to 16 bytes.
    pub _pad: u32,
}

/// Parameters of the half-resolution kernels (resample.wgsl).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct ResampleParams {
    /// Frame width.
    pub width: u32,
    /// Frame height.
    pub height: u32,
    /// Full-resolution canvas width.
    pub canvas_width: u32,
    /// Half-resolution frame width (full canvas width / 2).
    pub half_width: u32,
    /// Half-resolution frame height (full canvas height / 2).
    pub half_height: u32,
    /// Half-resolution canvas width (multiple of 4).
    pub half_canvas_width: u32,
    /// Half-resolution canvas height (multiple of 4).
    pub half_canvas_height: u32,
    /// Padding to 16-byte multiples.
    pub _pad: u32,
}
