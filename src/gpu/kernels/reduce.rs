//! Valid-pixel means (reduce.wgsl, docs/MODEL.md §2): pass 1 writes one partial sum per
//! workgroup of [`PIXELS_PER_WORKGROUP`] pixels, pass 2 folds them into (μS, μD, nS, nD); then,
//! for checkpoints that align the depth (§2 step 3b), the passes of the robust affine fit.

use super::storage::Halves;
use bytemuck::{Pod, Zeroable};

use super::{EntryPoint, Family, Kernel, LayoutKind};

/// reduce.wgsl; pass 1 reads the maps from buffers or textures, pass 2 is one workgroup.
pub const FAMILY: Family = Family {
    file: "reduce.wgsl",
    defines: &[],
    storage: false,
    halves: Halves::NONE,
    needs_subgroups: false,
    cooperative: false,
    entry_points: &[
        EntryPoint {
            kernel: Kernel::ReducePartialBuffers,
            name: "partial_sums_buffers",
            layout: LayoutKind::ReduceBuffers,
        },
        EntryPoint {
            kernel: Kernel::ReducePartialTextures,
            name: "partial_sums_textures",
            layout: LayoutKind::ReduceTextures,
        },
        EntryPoint {
            kernel: Kernel::ReduceFinishBuffers,
            name: "finish_means",
            layout: LayoutKind::ReduceBuffers,
        },
        EntryPoint {
            kernel: Kernel::ReduceFinishTextures,
            name: "finish_means",
            layout: LayoutKind::ReduceTextures,
        },
        EntryPoint {
            kernel: Kernel::AlignPartialBuffers,
            name: "align_partials_buffers",
            layout: LayoutKind::ReduceBuffers,
        },
        EntryPoint {
            kernel: Kernel::AlignPartialTextures,
            name: "align_partials_textures",
            layout: LayoutKind::ReduceTextures,
        },
        EntryPoint {
            kernel: Kernel::AlignFinishBuffers,
            name: "finish_align",
            layout: LayoutKind::ReduceBuffers,
        },
        EntryPoint {
            kernel: Kernel::AlignFinishTextures,
            name: "finish_align",
            layout: LayoutKind::ReduceTextures,
        },
    ],
};

/// Pixels one workgroup of pass 1 sums (256 invocations × 16); a uniform, so the shader has no
/// copy of it.
pub const PIXELS_PER_WORKGROUP: u32 = 4096;

/// Bytes of one workgroup's partial sums: the alignment passes write two vec4 (the six
/// moments), the means one.
pub const PARTIAL_BYTES: u64 = 32;

/// Bytes of the stats buffer: (μS, μD, nS, nD), the depth fit and the fill fit (each
/// (a, c, σ, state), shaders/robust_fit.wgsl).
pub const STATS_BYTES: u64 = 48;

/// Parameters of the valid-pixel mean reduction; keep in sync with `ReduceParams` in shaders/reduce.wgsl
/// (checked by the kernel tests).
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
