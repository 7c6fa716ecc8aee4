//! Winograd F(6×6, 3×3) for the OPM's wide stride-1 layers, in three passes per chunk of tile
//! rows, one shader file each: input transform (winograd_input.wgsl), 64 GEMMs
//! (winograd_gemm.wgsl), output transform (winograd_output.wgsl), sharing
//! winograd_common.wgsl (ARCHITECTURE.md "Kernels"). `U = G·g·Gᵀ` is computed here on the host in f64.

use super::storage::Halves;
use bytemuck::{Pod, Zeroable};

use super::pack::LaneMap;
use super::{EntryPoint, Family, Kernel, LayoutKind};
use crate::model::{LayerKind, LayerSpec};
use crate::weights::FoldedLayer;

/// winograd_input.wgsl: the input transform from single pixels.
pub const INPUT: Family = Family {
    file: "winograd_input.wgsl",
    defines: &[],
    storage: true,
    halves: Halves::ALL,
    needs_subgroups: true,
    cooperative: false,
    entry_points: &[EntryPoint {
        kernel: Kernel::WinogradInput,
        name: "winograd_input",
        layout: LayoutKind::Layer,
    }],
};

/// winograd_input.wgsl with `PIXEL_PAIRS`: the input transform from pixel pairs.
pub const INPUT_PAIRED: Family = Family {
    file: "winograd_input.wgsl",
    defines: &["PIXEL_PAIRS"],
    storage: true,
    halves: Halves::ALL,
    needs_subgroups: true,
    cooperative: false,
    entry_points: &[EntryPoint {
        kernel: Kernel::WinogradInputPaired,
        name: "winograd_input_paired",
        layout: LayoutKind::Layer,
    }],
};

/// winograd_gemm.wgsl: the GEMMs (need subgroups of at least 8 lanes).
pub const GEMM: Family = Family {
    file: "winograd_gemm.wgsl",
    defines: &[],
    storage: true,
    halves: Halves::ALL,
    needs_subgroups: true,
    cooperative: false,
    entry_points: &[
        EntryPoint {
            kernel: Kernel::WinogradGemm32,
            name: "winograd_gemm32",
            layout: LayoutKind::Layer,
        },
        EntryPoint {
            kernel: Kernel::WinogradGemm64,
            name: "winograd_gemm64",
            layout: LayoutKind::Layer,
        },
    ],
};

/// winograd_output.wgsl: the output transform into single pixels.
pub const OUTPUT: Family = Family {
    file: "winograd_output.wgsl",
    defines: &[],
    storage: true,
    halves: Halves::ALL,
    needs_subgroups: true,
    cooperative: false,
    entry_points: &[EntryPoint {
        kernel: Kernel::WinogradOutput,
        name: "winograd_output",
        layout: LayoutKind::Layer,
    }],
};

/// winograd_output.wgsl with `PIXEL_PAIRS`: the output transform into pixel pairs.
pub const OUTPUT_PAIRED: Family = Family {
    file: "winograd_output.wgsl",
    defines: &["PIXEL_PAIRS"],
    storage: true,
    halves: Halves::ALL,
    needs_subgroups: true,
    cooperative: false,
    entry_points: &[EntryPoint {
        kernel: Kernel::WinogradOutputPaired,
        name: "winograd_output_paired",
        layout: LayoutKind::Layer,
    }],
};

/// Every variant of the Winograd passes (compiled only with subgroups: the three passes run
/// together).
pub const FAMILIES: &[Family] = &[INPUT, INPUT_PAIRED, GEMM, OUTPUT, OUTPUT_PAIRED];

/// Output pixels per side of a tile (`TILE` in the shader, checked by the kernel tests).
pub const TILE: usize = 6;
/// Input samples per side of a tile's patch, and points of the transform.
pub const POINTS: usize = TILE + 2;
/// Transformed values per tile, `ξ = POINTS·a + b`: one GEMM each (`XI_COUNT` in the shader).
pub const XI_COUNT: usize = POINTS * POINTS;
/// Tiles one workgroup of `winograd_gemm32` computes (64 invocations × 4); `GEMM_TILES` in the
/// shader (checked by the kernel tests).
pub const GEMM_TILES: usize = 256;

/// True when the Winograd kernels can run `layer`, given that it reads an ordinary tensor
/// (`reads_tensor`; OPM block 0 reads the packed frame and the position tables instead): a
/// stride-1 3×3 layer with `cout` a multiple of [`OUT_CHANNELS`].
pub fn eligible(layer: &LayerSpec, reads_tensor: bool) -> bool {
    reads_tensor
        && matches!(layer.kind, LayerKind::Conv3x3 { stride: 1 })
        && layer.cout % OUT_CHANNELS == 0
}

/// The GEMM kernel for a layer of `cout_groups` output channel groups: `winograd_gemm64` where
/// `cout` is a multiple of 64 (fewer loads per FMA: docs/PERFORMANCE.md), else `winograd_gemm32`.
pub fn gemm_kernel(cout_groups: u32) -> Kernel {
    if (cout_groups as usize * 4) % (2 * OUT_CHANNELS) == 0 {
        Kernel::WinogradGemm64
    } else {
        Kernel::WinogradGemm32
    }
}

/// The workgroups of one chunk of `tile_count` tiles: (input transform, GEMM — the
/// [`gemm_kernel`] of `cout_groups` —, output transform).
pub fn workgroups(tile_count: usize, cin_groups: u32, cout_groups: u32) -> [[u32; 3]; 3] {
    let padded = tile_count.next_multiple_of(GEMM_TILES);
    let per_invocation = match gemm_kernel(cout_groups) {
        Kernel::WinogradGemm64 => 2 * OUT_CHANNELS,
        _ => OUT_CHANNELS,
    };
    let blocks = (cout_groups as usize * 4 / per_invocation) as u32;
    [
        [(tile_count * cin_groups as usize).div_ceil(64) as u32, 1, 1],
        [blocks, XI_COUNT as u32, (padded / GEMM_TILES) as u32],
        [
            (tile_count * cout_groups as usize).div_ceil(64) as u32,
            1,
            1,
        ],
    ]
}

/// Parameters of one chunk of a Winograd F(6×6, 3×3) layer: the same tensors as
/// [`super::direct::ConvParams`] plus the chunk's tile grid; keep in sync with `WinogradParams`
/// in shaders/winograd_common.wgsl (checked by the kernel tests).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct WinogradParams {
    /// Input tensor width.
    pub in_width: u32,
    /// Input tensor full height (zero padding starts beyond it).
    pub in_height: u32,
    /// Canvas row held in row 0 of the input buffer (bands).
    pub in_row0: u32,
    /// First canvas row past the rows the input buffer holds (reads beyond it are zero).
    pub in_row_end: u32,
    /// Input channel groups of 4.
    pub cin_groups: u32,
    /// Output width.
    pub out_width: u32,
    /// Output rows of this chunk.
    pub out_rows: u32,
    /// First output row of this chunk.
    pub out_row0: u32,
    /// Tiles in this chunk.
    pub tile_count: u32,
    /// Output channel groups of 4.
    pub cout_groups: u32,
    /// Canvas row held in row 0 of the output buffer.
    pub out_buf_row0: u32,
    /// Tiles per tile row (`⌈out_width / 6⌉`).
    pub tiles_x: u32,
    /// Non-zero applies LeakyReLU 0.1.
    pub leaky: u32,
    /// Offset of the transformed weights U in the weights buffer, in vec4.
    pub weight_offset: u32,
    /// Offset of the bias, in vec4.
    pub bias_offset: u32,
    /// Tile slots per (ξ, group) in V and M: `tile_count` rounded up to the 256 tiles of one GEMM workgroup.
    pub tiles_padded: u32,
}

/// Output channels per block of the Winograd GEMM (winograd_gemm.wgsl `winograd_gemm32`;
/// `winograd_gemm64` takes two blocks) and of its transformed weights.
pub const OUT_CHANNELS: usize = 32;

/// Winograd F(6×6, 3×3) at the points 0, 1, −1, 1/2, −1/2, 2, −2 and ∞. F(6×6) does 64/36 =
/// 1.78 GEMM multiplies and transform accesses per output pixel where F(4×4) did 2.25, at about
/// three times F(4×4)'s f32 rounding error (an f32 simulation of one 128-channel layer of
/// unit-scale activations: 7.2e-5 against 2.5e-5; ARCHITECTURE.md "Winograd"). The
/// row scaling puts every inexact coefficient into G, so Bᵀ and Aᵀ are exact in binary. The
/// kernel transform G (8×3); rows are the 8 points of the transformed tile.
pub const G: [[f64; 3]; POINTS] = [
    [1.0, 0.0, 0.0],
    [-2.0 / 9.0, -2.0 / 9.0, -2.0 / 9.0],
    [-2.0 / 9.0, 2.0 / 9.0, -2.0 / 9.0],
    [32.0 / 45.0, 16.0 / 45.0, 8.0 / 45.0],
    [32.0 / 45.0, -16.0 / 45.0, 8.0 / 45.0],
    [1.0 / 90.0, 2.0 / 90.0, 4.0 / 90.0],
    [1.0 / 90.0, -2.0 / 90.0, 4.0 / 90.0],
    [0.0, 0.0, 1.0],
];

/// The input transform Bᵀ (8×8) winograd_input.wgsl `input_line` applies.
#[cfg_attr(not(test), allow(dead_code))] // what the shader applies; the tests check it
pub const BT: [[f64; POINTS]; POINTS] = [
    [1.0, 0.0, -5.25, 0.0, 5.25, 0.0, -1.0, 0.0],
    [0.0, 1.0, 1.0, -4.25, -4.25, 1.0, 1.0, 0.0],
    [0.0, -1.0, 1.0, 4.25, -4.25, -1.0, 1.0, 0.0],
    [0.0, 2.0, 4.0, -2.5, -5.0, 0.5, 1.0, 0.0],
    [0.0, -2.0, 4.0, 2.5, -5.0, -0.5, 1.0, 0.0],
    [0.0, 0.5, 0.25, -2.5, -1.25, 2.0, 1.0, 0.0],
    [0.0, -0.5, 0.25, 2.5, -1.25, -2.0, 1.0, 0.0],
    [0.0, -1.0, 0.0, 5.25, 0.0, -5.25, 0.0, 1.0],
];

/// The output transform Aᵀ (6×8) winograd_output.wgsl `output_line` applies.
#[cfg_attr(not(test), allow(dead_code))] // what the shader applies; the tests check it
pub const AT: [[f64; POINTS]; TILE] = [
    [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.0],
    [0.0, 1.0, -1.0, 0.5, -0.5, 2.0, -2.0, 0.0],
    [0.0, 1.0, 1.0, 0.25, 0.25, 4.0, 4.0, 0.0],
    [0.0, 1.0, -1.0, 0.125, -0.125, 8.0, -8.0, 0.0],
    [0.0, 1.0, 1.0, 0.0625, 0.0625, 16.0, 16.0, 0.0],
    [0.0, 1.0, -1.0, 0.03125, -0.03125, 32.0, -32.0, 1.0],
];

/// `G·g·Gᵀ` of one 3×3 kernel `g[ky·3 + kx]`, as 64 values `ξ = 8a + b`, in f64.
pub fn transform_kernel(g: &[f64; 9]) -> [f64; XI_COUNT] {
    // t = G·g (8×3), then u = t·Gᵀ (8×8).
    let mut t = [[0.0f64; 3]; POINTS];
    for (a, row) in t.iter_mut().enumerate() {
        for (kx, v) in row.iter_mut().enumerate() {
            *v = (0..3).map(|ky| G[a][ky] * g[ky * 3 + kx]).sum();
        }
    }
    let mut u = [0.0f64; XI_COUNT];
    for a in 0..POINTS {
        for b in 0..POINTS {
            u[a * POINTS + b] = (0..3).map(|kx| t[a][kx] * G[b][kx]).sum();
        }
    }
    u
}

/// Transformed weights for winograd_gemm.wgsl: `[block][ξ][g][lane 0..7][k 0..3] →
/// vec4(output channels 32·block + 16·(k / 2) + 8·(lane % 2) + 4·(k % 2) …)` of input lane
/// `4g + lane / 2`. Only for stride-1 3×3 layers with `cout` a multiple of 32.
// `xi` indexes the innermost array of `u` inside the closure; an iterator would obscure the layout.
#[allow(clippy::needless_range_loop)]
pub fn pack_weights(layer: &FoldedLayer, lanes: &LaneMap) -> Vec<[f32; 4]> {
    let spec = &layer.spec;
    let block_channels = OUT_CHANNELS;
    assert!(
        matches!(spec.kind, LayerKind::Conv3x3 { stride: 1 }) && spec.cout % block_channels == 0,
        "Winograd packing needs a stride-1 3×3 layer with cout a multiple of {OUT_CHANNELS}"
    );
    let (cin, cout) = (spec.cin, spec.cout);
    let cin_groups = lanes.len() / 4;
    // u[o][lane] = the 64 transformed values of output channel o, input lane `lane`.
    let u: Vec<Vec<[f64; XI_COUNT]>> = (0..cout)
        .map(|o| {
            lanes
                .iter()
                .map(|lane| match *lane {
                    Some(c) => {
                        let mut g = [0.0f64; 9];
                        for (k, v) in g.iter_mut().enumerate() {
                            *v = layer.weight[(o * cin + c) * 9 + k] as f64;
                        }
                        transform_kernel(&g)
                    }
                    None => [0.0; XI_COUNT],
                })
                .collect()
        })
        .collect();
    let blocks = cout / block_channels;
    let mut out = Vec::with_capacity(blocks * XI_COUNT * cin_groups * block_channels);
    for block in 0..blocks {
        for xi in 0..XI_COUNT {
            for g in 0..cin_groups {
                for lane in 0..8 {
                    let input = g * 4 + lane / 2;
                    for k in 0..block_channels / 8 {
                        let o0 =
                            block * block_channels + 16 * (k / 2) + 8 * (lane % 2) + 4 * (k % 2);
                        let v: [f32; 4] = std::array::from_fn(|i| u[o0 + i][input][xi] as f32);
                        out.push(v);
                    }
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The network's Winograd layers: blocks 1–3 (cout 128, 128, 64) take the 64-channel GEMM,
    /// block 4 (cout 32) the 32-channel one, and each grid covers every output channel once.
    #[test]
    fn gemm_kernel_and_grid_follow_cout() {
        for (cout, kernel, blocks) in [
            (128, Kernel::WinogradGemm64, 2),
            (64, Kernel::WinogradGemm64, 1),
            (32, Kernel::WinogradGemm32, 1),
            (96, Kernel::WinogradGemm32, 3),
        ] {
            let groups = cout as u32 / 4;
            assert_eq!(gemm_kernel(groups), kernel, "cout {cout}");
            let [_, gemm, _] = workgroups(300, 16, groups);
            assert_eq!(gemm, [blocks, XI_COUNT as u32, 2], "cout {cout}");
        }
    }

    /// Aᵀ[(G·g) ⊙ (Bᵀ·d)] is the 6-output correlation of an 8-sample line with a 3-tap kernel;
    /// the 2-D transform is this applied along both axes.
    #[test]
    fn winograd_matrices_compute_a_correlation() {
        let d = [0.3, -1.2, 2.5, 0.7, -0.4, 1.9, -0.8, 1.1];
        let g = [0.8, -0.5, 1.3];
        let gg: Vec<f64> = G
            .iter()
            .map(|r| r.iter().zip(&g).map(|(a, b)| a * b).sum())
            .collect();
        let bd: Vec<f64> = BT
            .iter()
            .map(|r| r.iter().zip(&d).map(|(a, b)| a * b).sum())
            .collect();
        for (i, row) in AT.iter().enumerate() {
            let y: f64 = (0..POINTS).map(|k| row[k] * gg[k] * bd[k]).sum();
            let direct: f64 = (0..3).map(|k| g[k] * d[i + k]).sum();
            assert!((y - direct).abs() < 1e-12, "output {i}: {y} vs {direct}");
        }
    }

    #[test]
    fn winograd_kernel_is_separable_transform() {
        let g: [f64; 9] = std::array::from_fn(|k| (k as f64 - 3.7) * 0.31);
        let u = transform_kernel(&g);
        // An 8×8 input patch, transformed, multiplied, transformed back = the direct 6×6 output.
        let d: [[f64; POINTS]; POINTS] =
            std::array::from_fn(|a| std::array::from_fn(|b| ((a * 7 + b * 3) % 11) as f64 - 5.0));
        let mut v = [[0.0; POINTS]; POINTS];
        for i in 0..POINTS {
            for j in 0..POINTS {
                v[i][j] = (0..POINTS)
                    .map(|a| {
                        (0..POINTS)
                            .map(|b| BT[i][a] * d[a][b] * BT[j][b])
                            .sum::<f64>()
                    })
                    .sum();
            }
        }
        for y in 0..TILE {
            for x in 0..TILE {
                let out: f64 = (0..POINTS)
                    .map(|a| {
                        (0..POINTS)
                            .map(|b| AT[y][a] * u[a * POINTS + b] * v[a][b] * AT[x][b])
                            .sum::<f64>()
                    })
                    .sum();
                let direct: f64 = (0..3)
                    .map(|ky| {
                        (0..3)
                            .map(|kx| g[ky * 3 + kx] * d[y + ky][x + kx])
                            .sum::<f64>()
                    })
                    .sum();
                assert!((out - direct).abs() < 1e-9, "({y},{x}): {out} vs {direct}");
            }
        }
    }
}
