//! The fill alignment (fill_fit.wgsl, docs/MODEL.md §4.4): the robust fit of the DRM's `d̂` to
//! the trusted stereo of a dense frame, in [`ALIGN_PASSES`](crate::preprocess::ALIGN_PASSES)
//! pairs of partial-moment and solve dispatches over the fusion's row chunks (in half mode one
//! chunk, with M, K and B sampled up as the fusion samples them).

use super::storage::Halves;
use bytemuck::{Pod, Zeroable};

use super::{EntryPoint, Family, Kernel, LayoutKind};

/// fill_fit.wgsl: the moments of one chunk of rows, and one workgroup folding every chunk's.
pub const FAMILY: Family = Family {
    file: "fill_fit.wgsl",
    defines: &[],
    storage: false,
    halves: Halves::NONE,
    needs_subgroups: false,
    cooperative: false,
    entry_points: &[
        EntryPoint {
            kernel: Kernel::FillPartials,
            name: "fill_partials",
            layout: LayoutKind::FillFit,
        },
        EntryPoint {
            kernel: Kernel::FillPartialsUpsampled,
            name: "fill_partials_upsampled",
            layout: LayoutKind::FillFitUpsampled,
        },
        EntryPoint {
            kernel: Kernel::FillFinish,
            name: "finish_fill",
            layout: LayoutKind::FillFit,
        },
        EntryPoint {
            kernel: Kernel::FillFinishUpsampled,
            name: "finish_fill",
            layout: LayoutKind::FillFitUpsampled,
        },
    ],
};

/// Parameters of the fill fit; keep in sync with `FillFitParams` in shaders/fill_fit.wgsl
/// (checked by the kernel tests).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct FillFitParams {
    /// Frame width.
    pub width: u32,
    /// Frame rows of this chunk (the packed frame and K/B are bound from its first row).
    pub rows: u32,
    /// Canvas width.
    pub canvas_width: u32,
    /// Pixels one workgroup of `fill_partials` sums.
    pub pixels_per_workgroup: u32,
    /// This chunk's first partial.
    pub partial_offset: u32,
    /// Partials of every chunk (what `finish_fill` folds).
    pub partial_count: u32,
    /// Pixels in the frame (the dense-stereo gate).
    pub pixel_count: u32,
    /// Half mode: the half frame's width and height (of the full canvas, halved) and the half
    /// canvas's width; 0 otherwise.
    pub half_width: u32,
    /// See `half_width`.
    pub half_height: u32,
    /// See `half_width`.
    pub half_canvas_width: u32,
    /// Padding to 16-byte multiples.
    pub _pad: [u32; 2],
}
