//! Fusion and crop (fuse.wgsl; the maths is `fuse_pixel` in shaders/common.wgsl, shared with
//! resample.wgsl's upsampling fusion): three frame-sized R32Float textures.

use super::storage::Halves;
use bytemuck::{Pod, Zeroable};

use super::{EntryPoint, Family, Kernel, LayoutKind};

/// fuse.wgsl.
pub const FAMILY: Family = Family {
    file: "fuse.wgsl",
    defines: &[],
    storage: false,
    halves: Halves::NONE,
    needs_subgroups: false,
    cooperative: false,
    entry_points: &[EntryPoint {
        kernel: Kernel::Fuse,
        name: "fuse",
        layout: LayoutKind::Fuse,
    }],
};

/// Workgroups of the fusion kernels (fuse.wgsl, resample.wgsl `fuse_upsampled`): one invocation
/// per frame pixel, 8×8 per workgroup.
pub fn workgroups(width: usize, height: usize) -> [u32; 3] {
    [width.div_ceil(8) as u32, height.div_ceil(8) as u32, 1]
}

/// Parameters of the fusion kernel; keep in sync with `FuseParams` in shaders/fuse.wgsl
/// (checked by the kernel tests).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct FuseParams {
    /// Frame width.
    pub width: u32,
    /// One past the last frame row this dispatch writes.
    pub row_end: u32,
    /// Canvas width.
    pub canvas_width: u32,
    /// The first frame row this dispatch writes, and the first row of the windows of the
    /// packed frame and K/B it binds (ARCHITECTURE.md "Bands").
    pub row0: u32,
}
