// The input transform of Winograd F(6×6, 3×3) (shaders/winograd_common.wgsl): each
// invocation takes one channel group of one tile, loads the 8×8 input patch and writes
// V = Bᵀ d B to V (the output binding) by units of 4 ξ. The entry point is `winograd_input`,
// reading a tensor of single pixels (OPM block 0's output where block 0 runs on the direct
// kernel), or `winograd_input_paired` where the host defines PIXEL_PAIRS, reading a tensor in
// pixel pairs (what `winograd_output_paired` and `conv3x3_tiled16_opm_input_paired` write).
#import common
#import storage
#import winograd_common

// The uniform, the constants and Eight: shaders/winograd_common.wgsl; the storage bindings and
// their accessors: shaders/storage.wgsl.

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

#ifdef PIXEL_PAIRS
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

// Row y after Bᵀ of a patch whose first column is x, from a tensor in pixel pairs: a tile's
// patch starts at an odd column (x = 6·tx − 1), so its 8 columns are the second half of pair
// p0 = (x − 1) / 2, pairs p0 + 1 … p0 + 3 and the first half of p0 + 4: 5 loads per row
// instead of 8.
fn patch_row(y: i32, x: i32, g: u32) -> Eight {
    let p0 = (x - 1) / 2;
    let q0 = pixel_pair(y, p0, g);
    let q1 = pixel_pair(y, p0 + 1, g);
    let q2 = pixel_pair(y, p0 + 2, g);
    let q3 = pixel_pair(y, p0 + 3, g);
    let q4 = pixel_pair(y, p0 + 4, g);
    return input_line(q0.b, q1.a, q1.b, q2.a, q2.b, q3.a, q3.b, q4.a);
}
#else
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
#endif

// The rows of the patch whose top left sample is (y, x) (`patch_row`).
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
// contiguous, and their stores 32 bytes at a time.
@compute @workgroup_size(64, 1, 1)
#ifdef PIXEL_PAIRS
fn winograd_input_paired(@builtin(global_invocation_id) id: vec3<u32>) {
#else
fn winograd_input(@builtin(global_invocation_id) id: vec3<u32>) {
#endif
    let at = tile_group(id.x, params.cin_groups);
    if at.live {
        store_v(at.tile, at.group, patch_rows(i32(at.row) - 1, i32(at.col) - 1, at.group));
    }
}
