// The output transform of Winograd F(6×6, 3×3) (shaders/winograd_common.wgsl): each
// invocation takes one channel group of one tile, reads its M (the input binding) a unit of 4 ξ
// at a time and stores y = Aᵀ M A + bias, LeakyReLU, into the output band. The entry point is
// `winograd_output`, writing single pixels (for OPM block 5, which is not Winograd), or
// `winograd_output_paired` where the host defines PIXEL_PAIRS, writing pixel pairs for a
// Winograd layer next (`winograd_input_paired`): 18 stores of 32 bytes instead of 36 of 16.
#import common
#import storage
#import winograd_common

// The uniform, the constants and Eight: shaders/winograd_common.wgsl; the storage bindings and
// their accessors: shaders/storage.wgsl.

// Six outputs: one line of an output tile.
struct Six {
    v0: vec4<f32>,
    v1: vec4<f32>,
    v2: vec4<f32>,
    v3: vec4<f32>,
    v4: vec4<f32>,
    v5: vec4<f32>,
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

#ifdef PIXEL_PAIRS
// Stores pixels (row, col) and (row, col + 1), col even, into the output band in pixel pairs
// (`[(row − out_buf_row0)·out_width/2 + col/2][group][col % 2]`; the canvas width is even).
fn store_pixel_pair(row: u32, col: u32, og: u32, v: vec4<f32>, w: vec4<f32>) {
    if row < params.out_row0 + params.out_rows && col < params.out_width {
        let j = ((row - params.out_buf_row0) * (params.out_width / 2u) + col / 2u) * params.cout_groups + og;
        store_output_pair(j, activate(v, params.leaky), activate(w, params.leaky));
    }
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

// The tile (`o`, origin (row, col)) plus `bias`, in pixel pairs.
fn store_tile(row: u32, col: u32, og: u32, o: Tile6, bias: vec4<f32>) {
    store_column_pair(row, col, og, o.c0, o.c1, bias);
    store_column_pair(row, col + 2u, og, o.c2, o.c3, bias);
    store_column_pair(row, col + 4u, og, o.c4, o.c5, bias);
}
#else
fn store_pixel(row: u32, col: u32, og: u32, v: vec4<f32>) {
    if row < params.out_row0 + params.out_rows && col < params.out_width {
        let i = ((row - params.out_buf_row0) * params.out_width + col) * params.cout_groups + og;
        store_output(i, activate(v, params.leaky));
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

// The tile (`o`, origin (row, col)) plus `bias`, as single pixels.
fn store_tile(row: u32, col: u32, og: u32, o: Tile6, bias: vec4<f32>) {
    store_column(row, col, og, o.c0, bias);
    store_column(row, col + 1u, og, o.c1, bias);
    store_column(row, col + 2u, og, o.c2, bias);
    store_column(row, col + 3u, og, o.c3, bias);
    store_column(row, col + 4u, og, o.c4, bias);
    store_column(row, col + 5u, og, o.c5, bias);
}
#endif

// Neighbouring invocations take neighbouring channel groups of one tile.
@compute @workgroup_size(64, 1, 1)
#ifdef PIXEL_PAIRS
fn winograd_output_paired(@builtin(global_invocation_id) id: vec3<u32>) {
#else
fn winograd_output(@builtin(global_invocation_id) id: vec3<u32>) {
#endif
    let at = tile_group(id.x, params.cout_groups);
    if at.live {
        let bias = load_weight(params.bias_offset + at.group);
        store_tile(at.row, at.col, at.group, output_tile(at.tile, at.group), bias);
    }
}
