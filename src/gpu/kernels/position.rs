//! The separable position tables (position.wgsl): `Hp×N` row values then `Wp×N` column
//! values, computed once per plan.

use super::storage::Halves;
use bytemuck::{Pod, Zeroable};

use super::{EntryPoint, Family, Kernel, LayoutKind};

/// position.wgsl.
pub const FAMILY: Family = Family {
    file: "position.wgsl",
    defines: &[],
    storage: false,
    halves: Halves::NONE,
    needs_subgroups: false,
    cooperative: false,
    entry_points: &[EntryPoint {
        kernel: Kernel::Position,
        name: "position_tables",
        layout: LayoutKind::Position,
    }],
};

/// Workgroups of the position kernel: one invocation per table value, 64 per workgroup.
pub fn workgroups(values: usize) -> [u32; 3] {
    [values.div_ceil(64).max(1) as u32, 1, 1]
}

/// Parameters of the position-table kernel; keep in sync with `PositionParams` in shaders/position.wgsl
/// (checked by the kernel tests).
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
