// Winograd F(6×6, 3×3) for the OPM's stride-1 3×3 layers, in three passes per chunk of tiles:
//
//   winograd_input    V[ξ][t][g] = (Bᵀ d B)[ξ]   d = the 8×8 input patch of 6×6 output tile t
//   (winograd_input_paired: the same from a tensor in pixel pairs)
//   winograd_gemm32   M[ξ][t][og] = Σ_g U[ξ][og][g] · V[ξ][t][g]   (64 independent GEMMs;
//   winograd_gemm64   the same, 64 output channels per invocation, where cout allows)
//   winograd_output   y = Aᵀ M A + bias, LeakyReLU, stored into the output band
//   (winograd_output_paired: stored in pixel pairs, for a Winograd layer next)
//
// A 6×6 output tile costs 64 multiplies per (input, output) channel pair instead of 324, so the
// GEMM does a fifth of the direct kernel's arithmetic (F(4×4, 3×3), before: a quarter, with
// 36/16 = 2.25 GEMM loads and transform accesses per output pixel against 64/36 = 1.78 now).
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
// vec4), or, for `winograd_input_paired` and `winograd_output_paired` (between two Winograd
// layers), in pixel pairs: `[(row − row0)·width/2 + col/2][group][col % 2]`. V: `[((ξ / 4)·tiles_padded + t)·cin_groups + g][ξ % 4]`, M the same with cout_groups
// and og (`XI_UNIT`, `m_index`), ξ = 8·a + b for patch row a, column b. Tile t of the chunk is tile row t / tiles_x, column
// t % tiles_x; its output origin is (out_row0 + 6·(t / tiles_x), 6·(t % tiles_x)).
// Weights (vec4): `[block][ξ][g][lane 0..7][k 0..3]`: lane l holds input channel 4g + l/2 and
// output channels 32·block + 16·(k / 2) + 8·(l % 2) + 4·(k % 2) … +3.
//
// The points are 0, 1, −1, 1/2, −1/2, 2, −2 and ∞; every coefficient of Bᵀ and Aᵀ is exact in
// binary. Bᵀ = [1 0 -21/4 0 21/4 0 -1 0; 0 1 1 -17/4 -17/4 1 1 0; 0 -1 1 17/4 -17/4 -1 1 0;
// 0 2 4 -5/2 -5 1/2 1 0; 0 -2 4 5/2 -5 -1/2 1 0; 0 1/2 1/4 -5/2 -5/4 2 1 0;
// 0 -1/2 1/4 5/2 -5/4 -2 1 0; 0 -1 0 21/4 0 -21/4 0 1], Aᵀ = [1 1 1 1 1 1 1 0;
// 0 1 -1 1/2 -1/2 2 -2 0; 0 1 1 1/4 1/4 4 4 0; 0 1 -1 1/8 -1/8 8 -8 0;
// 0 1 1 1/16 1/16 16 16 0; 0 1 -1 1/32 -1/32 32 -32 1].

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

// Tiles one workgroup of winograd_gemm32 computes (64 invocations × 4); the host pads each
// chunk's tiles to a multiple of it (`kernels::winograd::GEMM_TILES`, checked by its test).
const GEMM_TILES: u32 = 256u;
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
// weights (binding 1), input (2) and output (3) come from shaders/storage_f32.wgsl or
// storage_u64.wgsl, read and written through load_weight, load_input and store_output (binding
// 4, extra, is not used here); the GEMMs read their weights as texels (binding 5,
// shaders/weight_texels.wgsl: load_weight_texel), the output transform its bias from binding 1.

// Channel group `g` of input pixel (row, col); zero outside the tensor and outside the rows the
// input band holds, so a tile reaching past the band reads zeros rather than stale data (one
// non-finite value would spoil every output of its tile).
fn pixel(row: i32, col: i32, g: u32) -> vec4<f32> {
    let inside = row >= i32(params.in_row0) && row < i32(params.in_row_end) && col >= 0
        && row < i32(params.in_height) && col < i32(params.in_width);
    let r = select(0u, u32(row) - params.in_row0, inside);
    let c = select(0u, u32(col), inside);
    let v = load_input((r * params.in_width + c) * params.cin_groups + g);
    return select(vec4<f32>(0.0), v, inside);
}

struct Six {
    v0: vec4<f32>,
    v1: vec4<f32>,
    v2: vec4<f32>,
    v3: vec4<f32>,
    v4: vec4<f32>,
    v5: vec4<f32>,
}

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

// Bᵀ applied to one line of the 8-sample patch (the symmetric point pairs share their sums).
fn input_line(d0: vec4<f32>, d1: vec4<f32>, d2: vec4<f32>, d3: vec4<f32>, d4: vec4<f32>, d5: vec4<f32>, d6: vec4<f32>, d7: vec4<f32>) -> Eight {
    let a1 = d2 - 4.25 * d4 + d6;
    let b1 = d1 - 4.25 * d3 + d5;
    let a3 = 4.0 * d2 - 5.0 * d4 + d6;
    let b3 = 2.0 * d1 - 2.5 * d3 + 0.5 * d5;
    let a5 = 0.25 * d2 - 1.25 * d4 + d6;
    let b5 = 0.5 * d1 - 2.5 * d3 + 2.0 * d5;
    return Eight(
        d0 - 5.25 * d2 + 5.25 * d4 - d6,
        a1 + b1,
        a1 - b1,
        a3 + b3,
        a3 - b3,
        a5 + b5,
        a5 - b5,
        d7 - d1 + 5.25 * (d3 - d5),
    );
}

// Stores the 4 ξ of one unit of V (`XI_UNIT`) at pair `j`: a, b, c, d for ξ = 4u … 4u + 3.
fn store_v_unit(j: u32, a: vec4<f32>, b: vec4<f32>, c: vec4<f32>, d: vec4<f32>) {
    store_output_pair(j, a, b);
    store_output_pair(j + 1u, c, d);
}

// A tile's 8×8 patch after Bᵀ along each of its rows (`input_line`), one channel group.
struct Rows8 {
    r0: Eight,
    r1: Eight,
    r2: Eight,
    r3: Eight,
    r4: Eight,
    r5: Eight,
    r6: Eight,
    r7: Eight,
}

// The rows of the patch whose top left sample is (y, x), from a tensor of single pixels.
fn patch_rows(y: i32, x: i32, g: u32) -> Rows8 {
    let r0 = input_line(
        pixel(y + 0, x + 0, g),
        pixel(y + 0, x + 1, g),
        pixel(y + 0, x + 2, g),
        pixel(y + 0, x + 3, g),
        pixel(y + 0, x + 4, g),
        pixel(y + 0, x + 5, g),
        pixel(y + 0, x + 6, g),
        pixel(y + 0, x + 7, g),
    );
    let r1 = input_line(
        pixel(y + 1, x + 0, g),
        pixel(y + 1, x + 1, g),
        pixel(y + 1, x + 2, g),
        pixel(y + 1, x + 3, g),
        pixel(y + 1, x + 4, g),
        pixel(y + 1, x + 5, g),
        pixel(y + 1, x + 6, g),
        pixel(y + 1, x + 7, g),
    );
    let r2 = input_line(
        pixel(y + 2, x + 0, g),
        pixel(y + 2, x + 1, g),
        pixel(y + 2, x + 2, g),
        pixel(y + 2, x + 3, g),
        pixel(y + 2, x + 4, g),
        pixel(y + 2, x + 5, g),
        pixel(y + 2, x + 6, g),
        pixel(y + 2, x + 7, g),
    );
    let r3 = input_line(
        pixel(y + 3, x + 0, g),
        pixel(y + 3, x + 1, g),
        pixel(y + 3, x + 2, g),
        pixel(y + 3, x + 3, g),
        pixel(y + 3, x + 4, g),
        pixel(y + 3, x + 5, g),
        pixel(y + 3, x + 6, g),
        pixel(y + 3, x + 7, g),
    );
    let r4 = input_line(
        pixel(y + 4, x + 0, g),
        pixel(y + 4, x + 1, g),
        pixel(y + 4, x + 2, g),
        pixel(y + 4, x + 3, g),
        pixel(y + 4, x + 4, g),
        pixel(y + 4, x + 5, g),
        pixel(y + 4, x + 6, g),
        pixel(y + 4, x + 7, g),
    );
    let r5 = input_line(
        pixel(y + 5, x + 0, g),
        pixel(y + 5, x + 1, g),
        pixel(y + 5, x + 2, g),
        pixel(y + 5, x + 3, g),
        pixel(y + 5, x + 4, g),
        pixel(y + 5, x + 5, g),
        pixel(y + 5, x + 6, g),
        pixel(y + 5, x + 7, g),
    );
    let r6 = input_line(
        pixel(y + 6, x + 0, g),
        pixel(y + 6, x + 1, g),
        pixel(y + 6, x + 2, g),
        pixel(y + 6, x + 3, g),
        pixel(y + 6, x + 4, g),
        pixel(y + 6, x + 5, g),
        pixel(y + 6, x + 6, g),
        pixel(y + 6, x + 7, g),
    );
    let r7 = input_line(
        pixel(y + 7, x + 0, g),
        pixel(y + 7, x + 1, g),
        pixel(y + 7, x + 2, g),
        pixel(y + 7, x + 3, g),
        pixel(y + 7, x + 4, g),
        pixel(y + 7, x + 5, g),
        pixel(y + 7, x + 6, g),
        pixel(y + 7, x + 7, g),
    );
    return Rows8(r0, r1, r2, r3, r4, r5, r6, r7);
}

// Pixel pair `p` (columns 2p and 2p + 1) of row `row` of a tensor in pixel pairs, group g; zero
// outside the tensor and the rows the input band holds (the canvas width is even).
fn pixel_pair(row: i32, p: i32, g: u32) -> VecPair {
    let inside = row >= i32(params.in_row0) && row < i32(params.in_row_end) && p >= 0
        && row < i32(params.in_height) && p < i32(params.in_width / 2u);
    let r = select(0u, u32(row) - params.in_row0, inside);
    let c = select(0u, u32(p), inside);
    let v = load_input_pair((r * (params.in_width / 2u) + c) * params.cin_groups + g);
    return VecPair(select(vec4<f32>(0.0), v.a, inside), select(vec4<f32>(0.0), v.b, inside));
}

// As `patch_rows`, from a tensor in pixel pairs: a tile's patch starts at an odd column (6·tx − 1),
// so its 8 columns are the second half of pair p0, pairs p0 + 1 … p0 + 3 and the first half of
// p0 + 4: 5 loads per row instead of 8.
fn patch_rows_paired(y: i32, p0: i32, g: u32) -> Rows8 {
    let q00 = pixel_pair(y + 0, p0 + 0, g);
    let q01 = pixel_pair(y + 0, p0 + 1, g);
    let q02 = pixel_pair(y + 0, p0 + 2, g);
    let q03 = pixel_pair(y + 0, p0 + 3, g);
    let q04 = pixel_pair(y + 0, p0 + 4, g);
    let r0 = input_line(q00.b, q01.a, q01.b, q02.a, q02.b, q03.a, q03.b, q04.a);
    let q10 = pixel_pair(y + 1, p0 + 0, g);
    let q11 = pixel_pair(y + 1, p0 + 1, g);
    let q12 = pixel_pair(y + 1, p0 + 2, g);
    let q13 = pixel_pair(y + 1, p0 + 3, g);
    let q14 = pixel_pair(y + 1, p0 + 4, g);
    let r1 = input_line(q10.b, q11.a, q11.b, q12.a, q12.b, q13.a, q13.b, q14.a);
    let q20 = pixel_pair(y + 2, p0 + 0, g);
    let q21 = pixel_pair(y + 2, p0 + 1, g);
    let q22 = pixel_pair(y + 2, p0 + 2, g);
    let q23 = pixel_pair(y + 2, p0 + 3, g);
    let q24 = pixel_pair(y + 2, p0 + 4, g);
    let r2 = input_line(q20.b, q21.a, q21.b, q22.a, q22.b, q23.a, q23.b, q24.a);
    let q30 = pixel_pair(y + 3, p0 + 0, g);
    let q31 = pixel_pair(y + 3, p0 + 1, g);
    let q32 = pixel_pair(y + 3, p0 + 2, g);
    let q33 = pixel_pair(y + 3, p0 + 3, g);
    let q34 = pixel_pair(y + 3, p0 + 4, g);
    let r3 = input_line(q30.b, q31.a, q31.b, q32.a, q32.b, q33.a, q33.b, q34.a);
    let q40 = pixel_pair(y + 4, p0 + 0, g);
    let q41 = pixel_pair(y + 4, p0 + 1, g);
    let q42 = pixel_pair(y + 4, p0 + 2, g);
    let q43 = pixel_pair(y + 4, p0 + 3, g);
    let q44 = pixel_pair(y + 4, p0 + 4, g);
    let r4 = input_line(q40.b, q41.a, q41.b, q42.a, q42.b, q43.a, q43.b, q44.a);
    let q50 = pixel_pair(y + 5, p0 + 0, g);
    let q51 = pixel_pair(y + 5, p0 + 1, g);
    let q52 = pixel_pair(y + 5, p0 + 2, g);
    let q53 = pixel_pair(y + 5, p0 + 3, g);
    let q54 = pixel_pair(y + 5, p0 + 4, g);
    let r5 = input_line(q50.b, q51.a, q51.b, q52.a, q52.b, q53.a, q53.b, q54.a);
    let q60 = pixel_pair(y + 6, p0 + 0, g);
    let q61 = pixel_pair(y + 6, p0 + 1, g);
    let q62 = pixel_pair(y + 6, p0 + 2, g);
    let q63 = pixel_pair(y + 6, p0 + 3, g);
    let q64 = pixel_pair(y + 6, p0 + 4, g);
    let r6 = input_line(q60.b, q61.a, q61.b, q62.a, q62.b, q63.a, q63.b, q64.a);
    let q70 = pixel_pair(y + 7, p0 + 0, g);
    let q71 = pixel_pair(y + 7, p0 + 1, g);
    let q72 = pixel_pair(y + 7, p0 + 2, g);
    let q73 = pixel_pair(y + 7, p0 + 3, g);
    let q74 = pixel_pair(y + 7, p0 + 4, g);
    let r7 = input_line(q70.b, q71.a, q71.b, q72.a, q72.b, q73.a, q73.b, q74.a);
    return Rows8(r0, r1, r2, r3, r4, r5, r6, r7);
}

// Bᵀ along the columns of `r`, and V of tile t, group g stored by units of 4 ξ (`XI_UNIT`):
// unit 2·a + p holds row a's columns 4p … 4p + 3, as two pairs.
fn store_v(t: u32, g: u32, r: Rows8) {
    let stride = 2u * params.cin_groups * params.tiles_padded;
    let base = 2u * (t * params.cin_groups + g);
    let c0 = input_line(r.r0.v0, r.r1.v0, r.r2.v0, r.r3.v0, r.r4.v0, r.r5.v0, r.r6.v0, r.r7.v0);
    let c1 = input_line(r.r0.v1, r.r1.v1, r.r2.v1, r.r3.v1, r.r4.v1, r.r5.v1, r.r6.v1, r.r7.v1);
    let c2 = input_line(r.r0.v2, r.r1.v2, r.r2.v2, r.r3.v2, r.r4.v2, r.r5.v2, r.r6.v2, r.r7.v2);
    let c3 = input_line(r.r0.v3, r.r1.v3, r.r2.v3, r.r3.v3, r.r4.v3, r.r5.v3, r.r6.v3, r.r7.v3);
    store_v_unit(base + 0u * stride, c0.v0, c1.v0, c2.v0, c3.v0);
    store_v_unit(base + 2u * stride, c0.v1, c1.v1, c2.v1, c3.v1);
    store_v_unit(base + 4u * stride, c0.v2, c1.v2, c2.v2, c3.v2);
    store_v_unit(base + 6u * stride, c0.v3, c1.v3, c2.v3, c3.v3);
    store_v_unit(base + 8u * stride, c0.v4, c1.v4, c2.v4, c3.v4);
    store_v_unit(base + 10u * stride, c0.v5, c1.v5, c2.v5, c3.v5);
    store_v_unit(base + 12u * stride, c0.v6, c1.v6, c2.v6, c3.v6);
    store_v_unit(base + 14u * stride, c0.v7, c1.v7, c2.v7, c3.v7);
    let c4 = input_line(r.r0.v4, r.r1.v4, r.r2.v4, r.r3.v4, r.r4.v4, r.r5.v4, r.r6.v4, r.r7.v4);
    let c5 = input_line(r.r0.v5, r.r1.v5, r.r2.v5, r.r3.v5, r.r4.v5, r.r5.v5, r.r6.v5, r.r7.v5);
    let c6 = input_line(r.r0.v6, r.r1.v6, r.r2.v6, r.r3.v6, r.r4.v6, r.r5.v6, r.r6.v6, r.r7.v6);
    let c7 = input_line(r.r0.v7, r.r1.v7, r.r2.v7, r.r3.v7, r.r4.v7, r.r5.v7, r.r6.v7, r.r7.v7);
    store_v_unit(base + 1u * stride, c4.v0, c5.v0, c6.v0, c7.v0);
    store_v_unit(base + 3u * stride, c4.v1, c5.v1, c6.v1, c7.v1);
    store_v_unit(base + 5u * stride, c4.v2, c5.v2, c6.v2, c7.v2);
    store_v_unit(base + 7u * stride, c4.v3, c5.v3, c6.v3, c7.v3);
    store_v_unit(base + 9u * stride, c4.v4, c5.v4, c6.v4, c7.v4);
    store_v_unit(base + 11u * stride, c4.v5, c5.v5, c6.v5, c7.v5);
    store_v_unit(base + 13u * stride, c4.v6, c5.v6, c6.v6, c7.v6);
    store_v_unit(base + 15u * stride, c4.v7, c5.v7, c6.v7, c7.v7);
}

// Neighbouring invocations take neighbouring channel groups of one tile, so their loads are
// contiguous, and their stores 32 bytes at a time. The input is a tensor of single pixels (OPM
// block 0's output).
@compute @workgroup_size(64, 1, 1)
fn winograd_input(@builtin(global_invocation_id) id: vec3<u32>) {
    let g = id.x % params.cin_groups;
    let t = id.x / params.cin_groups;
    if t >= params.tile_count {
        return;
    }
    let y = i32(params.out_row0 + (t / params.tiles_x) * TILE) - 1;
    let x = i32((t % params.tiles_x) * TILE) - 1;
    store_v(t, g, patch_rows(y, x, g));
}

// As `winograd_input`, reading a tensor in pixel pairs (what `winograd_output_paired` writes).
@compute @workgroup_size(64, 1, 1)
fn winograd_input_paired(@builtin(global_invocation_id) id: vec3<u32>) {
    let g = id.x % params.cin_groups;
    let t = id.x / params.cin_groups;
    if t >= params.tile_count {
        return;
    }
    let y = i32(params.out_row0 + (t / params.tiles_x) * TILE) - 1;
    let p0 = i32(3u * (t % params.tiles_x)) - 1;
    store_v(t, g, patch_rows_paired(y, p0, g));
}

// Four vec4: the 4 tiles of a GEMM invocation (one value each), or their V.
struct Four {
    v0: vec4<f32>,
    v1: vec4<f32>,
    v2: vec4<f32>,
    v3: vec4<f32>,
}

// One tile's accumulator of 4 output channels plus its 4 input channels x times their broadcast
// weight vec4 wx … ww (each: one input channel, the 4 output channels), added in the order x, y,
// z, w.
fn column(acc: vec4<f32>, x: vec4<f32>, wx: vec4<f32>, wy: vec4<f32>, wz: vec4<f32>, ww: vec4<f32>) -> vec4<f32> {
    let a = fma(wx, vec4<f32>(x.x), acc);
    let b = fma(wy, vec4<f32>(x.y), a);
    let c = fma(wz, vec4<f32>(x.z), b);
    return fma(ww, vec4<f32>(x.w), c);
}

// The 4 tiles' accumulators of 4 output channels plus their V times one input group's 4
// broadcast weight vec4, tile by tile.
fn block4(acc: Four, x: Four, wx: vec4<f32>, wy: vec4<f32>, wz: vec4<f32>, ww: vec4<f32>) -> Four {
    return Four(
        column(acc.v0, x.v0, wx, wy, wz, ww),
        column(acc.v1, x.v1, wx, wy, wz, ww),
        column(acc.v2, x.v2, wx, wy, wz, ww),
        column(acc.v3, x.v3, wx, wy, wz, ww),
    );
}

// The vec4 index in V (or M) of group g of tile t at ξ, for `groups` groups: units of 4 ξ
// (`XI_UNIT`), each [tile][group][ξ % 4].
fn m_index(xi: u32, t: u32, g: u32, groups: u32) -> u32 {
    return (((xi / XI_UNIT) * params.tiles_padded + t) * groups + g) * XI_UNIT + xi % XI_UNIT;
}

// Stores 16 output channels (`block16`-th group of 16) of tile t at ξ.
fn store_block(xi: u32, block16: u32, t: u32, a: vec4<f32>, b: vec4<f32>, c: vec4<f32>, d: vec4<f32>) {
    let base = m_index(xi, t, block16 * 4u, params.cout_groups);
    store_output(base, a);
    store_output(base + XI_UNIT, b);
    store_output(base + 2u * XI_UNIT, c);
    store_output(base + 3u * XI_UNIT, d);
}

// The accumulators of 4 tiles × 32 output channels, one Four (the tiles t, t + 64, t + 128,
// t + 192) per 4 channels: `s*` the first 16 channels, `h*` the second; a, b, c, d are channels
// 0–3, 4–7, 8–11 and 12–15 of each 16.
struct Acc32 {
    sa: Four,
    sb: Four,
    sc: Four,
    sd: Four,
    ha: Four,
    hb: Four,
    hc: Four,
    hd: Four,
}

fn zero_acc32() -> Acc32 {
    let z = Four(vec4<f32>(0.0), vec4<f32>(0.0), vec4<f32>(0.0), vec4<f32>(0.0));
    return Acc32(z, z, z, z, z, z, z, z);
}

// One input group: the 4 tiles' V vec4 in x times the 32-channel weight block whose 4 vec4
// this lane holds in w0 … w3, each weight vec4 broadcast whole from the lane that holds it (on
// lavapipe at 8 lanes, four `vpermd`; ARCHITECTURE.md "Kernels"). Block by block of 4 output
// channels, tile by tile: each tile's accumulator takes its 4 input channels in one chain
// (`column`), so an accumulator that does not fit in registers is loaded and stored once per
// group rather than once per input channel; what spills instead is the read-only broadcast
// weights (docs/PERFORMANCE.md, "The GEMM's order on an AVX2 CPU"). Every accumulator still
// adds input channels x, y, z, w in that order, so the sums are the same bits.
fn gemm_group(a: Acc32, x: Four, w0: vec4<f32>, w1: vec4<f32>, w2: vec4<f32>, w3: vec4<f32>) -> Acc32 {
    var r = a;
    r.sa = block4(r.sa, x, subgroupBroadcast(w0, 0u), subgroupBroadcast(w0, 2u), subgroupBroadcast(w0, 4u), subgroupBroadcast(w0, 6u));
    r.sb = block4(r.sb, x, subgroupBroadcast(w1, 0u), subgroupBroadcast(w1, 2u), subgroupBroadcast(w1, 4u), subgroupBroadcast(w1, 6u));
    r.sc = block4(r.sc, x, subgroupBroadcast(w0, 1u), subgroupBroadcast(w0, 3u), subgroupBroadcast(w0, 5u), subgroupBroadcast(w0, 7u));
    r.sd = block4(r.sd, x, subgroupBroadcast(w1, 1u), subgroupBroadcast(w1, 3u), subgroupBroadcast(w1, 5u), subgroupBroadcast(w1, 7u));
    r.ha = block4(r.ha, x, subgroupBroadcast(w2, 0u), subgroupBroadcast(w2, 2u), subgroupBroadcast(w2, 4u), subgroupBroadcast(w2, 6u));
    r.hb = block4(r.hb, x, subgroupBroadcast(w3, 0u), subgroupBroadcast(w3, 2u), subgroupBroadcast(w3, 4u), subgroupBroadcast(w3, 6u));
    r.hc = block4(r.hc, x, subgroupBroadcast(w2, 1u), subgroupBroadcast(w2, 3u), subgroupBroadcast(w2, 5u), subgroupBroadcast(w2, 7u));
    r.hd = block4(r.hd, x, subgroupBroadcast(w3, 1u), subgroupBroadcast(w3, 3u), subgroupBroadcast(w3, 5u), subgroupBroadcast(w3, 7u));
    return r;
}

// Stores the 32 output channels (`block`-th group of 32) of tiles t0, t0 + 64, t0 + 128 and
// t0 + 192 at ξ.
fn store_acc32(xi: u32, block: u32, t0: u32, a: Acc32) {
    store_block(xi, 2u * block, t0, a.sa.v0, a.sb.v0, a.sc.v0, a.sd.v0);
    store_block(xi, 2u * block, t0 + 64u, a.sa.v1, a.sb.v1, a.sc.v1, a.sd.v1);
    store_block(xi, 2u * block, t0 + 128u, a.sa.v2, a.sb.v2, a.sc.v2, a.sd.v2);
    store_block(xi, 2u * block, t0 + 192u, a.sa.v3, a.sb.v3, a.sc.v3, a.sd.v3);
    store_block(xi, 2u * block + 1u, t0, a.ha.v0, a.hb.v0, a.hc.v0, a.hd.v0);
    store_block(xi, 2u * block + 1u, t0 + 64u, a.ha.v1, a.hb.v1, a.hc.v1, a.hd.v1);
    store_block(xi, 2u * block + 1u, t0 + 128u, a.ha.v2, a.hb.v2, a.hc.v2, a.hd.v2);
    store_block(xi, 2u * block + 1u, t0 + 192u, a.ha.v3, a.hb.v3, a.hc.v3, a.hd.v3);
}

// The V vec4 of group g (at `v`) for the invocation's 4 tiles, `step` apart.
fn load_tiles(v: u32, step: u32) -> Four {
    return Four(load_input(v), load_input(v + step), load_input(v + 2u * step), load_input(v + 3u * step));
}

// The input groups a GEMM invocation whose first (lowest) tile is t0 runs: all of them, or none
// where every lane of its subgroup holds only padding tiles (past the chunk's `tile_count`, in its
// last workgroup: M there is never read). The same for the whole subgroup, so the broadcasts in
// the loop always see every lane.
fn live_groups(t0: u32, groups: u32) -> u32 {
    return select(0u, groups, subgroupAny(t0 < params.tile_count));
}

// workgroup (32-channel block, ξ, tile block of 256); invocation = tiles t, t + 64, t + 128,
// t + 192 × 32 output channels: 128 accumulators and 8 loads per 512 FMAs (measured ~18 % faster
// than 2 tiles × 32 on lavapipe although the accumulators spill). The channel blocks of one
// (ξ, tile block) are adjacent workgroups, so their V stays in cache.
@compute @workgroup_size(64, 1, 1)
fn winograd_gemm32(
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(local_invocation_index) local: u32,
    @builtin(subgroup_invocation_id) lane: u32,
) {
    let t0 = wg.z * GEMM_TILES + local;
    let xi = wg.y;
    let block = wg.x;
    let groups = params.cin_groups;
    var a = zero_acc32();
    var w = params.weight_offset + ((block * XI_COUNT + xi) * groups) * 32u + (lane & 7u) * 4u;
    var v = m_index(xi, t0, 0u, groups);
    let step = 64u * groups * XI_UNIT;
    let steps = live_groups(t0, groups);
    for (var g = 0u; g < steps; g++) {
        let x = load_tiles(v, step);
        a = gemm_group(a, x, load_weight_texel(w), load_weight_texel(w + 1u), load_weight_texel(w + 2u), load_weight_texel(w + 3u));
        w += 32u;
        v += XI_UNIT;
    }
    if steps > 0u {
        store_acc32(xi, block, t0, a);
    }
}

// workgroup (64-channel block, ξ, tile block of 256); invocation = tiles t, t + 64, t + 128,
// t + 192 × 64 output channels (32-channel weight blocks 2·wg.x and 2·wg.x + 1): 256
// accumulators and 12 loads per 1024 FMAs. On lavapipe every lane's storage load costs ~17 CPU
// cycles per vec4 whatever the address (docs/PERFORMANCE.md), so FMAs per load decide: at 640×512
// the GEMM passes of the 64- and 128-channel layers took 22 % less time than with
// winograd_gemm32, while 4 tiles × 128 channels and 8 tiles × 32 channels were slower. The sums
// run in winograd_gemm32's order, so outputs are the same bits. Layers: cout a multiple of 64.
@compute @workgroup_size(64, 1, 1)
fn winograd_gemm64(
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(local_invocation_index) local: u32,
    @builtin(subgroup_invocation_id) lane: u32,
) {
    let t0 = wg.z * GEMM_TILES + local;
    let xi = wg.y;
    let block = 2u * wg.x;
    let groups = params.cin_groups;
    var a = zero_acc32();
    var b = zero_acc32();
    var w = params.weight_offset + ((block * XI_COUNT + xi) * groups) * 32u + (lane & 7u) * 4u;
    // From one 32-channel weight block to the next.
    let next = XI_COUNT * groups * 32u;
    var v = m_index(xi, t0, 0u, groups);
    let step = 64u * groups * XI_UNIT;
    let steps = live_groups(t0, groups);
    for (var g = 0u; g < steps; g++) {
        let x = load_tiles(v, step);
        a = gemm_group(a, x, load_weight_texel(w), load_weight_texel(w + 1u), load_weight_texel(w + 2u), load_weight_texel(w + 3u));
        b = gemm_group(
            b,
            x,
            load_weight_texel(w + next),
            load_weight_texel(w + next + 1u),
            load_weight_texel(w + next + 2u),
            load_weight_texel(w + next + 3u),
        );
        w += 32u;
        v += XI_UNIT;
    }
    if steps > 0u {
        store_acc32(xi, block, t0, a);
        store_acc32(xi, block + 1u, t0, b);
    }
}

// Aᵀ applied to one line of 8 transformed values: the 6 outputs.
fn output_line(m0: vec4<f32>, m1: vec4<f32>, m2: vec4<f32>, m3: vec4<f32>, m4: vec4<f32>, m5: vec4<f32>, m6: vec4<f32>, m7: vec4<f32>) -> Six {
    let p = m1 + m2;
    let q = m1 - m2;
    let r = m3 + m4;
    let s = m3 - m4;
    let t = m5 + m6;
    let u = m5 - m6;
    return Six(
        m0 + p + r + t,
        q + 0.5 * s + 2.0 * u,
        p + 0.25 * r + 4.0 * t,
        q + 0.125 * s + 8.0 * u,
        p + 0.0625 * r + 16.0 * t,
        q + 0.03125 * s + 32.0 * u + m7,
    );
}

fn store_pixel(row: u32, col: u32, og: u32, v: vec4<f32>) {
    if row < params.out_row0 + params.out_rows && col < params.out_width {
        let i = ((row - params.out_buf_row0) * params.out_width + col) * params.cout_groups + og;
        store_output(i, activate(v, params.leaky));
    }
}

// The 8 values of one row of a transformed tile in M: the two units (`XI_UNIT`) at pair `j` and
// `j + stride`, two pairs each.
fn load_m_row(j: u32, stride: u32) -> Eight {
    let p = load_input_pair(j);
    let q = load_input_pair(j + 1u);
    let r = load_input_pair(j + stride);
    let s = load_input_pair(j + stride + 1u);
    return Eight(p.a, p.b, q.a, q.b, r.a, r.b, s.a, s.b);
}

// The output tile of tile t, group og before its bias: Aᵀ along the rows of M, then along the
// columns; column c of the tile is `c<c>`, its rows v0 … v5.
struct Tile6 {
    c0: Six,
    c1: Six,
    c2: Six,
    c3: Six,
    c4: Six,
    c5: Six,
}

fn output_tile(t: u32, og: u32) -> Tile6 {
    // M by units of 4 ξ (`XI_UNIT`), as V: row a of the transformed tile is units 2·a and 2·a + 1.
    let stride = 2u * params.cout_groups * params.tiles_padded;
    let base = 2u * (t * params.cout_groups + og);
    let m0 = load_m_row(base + 0u * stride, stride);
    let r0 = output_line(m0.v0, m0.v1, m0.v2, m0.v3, m0.v4, m0.v5, m0.v6, m0.v7);
    let m1 = load_m_row(base + 2u * stride, stride);
    let r1 = output_line(m1.v0, m1.v1, m1.v2, m1.v3, m1.v4, m1.v5, m1.v6, m1.v7);
    let m2 = load_m_row(base + 4u * stride, stride);
    let r2 = output_line(m2.v0, m2.v1, m2.v2, m2.v3, m2.v4, m2.v5, m2.v6, m2.v7);
    let m3 = load_m_row(base + 6u * stride, stride);
    let r3 = output_line(m3.v0, m3.v1, m3.v2, m3.v3, m3.v4, m3.v5, m3.v6, m3.v7);
    let m4 = load_m_row(base + 8u * stride, stride);
    let r4 = output_line(m4.v0, m4.v1, m4.v2, m4.v3, m4.v4, m4.v5, m4.v6, m4.v7);
    let m5 = load_m_row(base + 10u * stride, stride);
    let r5 = output_line(m5.v0, m5.v1, m5.v2, m5.v3, m5.v4, m5.v5, m5.v6, m5.v7);
    let m6 = load_m_row(base + 12u * stride, stride);
    let r6 = output_line(m6.v0, m6.v1, m6.v2, m6.v3, m6.v4, m6.v5, m6.v6, m6.v7);
    let m7 = load_m_row(base + 14u * stride, stride);
    let r7 = output_line(m7.v0, m7.v1, m7.v2, m7.v3, m7.v4, m7.v5, m7.v6, m7.v7);
    return Tile6(
        output_line(r0.v0, r1.v0, r2.v0, r3.v0, r4.v0, r5.v0, r6.v0, r7.v0),
        output_line(r0.v1, r1.v1, r2.v1, r3.v1, r4.v1, r5.v1, r6.v1, r7.v1),
        output_line(r0.v2, r1.v2, r2.v2, r3.v2, r4.v2, r5.v2, r6.v2, r7.v2),
        output_line(r0.v3, r1.v3, r2.v3, r3.v3, r4.v3, r5.v3, r6.v3, r7.v3),
        output_line(r0.v4, r1.v4, r2.v4, r3.v4, r4.v4, r5.v4, r6.v4, r7.v4),
        output_line(r0.v5, r1.v5, r2.v5, r3.v5, r4.v5, r5.v5, r6.v5, r7.v5),
    );
}

// Stores pixels (row, col) and (row, col + 1), col even, into the output band in pixel pairs
// (`[(row − out_buf_row0)·out_width/2 + col/2][group][col % 2]`; the canvas width is even).
fn store_pixel_pair(row: u32, col: u32, og: u32, v: vec4<f32>, w: vec4<f32>) {
    if row < params.out_row0 + params.out_rows && col < params.out_width {
        let j = ((row - params.out_buf_row0) * (params.out_width / 2u) + col / 2u) * params.cout_groups + og;
        store_output_pair(j, activate(v, params.leaky), activate(w, params.leaky));
    }
}

// Neighbouring invocations take neighbouring channel groups of one tile. The output is a tensor
// of single pixels (for OPM block 5, which is not Winograd).
@compute @workgroup_size(64, 1, 1)
fn winograd_output(@builtin(global_invocation_id) id: vec3<u32>) {
    let og = id.x % params.cout_groups;
    let t = id.x / params.cout_groups;
    if t >= params.tile_count {
        return;
    }
    let bias = load_weight(params.bias_offset + og);
    let o = output_tile(t, og);
    let row = params.out_row0 + (t / params.tiles_x) * TILE;
    let col = (t % params.tiles_x) * TILE;
    store_pixel(row + 0u, col + 0u, og, o.c0.v0 + bias);
    store_pixel(row + 1u, col + 0u, og, o.c0.v1 + bias);
    store_pixel(row + 2u, col + 0u, og, o.c0.v2 + bias);
    store_pixel(row + 3u, col + 0u, og, o.c0.v3 + bias);
    store_pixel(row + 4u, col + 0u, og, o.c0.v4 + bias);
    store_pixel(row + 5u, col + 0u, og, o.c0.v5 + bias);
    store_pixel(row + 0u, col + 1u, og, o.c1.v0 + bias);
    store_pixel(row + 1u, col + 1u, og, o.c1.v1 + bias);
    store_pixel(row + 2u, col + 1u, og, o.c1.v2 + bias);
    store_pixel(row + 3u, col + 1u, og, o.c1.v3 + bias);
    store_pixel(row + 4u, col + 1u, og, o.c1.v4 + bias);
    store_pixel(row + 5u, col + 1u, og, o.c1.v5 + bias);
    store_pixel(row + 0u, col + 2u, og, o.c2.v0 + bias);
    store_pixel(row + 1u, col + 2u, og, o.c2.v1 + bias);
    store_pixel(row + 2u, col + 2u, og, o.c2.v2 + bias);
    store_pixel(row + 3u, col + 2u, og, o.c2.v3 + bias);
    store_pixel(row + 4u, col + 2u, og, o.c2.v4 + bias);
    store_pixel(row + 5u, col + 2u, og, o.c2.v5 + bias);
    store_pixel(row + 0u, col + 3u, og, o.c3.v0 + bias);
    store_pixel(row + 1u, col + 3u, og, o.c3.v1 + bias);
    store_pixel(row + 2u, col + 3u, og, o.c3.v2 + bias);
    store_pixel(row + 3u, col + 3u, og, o.c3.v3 + bias);
    store_pixel(row + 4u, col + 3u, og, o.c3.v4 + bias);
    store_pixel(row + 5u, col + 3u, og, o.c3.v5 + bias);
    store_pixel(row + 0u, col + 4u, og, o.c4.v0 + bias);
    store_pixel(row + 1u, col + 4u, og, o.c4.v1 + bias);
    store_pixel(row + 2u, col + 4u, og, o.c4.v2 + bias);
    store_pixel(row + 3u, col + 4u, og, o.c4.v3 + bias);
    store_pixel(row + 4u, col + 4u, og, o.c4.v4 + bias);
    store_pixel(row + 5u, col + 4u, og, o.c4.v5 + bias);
    store_pixel(row + 0u, col + 5u, og, o.c5.v0 + bias);
    store_pixel(row + 1u, col + 5u, og, o.c5.v1 + bias);
    store_pixel(row + 2u, col + 5u, og, o.c5.v2 + bias);
    store_pixel(row + 3u, col + 5u, og, o.c5.v3 + bias);
    store_pixel(row + 4u, col + 5u, og, o.c5.v4 + bias);
    store_pixel(row + 5u, col + 5u, og, o.c5.v5 + bias);
}

// As `winograd_output`, writing the output band in pixel pairs for a Winograd layer next
// (`winograd_input_paired`): 18 stores of 32 bytes instead of 36 of 16.
@compute @workgroup_size(64, 1, 1)
fn winograd_output_paired(@builtin(global_invocation_id) id: vec3<u32>) {
    let og = id.x % params.cout_groups;
    let t = id.x / params.cout_groups;
    if t >= params.tile_count {
        return;
    }
    let bias = load_weight(params.bias_offset + og);
    let o = output_tile(t, og);
    let row = params.out_row0 + (t / params.tiles_x) * TILE;
    let col = (t % params.tiles_x) * TILE;
    store_pixel_pair(row + 0u, col + 0u, og, o.c0.v0 + bias, o.c1.v0 + bias);
    store_pixel_pair(row + 1u, col + 0u, og, o.c0.v1 + bias, o.c1.v1 + bias);
    store_pixel_pair(row + 2u, col + 0u, og, o.c0.v2 + bias, o.c1.v2 + bias);
    store_pixel_pair(row + 3u, col + 0u, og, o.c0.v3 + bias, o.c1.v3 + bias);
    store_pixel_pair(row + 4u, col + 0u, og, o.c0.v4 + bias, o.c1.v4 + bias);
    store_pixel_pair(row + 5u, col + 0u, og, o.c0.v5 + bias, o.c1.v5 + bias);
    store_pixel_pair(row + 0u, col + 2u, og, o.c2.v0 + bias, o.c3.v0 + bias);
    store_pixel_pair(row + 1u, col + 2u, og, o.c2.v1 + bias, o.c3.v1 + bias);
    store_pixel_pair(row + 2u, col + 2u, og, o.c2.v2 + bias, o.c3.v2 + bias);
    store_pixel_pair(row + 3u, col + 2u, og, o.c2.v3 + bias, o.c3.v3 + bias);
    store_pixel_pair(row + 4u, col + 2u, og, o.c2.v4 + bias, o.c3.v4 + bias);
    store_pixel_pair(row + 5u, col + 2u, og, o.c2.v5 + bias, o.c3.v5 + bias);
    store_pixel_pair(row + 0u, col + 4u, og, o.c4.v0 + bias, o.c5.v0 + bias);
    store_pixel_pair(row + 1u, col + 4u, og, o.c4.v1 + bias, o.c5.v1 + bias);
    store_pixel_pair(row + 2u, col + 4u, og, o.c4.v2 + bias, o.c5.v2 + bias);
    store_pixel_pair(row + 3u, col + 4u, og, o.c4.v3 + bias, o.c5.v3 + bias);
    store_pixel_pair(row + 4u, col + 4u, og, o.c4.v4 + bias, o.c5.v4 + bias);
    store_pixel_pair(row + 5u, col + 4u, og, o.c4.v5 + bias, o.c5.v5 + bias);
}
