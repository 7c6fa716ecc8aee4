// Winograd F(6×6, 3×3) for the OPM's stride-1 3×3 layers, in three passes per chunk of tiles,
// one file each:
//
//   winograd_input.wgsl    V[ξ][t][g] = (Bᵀ d B)[ξ]   d = the 8×8 input patch of 6×6 output
//                          tile t (with PIXEL_PAIRS: from a tensor in pixel pairs)
//   winograd_gemm.wgsl     M[ξ][t][og] = Σ_g U[ξ][og][g] · V[ξ][t][g]   (64 independent GEMMs,
//                          32 or 64 output channels per invocation)
//   winograd_output.wgsl   y = Aᵀ M A + bias, LeakyReLU, stored into the output band (with
//                          PIXEL_PAIRS: stored in pixel pairs, for a Winograd layer next)
//
// This file holds what they share: the uniform, the constants the host checks, the layouts.
//
// A 6×6 output tile costs 64 multiplies per (input, output) channel pair instead of 324, so the
// GEMM does a fifth of the direct kernel's arithmetic (F(4×4, 3×3) would do a quarter, with
// 36/16 = 2.25 GEMM loads and transform accesses per output pixel against F(6×6)'s 64/36 = 1.78).
// U = G g Gᵀ is computed on the host in f64 (src/gpu/kernels/winograd.rs `pack_weights`, whose
// tests check the matrices below).
//
// Why three passes: on CPU adapters every storage access is a per-lane loop, so what matters is
// FMAs per load. The GEMM has no 3×3 halo: an invocation holds 4 tiles × 32 output channels and
// per input group reads one vec4 of V per tile and 4 vec4 of weights (as texels of the weight
// texture); the 128 weights of a (ξ, group, 32-channel block) are spread over 8 lanes and handed
// to every lane by subgroupBroadcast (as in conv3x3_tiled.wgsl). Needs subgroups of at least 8
// lanes; the GEMM has no early return so the broadcasts see every lane (a subgroup whose tiles
// are all padding skips its loop as a whole: `live_groups`). Layers: cout a multiple of 32.
//
// Tensors: input and output bands as in conv3x3.wgsl (`[(row − row0)·width + col][group]`
// vec4), or, for the PIXEL_PAIRS variants `winograd_input_paired` and `winograd_output_paired`
// (into a Winograd layer from a Winograd layer or the tiled block 0,
// `conv3x3_tiled16_opm_input_paired`), in pixel pairs:
// `[(row − row0)·width/2 + col/2][group][col % 2]`.
// V: `[((ξ / 4)·tiles_padded + t)·cin_groups + g][ξ % 4]`, M the same with cout_groups and og
// (`XI_UNIT`, `m_index`), ξ = 8·a + b for patch row a, column b. Tile t of the chunk is tile row
// t / tiles_x, column t % tiles_x; its output origin is (out_row0 + 6·(t / tiles_x),
// 6·(t % tiles_x)).
// Weights (vec4): `[block][ξ][g][lane 0..7][k 0..3]`: lane l holds input channel 4g + l/2 and
// output channels 32·block + 16·(k / 2) + 8·(l % 2) + 4·(k % 2) … +3.
//
// The points are 0, 1, −1, 1/2, −1/2, 2, −2 and ∞; every coefficient of Bᵀ and Aᵀ is exact in
// binary. Bᵀ = [1 0 -21/4 0 21/4 0 -1 0; 0 1 1 -17/4 -17/4 1 1 0; 0 -1 1 17/4 -17/4 -1 1 0;
// 0 2 4 -5/2 -5 1/2 1 0; 0 -2 4 5/2 -5 -1/2 1 0; 0 1/2 1/4 -5/2 -5/4 2 1 0;
// 0 -1/2 1/4 5/2 -5/4 -2 1 0; 0 -1 0 21/4 0 -21/4 0 1], Aᵀ = [1 1 1 1 1 1 1 0;
// 0 1 -1 1/2 -1/2 2 -2 0; 0 1 1 1/4 1/4 4 4 0; 0 1 -1 1/8 -1/8 8 -8 0;
// 0 1 1 1/16 1/16 16 16 0; 0 1 -1 1/32 -1/32 32 -32 1].
#import common
#import storage

// Keep in sync with `WinogradParams` in src/gpu/kernels/ (checked by the kernel tests).
struct WinogradParams {
    in_width: u32,
    in_height: u32,
    in_row0: u32,
    in_row_end: u32,
    cin_groups: u32,
    out_width: u32,
    out_rows: u32,
    out_row0: u32,
    tile_count: u32,
    cout_groups: u32,
    out_buf_row0: u32,
    tiles_x: u32,
    leaky: u32,
    weight_offset: u32,
    bias_offset: u32,
    tiles_padded: u32,
}

// Output pixels per side of a tile and transformed values per tile (`kernels::winograd::TILE`
// and `XI_COUNT`, checked by its test).
const TILE: u32 = 6u;
const XI_COUNT: u32 = 64u;
// ξ per unit of V and M: a unit holds 4 neighbouring ξ of a (tile, group) side by side, so a
// transform touches 16 places of V or M per tile and group instead of 64 (measured faster on
// lavapipe: docs/PERFORMANCE.md, "The Winograd transforms' accesses four ξ at a time"). The input
// transform writes and the output transform reads a unit as two 32-byte pairs.
const XI_UNIT: u32 = 4u;

@group(0) @binding(0) var<uniform> params: WinogradParams;
// weights (binding 1), input (2) and output (3) come from shaders/storage.wgsl, read and
// written through load_weight, load_input and store_output (binding 4, extra, is not used
// here); the GEMMs read their weights as texels (binding 5: load_weight_texel), the output
// transform its bias from binding 1.

// Eight transformed values: one line of a tile's patch after Bᵀ, or of M.
struct Eight {
    v0: vec4<f32>,
    v1: vec4<f32>,
    v2: vec4<f32>,
    v3: vec4<f32>,
    v4: vec4<f32>,
    v5: vec4<f32>,
    v6: vec4<f32>,
    v7: vec4<f32>,
}

// What a transform invocation works on: channel group `group` of tile `tile` of the chunk
// (neighbouring invocations take neighbouring groups of one tile, so their accesses are
// contiguous), whose output origin is (row, col); `live` is false past the chunk's tiles.
struct TileGroup {
    tile: u32,
    group: u32,
    row: u32,
    col: u32,
    live: bool,
}

// Invocation `i` of a transform over `groups` channel groups per tile.
fn tile_group(i: u32, groups: u32) -> TileGroup {
    let t = i / groups;
    return TileGroup(t, i % groups, params.out_row0 + (t / params.tiles_x) * TILE, (t % params.tiles_x) * TILE, t < params.tile_count);
}
