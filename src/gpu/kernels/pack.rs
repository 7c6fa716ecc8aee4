//! Normalising and padding the frame into the packed canvas (pack.wgsl): each canvas pixel is
//! two vec4, `[r g b d]` and `[s M 0 0]`. Also the input-lane maps of the layers that read it.

use super::storage::Halves;
use bytemuck::{Pod, Zeroable};

use super::{EntryPoint, Family, Kernel, LayoutKind};

/// pack.wgsl, reading the maps from buffers or textures.
pub const FAMILY: Family = Family {
    file: "pack.wgsl",
    defines: &[],
    storage: false,
    halves: Halves::NONE,
    needs_subgroups: false,
    cooperative: false,
    entry_points: &[
        EntryPoint {
            kernel: Kernel::PackBuffers,
            name: "pack_frame_buffers",
            layout: LayoutKind::PackBuffers,
        },
        EntryPoint {
            kernel: Kernel::PackTextures,
            name: "pack_frame_textures",
            layout: LayoutKind::PackTextures,
        },
    ],
};

/// Workgroups of the packing kernel: one invocation per canvas pixel of `canvas_height` rows,
/// 8×8 per workgroup.
pub fn workgroups(canvas_width: usize, canvas_height: usize) -> [u32; 3] {
    [
        canvas_width.div_ceil(8) as u32,
        canvas_height.div_ceil(8) as u32,
        1,
    ]
}

/// Parameters of the normalise-and-pad kernel; keep in sync with `PackParams` in shaders/pack.wgsl
/// (checked by the kernel tests).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct PackParams {
    /// Frame width.
    pub width: u32,
    /// Frame height.
    pub height: u32,
    /// Canvas width (multiple of 4).
    pub canvas_width: u32,
    /// One past the last canvas row this dispatch packs.
    pub row_end: u32,
    /// Non-zero when the monocular map is already inverse depth.
    pub depth_is_inverse: u32,
    /// The first canvas row this dispatch packs, and the first row of the packed frame's window
    /// it binds (ARCHITECTURE.md "Bands").
    pub row0: u32,
    /// Padding to the vec4 alignment of `mean`.
    pub _pad: [u32; 2],
    /// RGB mean (the fourth lane is 0).
    pub mean: [f32; 4],
    /// RGB std (the fourth lane is 1).
    pub std_dev: [f32; 4],
}

/// Groups of 4 needed for `channels`.
pub fn groups(channels: usize) -> usize {
    channels.div_ceil(4)
}

/// For each input lane of the tensor a layer reads, the PyTorch input channel it carries.
pub type LaneMap = Vec<Option<usize>>;

/// Lanes map one to one onto the layer's own input channels (ordinary tensors).
pub fn identity_lanes(cin: usize) -> LaneMap {
    (0..groups(cin) * 4)
        .map(|c| (c < cin).then_some(c))
        .collect()
}

/// OPM block 0 reads `[r g b d | s M 0 0 | pos…]`; PyTorch order is `[r g b, pos(2N), d, s]`.
pub fn opm_input_lanes(per_axis: usize) -> LaneMap {
    let pos = 2 * per_axis;
    let mut lanes = vec![
        Some(0),
        Some(1),
        Some(2),
        Some(3 + pos),
        Some(4 + pos),
        None,
        None,
        None,
    ];
    lanes.extend((0..groups(pos) * 4).map(|k| (k < pos).then_some(3 + k)));
    lanes
}

/// DRM conv1 reads `[r g b d | s M 0 0]`; PyTorch order is `[r g b, M, d, s]`.
pub fn drm_input_lanes() -> LaneMap {
    vec![
        Some(0),
        Some(1),
        Some(2),
        Some(4),
        Some(5),
        Some(3),
        None,
        None,
    ]
}
