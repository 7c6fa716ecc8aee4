// Register-tiled 3×3 convolution: 2×2 output pixels × 16 output channels (two pairs of 8) per
// invocation, with the weights spread over a subgroup and shared through subgroupBroadcast.
//
// Why this shape: on CPU adapters (lavapipe) every storage-buffer load is a per-lane loop, so a
// load costs tens of FMAs. A 2×2 block reads a 4×4 input patch (16 loads for 36 pixel-taps, the
// direct kernel does 36), one vec4 weight load per lane gives the whole subgroup the 32
// weights of a tap (4 input × 8 output channels) instead of 32 redundant uniform loads, and
// each loaded pixel feeds both pairs. Needs a subgroup size of at least 8; every invocation runs
// the loop (no early return) so the broadcasts see all lanes.
//
// Entry points:
//   conv3x3_tiled16              generic stride-1 layer: `input` → `output`
//   conv3x3_tiled16_opm_input    OPM block 0: reads the packed frame [r g b d | s M 0 0], and
//       adds the position channels' precomputed terms (`add_position_terms`) instead of
//       convolving them
//   conv3x3_tiled16_opm_input_paired   the same, writing its output in pixel pairs for a
//       Winograd block 1 (`winograd_input_paired`, winograd_input.wgsl)
//   conv3x3_tiled16_stride2      stride 2 (the DRM's conv1, conv3)
// The first three are one entry point assembled with the host's defines (none, OPM_INPUT,
// OPM_INPUT and PIXEL_PAIRS); stride 2 is in the module without them. The DRM head is
// conv3x3_tiled_head.wgsl.
// Layers whose cout is not a multiple of 16 (the DRM's: 12) pad their last pairs with zero
// weights (`pack_weights` packs an even number of pairs); the padding is neither biased nor
// stored.
//
// Tensors and band rows as in conv3x3.wgsl; the paired entry point's output is in pixel pairs,
// `[(row − row0)·width/2 + col/2][group][col % 2]` (the canvas width is a multiple of 4).
// Weights: [pair][tap][g][lane 0..7] vec4, where lane l of output-channel pair `pair` is output
// channel 8·pair + l and the vec4 holds input channels 4g … 4g+3 (src/gpu/kernels/tiled.rs
// `pack_weights`). The bias is the direct layout's, per group.
#import common
#import storage
#import tiled_input
#import broadcast
#import subgroup_entry

// The uniform (binding 0) and `pixel`: shaders/tiled_input.wgsl. Weights (binding 1), input (2),
// output (3) and the extra tensor (4: the position buffer, whose precomputed terms after the
// sine tables only conv3x3_tiled16_opm_input reads) come from shaders/storage.wgsl, read and
// written through its accessors. The taps' weights are read as texels of the weight texture
// (binding 5), the biases from binding 1.

// The pair's upper half is padding where cout is not a multiple of 8 (the DRM's layers).
fn store(row: u32, col: u32, og: u32, p: Pair) {
    if row < params.out_row0 + params.out_rows && col < params.out_width {
        let base = ((row - params.out_buf_row0) * params.out_width + col) * params.cout_groups + og;
        store_output(base, activate(p.lo, params.leaky));
        if og + 1u < params.cout_groups {
            store_output(base + 1u, activate(p.hi, params.leaky));
        }
    }
}

// The bias of output-channel pair `og / 2` (zero in the padded half).
fn pair_bias(og: u32) -> Pair {
    let hi = load_weight(params.bias_offset + min(og + 1u, params.cout_groups - 1u));
    return Pair(load_weight(params.bias_offset + og), select(vec4<f32>(0.0), hi, og + 1u < params.cout_groups));
}

// The 4×4 input patch of a stride-1 2×2 output tile (row y + r, column x + c as `xrc`), one
// channel group.
struct Patch4 {
    x00: vec4<f32>, x01: vec4<f32>, x02: vec4<f32>, x03: vec4<f32>,
    x10: vec4<f32>, x11: vec4<f32>, x12: vec4<f32>, x13: vec4<f32>,
    x20: vec4<f32>, x21: vec4<f32>, x22: vec4<f32>, x23: vec4<f32>,
    x30: vec4<f32>, x31: vec4<f32>, x32: vec4<f32>, x33: vec4<f32>,
}

fn patch4(source: u32, y: i32, x: i32, g: u32) -> Patch4 {
    return Patch4(
        pixel(source, y, x, g), pixel(source, y, x + 1, g), pixel(source, y, x + 2, g), pixel(source, y, x + 3, g),
        pixel(source, y + 1, x, g), pixel(source, y + 1, x + 1, g), pixel(source, y + 1, x + 2, g), pixel(source, y + 1, x + 3, g),
        pixel(source, y + 2, x, g), pixel(source, y + 2, x + 1, g), pixel(source, y + 2, x + 2, g), pixel(source, y + 2, x + 3, g),
        pixel(source, y + 3, x, g), pixel(source, y + 3, x + 1, g), pixel(source, y + 3, x + 2, g), pixel(source, y + 3, x + 3, g),
    );
}

// The 5×5 input patch of a stride-2 2×2 output tile, one channel group: the stride-1 tile's
// 4×4 (`q`) and its fifth column and row.
struct Patch5 {
    q: Patch4,
    x04: vec4<f32>, x14: vec4<f32>, x24: vec4<f32>, x34: vec4<f32>,
    x40: vec4<f32>, x41: vec4<f32>, x42: vec4<f32>, x43: vec4<f32>, x44: vec4<f32>,
}

fn patch5(source: u32, y: i32, x: i32, g: u32) -> Patch5 {
    return Patch5(
        patch4(source, y, x, g),
        pixel(source, y, x + 4, g), pixel(source, y + 1, x + 4, g), pixel(source, y + 2, x + 4, g), pixel(source, y + 3, x + 4, g),
        pixel(source, y + 4, x, g), pixel(source, y + 4, x + 1, g), pixel(source, y + 4, x + 2, g), pixel(source, y + 4, x + 3, g), pixel(source, y + 4, x + 4, g),
    );
}

// Sixteen output channels of one pixel: two pairs.
struct Quad {
    a: Pair,
    b: Pair,
}

// One weight per lane spread over the subgroup: input channel 0 of a tap for output channels
// 0–3 (`lo`) and 4–7 (`hi`) of a pair.
struct Tap1 {
    lo: vec4<f32>,
    hi: vec4<f32>,
}

fn spread1(w: f32) -> Tap1 {
    return Tap1(lo4(w), hi4(w));
}

fn mac1(q: Quad, x: f32, ta: Tap1, tb: Tap1) -> Quad {
    let v = vec4<f32>(x);
    return Quad(Pair(fma(ta.lo, v, q.a.lo), fma(ta.hi, v, q.a.hi)), Pair(fma(tb.lo, v, q.b.lo), fma(tb.hi, v, q.b.hi)));
}

// A 2×2 tile × 16 channels.
struct Tile16 {
    a00: Quad,
    a01: Quad,
    a10: Quad,
    a11: Quad,
}

// One tap for a 2×2 tile × 16 channels: this lane's weight vec4 of pair a (`wa`) and pair b
// (`wb`) spread over the subgroup (`tap_pixels4`), times the tile's 4 input pixels: pair a's
// 8 channels of the 4 pixels, then pair b's.
fn tap16(t: Tile16, x00: vec4<f32>, x01: vec4<f32>, x10: vec4<f32>, x11: vec4<f32>, wa: vec4<f32>, wb: vec4<f32>) -> Tile16 {
    let a = tap_pixels4(Pixels4(t.a00.a, t.a01.a, t.a10.a, t.a11.a), x00, x01, x10, x11, wa);
    let b = tap_pixels4(Pixels4(t.a00.b, t.a01.b, t.a10.b, t.a11.b), x00, x01, x10, x11, wb);
    return Tile16(Quad(a.p0, b.p0), Quad(a.p1, b.p1), Quad(a.p2, b.p2), Quad(a.p3, b.p3));
}

// One tap of `stereo_group`: this lane's weight of pair a (at `wa`) and pair b (at `wb`) spread
// over the subgroup, times the tile's 4 stereo values.
fn stereo_tap(t: Tile16, s00: f32, s01: f32, s10: f32, s11: f32, wa: u32, wb: u32) -> Tile16 {
    let ta = spread1(load_weight_x(wa));
    let tb = spread1(load_weight_x(wb));
    return Tile16(mac1(t.a00, s00, ta, tb), mac1(t.a01, s01, ta, tb), mac1(t.a10, s10, ta, tb), mac1(t.a11, s11, ta, tb));
}

// OPM block 0's second input group, whose only channel is s (lanes M, 0, 0 have zero weights):
// one scalar per pixel and one weight per lane and tap, a quarter of a full group's work.
fn stereo_group(t: Tile16, y: i32, x: i32, wa: u32, wb: u32, tap_stride: u32) -> Tile16 {
    let s00 = pixel(SOURCE_OPM_INPUT, y, x, 1u).x;
    let s01 = pixel(SOURCE_OPM_INPUT, y, x + 1, 1u).x;
    let s02 = pixel(SOURCE_OPM_INPUT, y, x + 2, 1u).x;
    let s03 = pixel(SOURCE_OPM_INPUT, y, x + 3, 1u).x;
    let s10 = pixel(SOURCE_OPM_INPUT, y + 1, x, 1u).x;
    let s11 = pixel(SOURCE_OPM_INPUT, y + 1, x + 1, 1u).x;
    let s12 = pixel(SOURCE_OPM_INPUT, y + 1, x + 2, 1u).x;
    let s13 = pixel(SOURCE_OPM_INPUT, y + 1, x + 3, 1u).x;
    let s20 = pixel(SOURCE_OPM_INPUT, y + 2, x, 1u).x;
    let s21 = pixel(SOURCE_OPM_INPUT, y + 2, x + 1, 1u).x;
    let s22 = pixel(SOURCE_OPM_INPUT, y + 2, x + 2, 1u).x;
    let s23 = pixel(SOURCE_OPM_INPUT, y + 2, x + 3, 1u).x;
    let s30 = pixel(SOURCE_OPM_INPUT, y + 3, x, 1u).x;
    let s31 = pixel(SOURCE_OPM_INPUT, y + 3, x + 1, 1u).x;
    let s32 = pixel(SOURCE_OPM_INPUT, y + 3, x + 2, 1u).x;
    let s33 = pixel(SOURCE_OPM_INPUT, y + 3, x + 3, 1u).x;
    var r = t;
    r = stereo_tap(r, s00, s01, s10, s11, wa, wb);
    r = stereo_tap(r, s01, s02, s11, s12, wa + tap_stride, wb + tap_stride);
    r = stereo_tap(r, s02, s03, s12, s13, wa + 2u * tap_stride, wb + 2u * tap_stride);
    r = stereo_tap(r, s10, s11, s20, s21, wa + 3u * tap_stride, wb + 3u * tap_stride);
    r = stereo_tap(r, s11, s12, s21, s22, wa + 4u * tap_stride, wb + 4u * tap_stride);
    r = stereo_tap(r, s12, s13, s22, s23, wa + 5u * tap_stride, wb + 5u * tap_stride);
    r = stereo_tap(r, s20, s21, s30, s31, wa + 6u * tap_stride, wb + 6u * tap_stride);
    r = stereo_tap(r, s21, s22, s31, s32, wa + 7u * tap_stride, wb + 7u * tap_stride);
    r = stereo_tap(r, s22, s23, s32, s33, wa + 8u * tap_stride, wb + 8u * tap_stride);
    return r;
}

// The accumulators `a` plus a pixel's row term and column term (their sum first, as the terms
// are one convolution).
fn add_terms(a: Quad, rt: Quad, ct: Quad) -> Quad {
    return Quad(
        Pair(a.a.lo + (rt.a.lo + ct.a.lo), a.a.hi + (rt.a.hi + ct.a.hi)),
        Pair(a.b.lo + (rt.b.lo + ct.b.lo), a.b.hi + (rt.b.hi + ct.b.hi)),
    );
}

// Which column (row) taps of a 3×3 window at line `i` of `len` stay inside the canvas: 0 for the
// first line, 2 for the last, 1 between (src/gpu/kernels/tiled.rs `position_terms`).
fn edge(i: u32, len: u32) -> u32 {
    return select(select(1u, 2u, i + 1u == len), 0u, i == 0u);
}

// One precomputed position term: output groups og … og+3 from vec4 `i` of the extra tensor.
fn term(i: u32) -> Quad {
    return Quad(Pair(load_extra(i), load_extra(i + 1u)), Pair(load_extra(i + 2u), load_extra(i + 3u)));
}

// One axis's terms for the tile (row terms: lines i0, i1 = its rows, e0, e1 = which column taps
// its columns have; column terms: lines = its columns, edges = its rows), from `first`, the axis's
// first term: `i<a>e<b>` for line i<a> and edge e<b>. The two edges differ only at the canvas's
// first or last line, so the second two loads happen only there, in a branch the other lanes skip.
struct AxisTerms {
    i0e0: Quad,
    i1e0: Quad,
    i0e1: Quad,
    i1e1: Quad,
}

fn axis_terms(first: u32, i0: u32, i1: u32, e0: u32, e1: u32, og: u32) -> AxisTerms {
    let groups = params.cout_groups;
    var r = AxisTerms();
    r.i0e0 = term(first + (i0 * 3u + e0) * groups + og);
    r.i1e0 = term(first + (i1 * 3u + e0) * groups + og);
    r.i0e1 = r.i0e0;
    r.i1e1 = r.i1e0;
    if e1 != e0 {
        r.i0e1 = term(first + (i0 * 3u + e1) * groups + og);
        r.i1e1 = term(first + (i1 * 3u + e1) * groups + og);
    }
    return r;
}

// Block 0's position channels convolved over the 2×2 tile at (row, col), added to its
// accumulators. The map is separable, so at each pixel this is a row term (by the row, and which
// column taps exist: `edge`) plus a column term, precomputed per plan after the position
// tables. The tile's two columns share their row terms unless one of them is the canvas's first
// or last column, and its two rows their column terms likewise, so the second loads happen only
// there, in a branch the other lanes skip (16 loads per tile instead of 32). Pixels beyond the
// canvas read the edge's terms (they are not stored).
fn add_position_terms(t: Tile16, row: u32, col: u32, og: u32) -> Tile16 {
    let h = params.in_height;
    let w = params.in_width;
    let groups = params.cout_groups;
    let r0 = min(row, h - 1u);
    let r1 = min(row + 1u, h - 1u);
    let c0 = min(col, w - 1u);
    let c1 = min(col + 1u, w - 1u);
    let er0 = edge(r0, h);
    let er1 = edge(r1, h);
    let ec0 = edge(c0, w);
    let ec1 = edge(c1, w);
    let row_terms = (h + w) * params.pos_per_axis / 4u;
    let col_terms = row_terms + h * 3u * groups;
    let rt = axis_terms(row_terms, r0, r1, ec0, ec1, og);
    let ct = axis_terms(col_terms, c0, c1, er0, er1, og);
    return Tile16(
        add_terms(t.a00, rt.i0e0, ct.i0e0),
        add_terms(t.a01, rt.i0e1, ct.i1e0),
        add_terms(t.a10, rt.i1e0, ct.i0e1),
        add_terms(t.a11, rt.i1e1, ct.i1e1),
    );
}

// One kernel row on the 2×2 tile: its taps k, k + 1, k + 2 (this lane's weight texels of pair a
// at `wa`, `wa + tap_stride`, `wa + 2·tap_stride`, of pair b from `wb`), tap k + j reading input
// pixel `a<j>` for the tile's top-left output pixel, `b<j>` top-right, `c<j>` bottom-left and
// `d<j>` bottom-right.
fn kernel_row(
    t: Tile16,
    a0: vec4<f32>, a1: vec4<f32>, a2: vec4<f32>,
    b0: vec4<f32>, b1: vec4<f32>, b2: vec4<f32>,
    c0: vec4<f32>, c1: vec4<f32>, c2: vec4<f32>,
    d0: vec4<f32>, d1: vec4<f32>, d2: vec4<f32>,
    wa: u32,
    wb: u32,
    tap_stride: u32,
) -> Tile16 {
    let r = tap16(t, a0, b0, c0, d0, load_weight_texel(wa), load_weight_texel(wb));
    let s = tap16(r, a1, b1, c1, d1, load_weight_texel(wa + tap_stride), load_weight_texel(wb + tap_stride));
    return tap16(s, a2, b2, c2, d2, load_weight_texel(wa + 2u * tap_stride), load_weight_texel(wb + 2u * tap_stride));
}

// One input group `g` of `run16`: the 2×2 tile's 4×4 input patch times the group's 9 taps
// (this lane's weight vec4 of pair a at `wa`, of pair b at `wb`), kernel row by kernel row.
fn group16(t: Tile16, source: u32, y: i32, x: i32, g: u32, wa: u32, wb: u32, tap_stride: u32) -> Tile16 {
    let p = patch4(source, y, x, g);
    let row_stride = 3u * tap_stride;
    let r0 = kernel_row(t, p.x00, p.x01, p.x02, p.x01, p.x02, p.x03, p.x10, p.x11, p.x12, p.x11, p.x12, p.x13, wa, wb, tap_stride);
    let r1 = kernel_row(r0, p.x10, p.x11, p.x12, p.x11, p.x12, p.x13, p.x20, p.x21, p.x22, p.x21, p.x22, p.x23, wa + row_stride, wb + row_stride, tap_stride);
    return kernel_row(r1, p.x20, p.x21, p.x22, p.x21, p.x22, p.x23, p.x30, p.x31, p.x32, p.x31, p.x32, p.x33, wa + 2u * row_stride, wb + 2u * row_stride, tap_stride);
}

// A 2×2 tile of 16 channels and where it goes: rows `row`, `row + 1`, columns `col`, `col + 1`
// (`col` even), output groups og … og+3.
struct Tile16At {
    t: Tile16,
    row: u32,
    col: u32,
    og: u32,
}

// The tile of invocation `inv` (a workgroup is 8 × 8 tiles of one pair of output-channel pairs,
// `wg.z`), its accumulators at the bias.
fn tile16_at(inv: SubgroupInvocation) -> Tile16At {
    let og = inv.wg.z * 4u;
    let row = params.out_row0 + (inv.wg.y * 8u + inv.local / 8u) * 2u;
    let col = (inv.wg.x * 8u + inv.local % 8u) * 2u;
    let bias = Quad(pair_bias(og), pair_bias(og + 2u));
    return Tile16At(Tile16(bias, bias, bias, bias), row, col, og);
}

// This lane's weight texel of input group 0, tap 0 of the pair of output groups og, og + 1; its
// taps are `tap_stride` = cin_groups · 8 apart, the next pair's 9 taps later.
fn pair_weights(og: u32, lane: u32, tap_stride: u32) -> u32 {
    return params.weight_offset + (og / 2u) * 9u * tap_stride + (lane & 7u);
}

// A stride-1 layer: 2×2 px × two output-channel pairs (16 channels) per invocation, so every
// input load feeds the FMAs of both (measured 1.3–1.5× faster than one pair per invocation).
// The entry point stores the tile (`store16` or `store16_paired`: one view of the output
// binding per entry point).
fn run16(source: u32, inv: SubgroupInvocation) -> Tile16At {
    var r = tile16_at(inv);
    let y = i32(r.row) - 1;
    let x = i32(r.col) - 1;
    let tap_stride = params.cin_groups * 8u;
    var wa = pair_weights(r.og, inv.lane, tap_stride);
    var wb = wa + 9u * tap_stride;
    if source == SOURCE_OPM_INPUT {
        // OPM block 0: the frame's first group (r g b d), at a constant g so that `pixel` folds
        // to its one load; its second (s alone) in `stereo_group`; its position groups from the
        // precomputed terms.
        r.t = group16(r.t, SOURCE_OPM_INPUT, y, x, 0u, wa, wb, tap_stride);
        r.t = stereo_group(r.t, y, x, wa + 8u, wb + 8u, tap_stride);
        if params.pos_per_axis > 0u {
            r.t = add_position_terms(r.t, r.row, r.col, r.og);
        }
    } else {
        for (var g = 0u; g < params.cin_groups; g++) {
            r.t = group16(r.t, SOURCE_TENSOR, y, x, g, wa, wb, tap_stride);
            wa += 8u;
            wb += 8u;
        }
    }
    return r;
}

// The 2×2 tile's 16 channels from output group `og` on; the second pair's upper half is
// padding (not stored) in the DRM's 12-channel layers, the whole pair where cout ≤ 8.
fn store16(row: u32, col: u32, og: u32, t: Tile16) {
    store(row, col, og, t.a00.a);
    store(row, col + 1u, og, t.a01.a);
    store(row + 1u, col, og, t.a10.a);
    store(row + 1u, col + 1u, og, t.a11.a);
    if og + 2u < params.cout_groups {
        store(row, col, og + 2u, t.a00.b);
        store(row, col + 1u, og + 2u, t.a01.b);
        store(row + 1u, col, og + 2u, t.a10.b);
        store(row + 1u, col + 1u, og + 2u, t.a11.b);
    }
}

// Pixels (row, col) and (row, col + 1), `col` even, of output groups og and og + 1 (`p` and
// `q`, each a Pair of those groups) into the output in pixel pairs: one 32-byte store per group.
fn store_pixel_pair(row: u32, col: u32, og: u32, p: Pair, q: Pair) {
    if row < params.out_row0 + params.out_rows && col < params.out_width {
        let j = ((row - params.out_buf_row0) * (params.out_width / 2u) + col / 2u) * params.cout_groups + og;
        store_output_pair(j, activate(p.lo, params.leaky), activate(q.lo, params.leaky));
        if og + 1u < params.cout_groups {
            store_output_pair(j + 1u, activate(p.hi, params.leaky), activate(q.hi, params.leaky));
        }
    }
}

// As `store16`, in pixel pairs: the tile's columns are one pair, so 8 stores instead of 16.
fn store16_paired(row: u32, col: u32, og: u32, t: Tile16) {
    store_pixel_pair(row, col, og, t.a00.a, t.a01.a);
    store_pixel_pair(row + 1u, col, og, t.a10.a, t.a11.a);
    if og + 2u < params.cout_groups {
        store_pixel_pair(row, col, og + 2u, t.a00.b, t.a01.b);
        store_pixel_pair(row + 1u, col, og + 2u, t.a10.b, t.a11.b);
    }
}

// As `run16` for a stride-2 layer (the DRM's conv1 and conv3): the 2×2 output tile reads a
// 5×5 input patch per input group (25 loads for 36 pixel-taps).
fn run16_stride2(inv: SubgroupInvocation) {
    let at = tile16_at(inv);
    var t = at.t;
    let y = 2 * i32(at.row) - 1;
    let x = 2 * i32(at.col) - 1;
    let tap_stride = params.cin_groups * 8u;
    var wa = pair_weights(at.og, inv.lane, tap_stride);
    var wb = wa + 9u * tap_stride;
    for (var g = 0u; g < params.cin_groups; g++) {
        let p = patch5(SOURCE_TENSOR, y, x, g);
        // Output pixel (r, c) of the tile reads input (2r + ky, 2c + kx) through tap (ky, kx).
        let row_stride = 3u * tap_stride;
        t = kernel_row(t, p.q.x00, p.q.x01, p.q.x02, p.q.x02, p.q.x03, p.x04, p.q.x20, p.q.x21, p.q.x22, p.q.x22, p.q.x23, p.x24, wa, wb, tap_stride);
        t = kernel_row(t, p.q.x10, p.q.x11, p.q.x12, p.q.x12, p.q.x13, p.x14, p.q.x30, p.q.x31, p.q.x32, p.q.x32, p.q.x33, p.x34, wa + row_stride, wb + row_stride, tap_stride);
        t = kernel_row(t, p.q.x20, p.q.x21, p.q.x22, p.q.x22, p.q.x23, p.x24, p.x40, p.x41, p.x42, p.x42, p.x43, p.x44, wa + 2u * row_stride, wb + 2u * row_stride, tap_stride);
        wa += 8u;
        wb += 8u;
    }
    store16(at.row, at.col, at.og, t);
}

// The source the stride-1 entry point reads: OPM block 0's packed frame where the host defines
// OPM_INPUT, else the input tensor.
#ifdef OPM_INPUT
const INPUT_SOURCE: u32 = SOURCE_OPM_INPUT;
#else
const INPUT_SOURCE: u32 = SOURCE_TENSOR;
#endif

// The stride-1 layer, writing single pixels, or pixel pairs where the host defines PIXEL_PAIRS
// (with OPM_INPUT: block 0 before a Winograd block 1).
@compute @workgroup_size(64, 1, 1)
#ifdef PIXEL_PAIRS
fn conv3x3_tiled16_opm_input_paired(inv: SubgroupInvocation) {
    let r = run16(INPUT_SOURCE, inv);
    store16_paired(r.row, r.col, r.og, r.t);
}
#else
#ifdef OPM_INPUT
fn conv3x3_tiled16_opm_input(inv: SubgroupInvocation) {
#else
fn conv3x3_tiled16(inv: SubgroupInvocation) {
#endif
    let r = run16(INPUT_SOURCE, inv);
    store16(r.row, r.col, r.og, r.t);
}
#endif

#ifndef OPM_INPUT
@compute @workgroup_size(64, 1, 1)
fn conv3x3_tiled16_stride2(inv: SubgroupInvocation) {
    run16_stride2(inv);
}
#endif
