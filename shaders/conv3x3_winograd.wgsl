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
// vec4), or, for `winograd_input_paired` and `winograd_output_paired` (into a Winograd layer
// from a Winograd layer or the tiled block 0, `conv3x3_tiled16_opm_input_paired`), in pixel
// pairs: `[(row − row0)·width/2 + col/2][group][col % 2]`.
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

// Row y after Bᵀ of a patch whose first column is x, from a tensor of single pixels.
fn patch_row(y: i32, x: i32, g: u32) -> Eight {
    return input_line(
        pixel(y, x, g),
        pixel(y, x + 1, g),
        pixel(y, x + 2, g),
        pixel(y, x + 3, g),
        pixel(y, x + 4, g),
        pixel(y, x + 5, g),
        pixel(y, x + 6, g),
        pixel(y, x + 7, g),
    );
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

// As `patch_row`, from a tensor in pixel pairs: a tile's patch starts at an odd column
// (6·tx − 1), so its 8 columns are the second half of pair p0, pairs p0 + 1 … p0 + 3 and the
// first half of p0 + 4: 5 loads per row instead of 8.
fn paired_row(y: i32, p0: i32, g: u32) -> Eight {
    let q0 = pixel_pair(y, p0, g);
    let q1 = pixel_pair(y, p0 + 1, g);
    let q2 = pixel_pair(y, p0 + 2, g);
    let q3 = pixel_pair(y, p0 + 3, g);
    let q4 = pixel_pair(y, p0 + 4, g);
    return input_line(q0.b, q1.a, q1.b, q2.a, q2.b, q3.a, q3.b, q4.a);
}

// The rows of the patch whose top left sample is (y, x), from single pixels (`patch_row`). The
// paired builder below is its own function, not a flag: an entry point may statically use only
// one view of a binding (storage_u64.wgsl's `input` or `input_pairs`).
fn patch_rows(y: i32, x: i32, g: u32) -> Rows8 {
    return Rows8(
        patch_row(y, x, g),
        patch_row(y + 1, x, g),
        patch_row(y + 2, x, g),
        patch_row(y + 3, x, g),
        patch_row(y + 4, x, g),
        patch_row(y + 5, x, g),
        patch_row(y + 6, x, g),
        patch_row(y + 7, x, g),
    );
}

// As `patch_rows`, from pixel pairs, pair p0 holding the patch's first column (`paired_row`).
fn patch_rows_paired(y: i32, p0: i32, g: u32) -> Rows8 {
    return Rows8(
        paired_row(y, p0, g),
        paired_row(y + 1, p0, g),
        paired_row(y + 2, p0, g),
        paired_row(y + 3, p0, g),
        paired_row(y + 4, p0, g),
        paired_row(y + 5, p0, g),
        paired_row(y + 6, p0, g),
        paired_row(y + 7, p0, g),
    );
}

// Stores columns 4p … 4p + 3 of a transformed patch (`a` … `d`, each after Bᵀ): their row r is
// unit 2·r + p of V, at pair `j` + 2·r·`stride` where `j` holds unit p.
fn store_v_columns(j: u32, stride: u32, a: Eight, b: Eight, c: Eight, d: Eight) {
    store_v_unit(j, a.v0, b.v0, c.v0, d.v0);
    store_v_unit(j + 2u * stride, a.v1, b.v1, c.v1, d.v1);
    store_v_unit(j + 4u * stride, a.v2, b.v2, c.v2, d.v2);
    store_v_unit(j + 6u * stride, a.v3, b.v3, c.v3, d.v3);
    store_v_unit(j + 8u * stride, a.v4, b.v4, c.v4, d.v4);
    store_v_unit(j + 10u * stride, a.v5, b.v5, c.v5, d.v5);
    store_v_unit(j + 12u * stride, a.v6, b.v6, c.v6, d.v6);
    store_v_unit(j + 14u * stride, a.v7, b.v7, c.v7, d.v7);
}

// Bᵀ along the columns of `r`, and V of tile t, group g stored by units of 4 ξ (`XI_UNIT`):
// unit 2·a + p holds row a's columns 4p … 4p + 3, as two pairs.
fn store_v(t: u32, g: u32, r: Rows8) {
    let stride = 2u * params.cin_groups * params.tiles_padded;
    let base = 2u * (t * params.cin_groups + g);
    store_v_columns(
        base,
        stride,
        input_line(r.r0.v0, r.r1.v0, r.r2.v0, r.r3.v0, r.r4.v0, r.r5.v0, r.r6.v0, r.r7.v0),
        input_line(r.r0.v1, r.r1.v1, r.r2.v1, r.r3.v1, r.r4.v1, r.r5.v1, r.r6.v1, r.r7.v1),
        input_line(r.r0.v2, r.r1.v2, r.r2.v2, r.r3.v2, r.r4.v2, r.r5.v2, r.r6.v2, r.r7.v2),
        input_line(r.r0.v3, r.r1.v3, r.r2.v3, r.r3.v3, r.r4.v3, r.r5.v3, r.r6.v3, r.r7.v3),
    );
    store_v_columns(
        base + stride,
        stride,
        input_line(r.r0.v4, r.r1.v4, r.r2.v4, r.r3.v4, r.r4.v4, r.r5.v4, r.r6.v4, r.r7.v4),
        input_line(r.r0.v5, r.r1.v5, r.r2.v5, r.r3.v5, r.r4.v5, r.r5.v5, r.r6.v5, r.r7.v5),
        input_line(r.r0.v6, r.r1.v6, r.r2.v6, r.r3.v6, r.r4.v6, r.r5.v6, r.r6.v6, r.r7.v6),
        input_line(r.r0.v7, r.r1.v7, r.r2.v7, r.r3.v7, r.r4.v7, r.r5.v7, r.r6.v7, r.r7.v7),
    );
}

// Neighbouring invocations take neighbouring channel groups of one tile, so their loads are
// contiguous, and their stores 32 bytes at a time. The input is a tensor of single pixels (OPM
// block 0's output where block 0 runs on the direct kernel).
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

// Row a of M after Aᵀ along it, for the units at pair `j` and `j + stride` (`load_m_row`).
fn transformed_row(j: u32, stride: u32) -> Six {
    let m = load_m_row(j, stride);
    return output_line(m.v0, m.v1, m.v2, m.v3, m.v4, m.v5, m.v6, m.v7);
}

fn output_tile(t: u32, og: u32) -> Tile6 {
    // M by units of 4 ξ (`XI_UNIT`), as V: row a of the transformed tile is units 2·a and 2·a + 1.
    let stride = 2u * params.cout_groups * params.tiles_padded;
    let base = 2u * (t * params.cout_groups + og);
    let r0 = transformed_row(base + 0u * stride, stride);
    let r1 = transformed_row(base + 2u * stride, stride);
    let r2 = transformed_row(base + 4u * stride, stride);
    let r3 = transformed_row(base + 6u * stride, stride);
    let r4 = transformed_row(base + 8u * stride, stride);
    let r5 = transformed_row(base + 10u * stride, stride);
    let r6 = transformed_row(base + 12u * stride, stride);
    let r7 = transformed_row(base + 14u * stride, stride);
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

// Column `col` of an output tile whose top row is `row` (rows `c.v0` … `c.v5`) plus `bias`,
// stored as single pixels.
fn store_column(row: u32, col: u32, og: u32, c: Six, bias: vec4<f32>) {
    store_pixel(row, col, og, c.v0 + bias);
    store_pixel(row + 1u, col, og, c.v1 + bias);
    store_pixel(row + 2u, col, og, c.v2 + bias);
    store_pixel(row + 3u, col, og, c.v3 + bias);
    store_pixel(row + 4u, col, og, c.v4 + bias);
    store_pixel(row + 5u, col, og, c.v5 + bias);
}

// Columns `col` (`c`, col even) and `col + 1` (`d`) of an output tile plus `bias`, stored as
// pixel pairs.
fn store_column_pair(row: u32, col: u32, og: u32, c: Six, d: Six, bias: vec4<f32>) {
    store_pixel_pair(row, col, og, c.v0 + bias, d.v0 + bias);
    store_pixel_pair(row + 1u, col, og, c.v1 + bias, d.v1 + bias);
    store_pixel_pair(row + 2u, col, og, c.v2 + bias, d.v2 + bias);
    store_pixel_pair(row + 3u, col, og, c.v3 + bias, d.v3 + bias);
    store_pixel_pair(row + 4u, col, og, c.v4 + bias, d.v4 + bias);
    store_pixel_pair(row + 5u, col, og, c.v5 + bias, d.v5 + bias);
}

// Neighbouring invocations take neighbouring channel groups of one tile. The output is a tensor
// of single pixels (for OPM block 5, which is not Winograd). The paired entry point below
// repeats the head because an entry point may statically use only one view of a binding.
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
    store_column(row, col, og, o.c0, bias);
    store_column(row, col + 1u, og, o.c1, bias);
    store_column(row, col + 2u, og, o.c2, bias);
    store_column(row, col + 3u, og, o.c3, bias);
    store_column(row, col + 4u, og, o.c4, bias);
    store_column(row, col + 5u, og, o.c5, bias);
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
    store_column_pair(row, col, og, o.c0, o.c1, bias);
    store_column_pair(row, col + 2u, og, o.c2, o.c3, bias);
    store_column_pair(row, col + 4u, og, o.c4, o.c5, bias);
}
