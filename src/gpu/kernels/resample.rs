//! Half-resolution mode (resample.wgsl, ARCHITECTURE.md "Half-resolution mode"): the packed
//! canvas's 2×2 means, and the fusion that upsamples M, K and B bilinearly.

use super::storage::Halves;
use bytemuck::{Pod, Zeroable};

use super::{EntryPoint, Family, Kernel, LayoutKind};

/// resample.wgsl.
pub const FAMILY: Family = Family {
    file: "resample.wgsl",
    defines: &[],
    storage: false,
    halves: Halves::NONE,
    needs_subgroups: false,
    cooperative: false,
    entry_points: &[
        EntryPoint {
            kernel: Kernel::DownsampleFrame,
            name: "downsample_frame",
            layout: LayoutKind::Downsample,
        },
        EntryPoint {
            kernel: Kernel::FuseUpsampled,
            name: "fuse_upsampled",
            layout: LayoutKind::FuseUpsampled,
        },
    ],
};

/// Workgroups of `downsample_frame`: one invocation per half-canvas pixel, 8×8 per workgroup
/// (`fuse_upsampled` runs [`super::fuse::workgroups`]).
pub fn downsample_workgroups(half_canvas_width: usize, half_canvas_height: usize) -> [u32; 3] {
    [
        half_canvas_width.div_ceil(8) as u32,
        half_canvas_height.div_ceil(8) as u32,
        1,
    ]
}

/// Parameters of the half-resolution kernels; keep in sync with `ResampleParams` in shaders/resample.wgsl
/// (checked by the kernel tests).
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
