//! Valid-pixel means (reduce.wgsl, docs/MODEL.md §2): pass 1 writes one partial sum per
//! workgroup of [`PIXELS_PER_WORKGROUP`] pixels, pass 2 folds them into (μS, μD, nS, nD).

use bytemuck::{Pod, Zeroable};

use super::{EntryPoint, Family, Kernel, LayoutKind};

/// reduce.wgsl; pass 1 reads the maps from buffers or textures, pass 2 is one workgroup.
pub const FAMILY: Family = Family {
    file: "reduce.wgsl",
    source: shader!("reduce.wgsl"),
    needs_subgroups: false,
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
    ],
};

/// Pixels one workgroup of pass 1 sums (256 invocations × 16); a uniform, so the shader has no
/// copy of it.
pub const PIXELS_PER_WORKGROUP: u32 = 4096;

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
