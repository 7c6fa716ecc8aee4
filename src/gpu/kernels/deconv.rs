//! The 4×4 stride-2 transposed convolution of the DRM's hourglass (deconv4x4.wgsl), with the
//! skip-add fused in; its weights use the direct layout ([`super::direct::pack_weights`]) and
//! its parameters [`super::direct::ConvParams`].

use super::storage::Halves;
use super::{EntryPoint, Family, Kernel, LayoutKind};

/// deconv4x4.wgsl.
pub const FAMILY: Family = Family {
    file: "deconv4x4.wgsl",
    defines: &[],
    storage: false,
    halves: Halves::NONE,
    needs_subgroups: false,
    cooperative: false,
    entry_points: &[EntryPoint {
        kernel: Kernel::Deconv4x4,
        name: "deconv4x4",
        layout: LayoutKind::Layer,
    }],
};

/// Workgroups of a deconvolution: one output pixel × 4 channels per invocation, 8×8
/// invocations.
pub fn workgroups(out_width: usize, out_height: usize, cout_groups: u32) -> [u32; 3] {
    [
        out_width.div_ceil(8) as u32,
        out_height.div_ceil(8) as u32,
        cout_groups,
    ]
}
