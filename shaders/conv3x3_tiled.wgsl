// Register-tiled 3×3 stride-1 convolution: 2×2 output pixels × 8 or 16 output channels per
// invocation, with the weights spread over a subgroup and shared through subgroupBroadcast.
//
// Why this shape: on CPU adapters (lavapipe) every storage-buffer load is a per-lane loop, so a
// load costs tens of FMAs. A 2×2 block reads a 4×4 input patch (16 loads for 36 pixel-taps, the
// direct kernel does 36), and one vec4 weight load per lane gives the whole subgroup the 32
// weights of a tap (4 input × 8 output channels) instead of 32 redundant uniform loads.
// Needs a subgroup size of at least 8; every invocation runs the loop (no early return) so the
// broadcasts see all lanes.
//
// Entry points (the `16` ones compute two output-channel pairs, for cout a multiple of 16;
// measured ~1.3–1.5× faster than one pair on lavapipe, docs/PERFORMANCE.md):
//   conv3x3_tiled, conv3x3_tiled16                       generic layer: `input` → `output`
//   conv3x3_tiled_opm_input, conv3x3_tiled16_opm_input   OPM block 0: reads the packed frame
//       [r g b d | s M 0 0] and the position tables where they lie (N a multiple of 4, so
//       each position group is one vec4 of one table); the 16-channel one convolves only the
//       frame's two groups and adds the position channels' precomputed terms instead
//       (`add_position_terms`)
//   conv3x3_tiled_stride2                                stride 2 (the DRM's conv1, conv3)
// The DRM's layers (12, 6 or 2 output channels) pad their last pair with zero weights; the
// padded half is neither biased nor stored.
//
// Tensors and band rows as in conv3x3.wgsl. Weights: [pair][tap][g][lane 0..7] vec4, where lane
// l of output-channel pair `pair` is output channel 8·pair + l and the vec4 holds input channels
// 4g … 4g+3 (src/gpu/kernels/tiled.rs `pack_weights`). The bias is the direct layout's, per group.

// ConvParams: shaders/common.wgsl.

@group(0) @binding(0) var<uniform> params: ConvParams;
// weights (binding 1), input (2), output (3) and the extra tensor (4: the row then column sine
// tables as vec4, read only by conv3x3_tiled_opm_input) come from shaders/storage_f32.wgsl or
// storage_u64.wgsl, read and written through their accessors.

// Which source the current entry point reads its input channels from.
const SOURCE_TENSOR: u32 = 0u;
const SOURCE_OPM_INPUT: u32 = 1u;

// Channel group `g` of input pixel (row, col), zero outside the tensor. The load always
// happens (at a clamped address) so that no lane branches.
fn pixel(source: u32, row: i32, col: i32, g: u32) -> vec4<f32> {
    let inside = row >= i32(params.in_row0) && col >= 0 && row < i32(params.in_height)
        && col < i32(params.in_width);
    let r = select(0u, u32(row) - params.in_row0, inside);
    let c = select(0u, u32(col), inside);
    var v: vec4<f32>;
    if source == SOURCE_TENSOR {
        v = load_input((r * params.in_width + c) * params.cin_groups + g);
    } else {
        // Group 0 = r g b d, group 1 = s (M masked out), groups 2.. = position rows, columns.
        let p = (r * params.in_width + c) * 2u;
        let n4 = params.pos_per_axis / 4u;
        let k = g - 2u;
        let table = select(
            params.pos_cols_offset / 4u + c * n4 + (k - n4),
            (r + params.in_row0) * n4 + k,
            k < n4,
        );
        if g == 0u {
            v = load_input(p);
        } else if g == 1u {
            v = vec4<f32>(load_input_x(p + 1u), 0.0, 0.0, 0.0);
        } else {
            v = load_extra(table);
        }
    }
    return select(vec4<f32>(0.0), v, inside);
}

// Tap, spread, Pair, mac: shaders/broadcast.wgsl.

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

fn run(source: u32, wg: vec3<u32>, local: u32, lane: u32) {
    let pair = wg.z;
    let og = pair * 2u;
    let row = params.out_row0 + (wg.y * 8u + local / 8u) * 2u;
    let col = (wg.x * 8u + local % 8u) * 2u;
    let bias = pair_bias(og);
    var a00 = bias;
    var a01 = bias;
    var a10 = bias;
    var a11 = bias;
    let y = i32(row) - 1;
    let x = i32(col) - 1;
    let groups = params.cin_groups;
    // Taps of one (pair, g) are `groups · 8` vec4 apart.
    let tap_stride = groups * 8u;
    var w = params.weight_offset + pair * 9u * tap_stride + (lane & 7u);
    for (var g = 0u; g < groups; g++) {
        let x00 = pixel(source, y, x, g);
        let x01 = pixel(source, y, x + 1, g);
        let x02 = pixel(source, y, x + 2, g);
        let x03 = pixel(source, y, x + 3, g);
        let x10 = pixel(source, y + 1, x, g);
        let x11 = pixel(source, y + 1, x + 1, g);
        let x12 = pixel(source, y + 1, x + 2, g);
        let x13 = pixel(source, y + 1, x + 3, g);
        let x20 = pixel(source, y + 2, x, g);
        let x21 = pixel(source, y + 2, x + 1, g);
        let x22 = pixel(source, y + 2, x + 2, g);
        let x23 = pixel(source, y + 2, x + 3, g);
        let x30 = pixel(source, y + 3, x, g);
        let x31 = pixel(source, y + 3, x + 1, g);
        let x32 = pixel(source, y + 3, x + 2, g);
        let x33 = pixel(source, y + 3, x + 3, g);

        var t = spread(load_weight(w));
        a00 = mac(a00, x00, t); a01 = mac(a01, x01, t); a10 = mac(a10, x10, t); a11 = mac(a11, x11, t);
        t = spread(load_weight(w + tap_stride));
        a00 = mac(a00, x01, t); a01 = mac(a01, x02, t); a10 = mac(a10, x11, t); a11 = mac(a11, x12, t);
        t = spread(load_weight(w + 2u * tap_stride));
        a00 = mac(a00, x02, t); a01 = mac(a01, x03, t); a10 = mac(a10, x12, t); a11 = mac(a11, x13, t);
        t = spread(load_weight(w + 3u * tap_stride));
        a00 = mac(a00, x10, t); a01 = mac(a01, x11, t); a10 = mac(a10, x20, t); a11 = mac(a11, x21, t);
        t = spread(load_weight(w + 4u * tap_stride));
        a00 = mac(a00, x11, t); a01 = mac(a01, x12, t); a10 = mac(a10, x21, t); a11 = mac(a11, x22, t);
        t = spread(load_weight(w + 5u * tap_stride));
        a00 = mac(a00, x12, t); a01 = mac(a01, x13, t); a10 = mac(a10, x22, t); a11 = mac(a11, x23, t);
        t = spread(load_weight(w + 6u * tap_stride));
        a00 = mac(a00, x20, t); a01 = mac(a01, x21, t); a10 = mac(a10, x30, t); a11 = mac(a11, x31, t);
        t = spread(load_weight(w + 7u * tap_stride));
        a00 = mac(a00, x21, t); a01 = mac(a01, x22, t); a10 = mac(a10, x31, t); a11 = mac(a11, x32, t);
        t = spread(load_weight(w + 8u * tap_stride));
        a00 = mac(a00, x22, t); a01 = mac(a01, x23, t); a10 = mac(a10, x32, t); a11 = mac(a11, x33, t);
        w += 8u;
    }
    store(row, col, og, a00);
    store(row, col + 1u, og, a01);
    store(row + 1u, col, og, a10);
    store(row + 1u, col + 1u, og, a11);
}

// 64 invocations as an 8×8 block of 2×2-pixel tiles (subgroup builtins need a 1-D workgroup).
@compute @workgroup_size(64, 1, 1)
fn conv3x3_tiled(
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(local_invocation_index) local: u32,
    @builtin(subgroup_invocation_id) lane: u32,
) {
    run(SOURCE_TENSOR, wg, local, lane);
}

@compute @workgroup_size(64, 1, 1)
fn conv3x3_tiled_opm_input(
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(local_invocation_index) local: u32,
    @builtin(subgroup_invocation_id) lane: u32,
) {
    run(SOURCE_OPM_INPUT, wg, local, lane);
}

// As `run` for a stride-2 layer (the DRM's conv1 and conv3): the 2×2 output tile reads a 5×5
// input patch (25 loads for 36 pixel-taps).
fn run_stride2(wg: vec3<u32>, local: u32, lane: u32) {
    let pair = wg.z;
    let og = pair * 2u;
    let row = params.out_row0 + (wg.y * 8u + local / 8u) * 2u;
    let col = (wg.x * 8u + local % 8u) * 2u;
    let bias = pair_bias(og);
    var a00 = bias;
    var a01 = bias;
    var a10 = bias;
    var a11 = bias;
    let y = 2 * i32(row) - 1;
    let x = 2 * i32(col) - 1;
    let groups = params.cin_groups;
    let tap_stride = groups * 8u;
    var w = params.weight_offset + pair * 9u * tap_stride + (lane & 7u);
    for (var g = 0u; g < groups; g++) {
        let x00 = pixel(SOURCE_TENSOR, y, x, g);
        let x01 = pixel(SOURCE_TENSOR, y, x + 1, g);
        let x02 = pixel(SOURCE_TENSOR, y, x + 2, g);
        let x03 = pixel(SOURCE_TENSOR, y, x + 3, g);
        let x04 = pixel(SOURCE_TENSOR, y, x + 4, g);
        let x10 = pixel(SOURCE_TENSOR, y + 1, x, g);
        let x11 = pixel(SOURCE_TENSOR, y + 1, x + 1, g);
        let x12 = pixel(SOURCE_TENSOR, y + 1, x + 2, g);
        let x13 = pixel(SOURCE_TENSOR, y + 1, x + 3, g);
        let x14 = pixel(SOURCE_TENSOR, y + 1, x + 4, g);
        let x20 = pixel(SOURCE_TENSOR, y + 2, x, g);
        let x21 = pixel(SOURCE_TENSOR, y + 2, x + 1, g);
        let x22 = pixel(SOURCE_TENSOR, y + 2, x + 2, g);
        let x23 = pixel(SOURCE_TENSOR, y + 2, x + 3, g);
        let x24 = pixel(SOURCE_TENSOR, y + 2, x + 4, g);
        let x30 = pixel(SOURCE_TENSOR, y + 3, x, g);
        let x31 = pixel(SOURCE_TENSOR, y + 3, x + 1, g);
        let x32 = pixel(SOURCE_TENSOR, y + 3, x + 2, g);
        let x33 = pixel(SOURCE_TENSOR, y + 3, x + 3, g);
        let x34 = pixel(SOURCE_TENSOR, y + 3, x + 4, g);
        let x40 = pixel(SOURCE_TENSOR, y + 4, x, g);
        let x41 = pixel(SOURCE_TENSOR, y + 4, x + 1, g);
        let x42 = pixel(SOURCE_TENSOR, y + 4, x + 2, g);
        let x43 = pixel(SOURCE_TENSOR, y + 4, x + 3, g);
        let x44 = pixel(SOURCE_TENSOR, y + 4, x + 4, g);
        var t = spread(load_weight(w));
        a00 = mac(a00, x00, t); a01 = mac(a01, x02, t); a10 = mac(a10, x20, t); a11 = mac(a11, x22, t);
        t = spread(load_weight(w + tap_stride));
        a00 = mac(a00, x01, t); a01 = mac(a01, x03, t); a10 = mac(a10, x21, t); a11 = mac(a11, x23, t);
        t = spread(load_weight(w + 2u * tap_stride));
        a00 = mac(a00, x02, t); a01 = mac(a01, x04, t); a10 = mac(a10, x22, t); a11 = mac(a11, x24, t);
        t = spread(load_weight(w + 3u * tap_stride));
        a00 = mac(a00, x10, t); a01 = mac(a01, x12, t); a10 = mac(a10, x30, t); a11 = mac(a11, x32, t);
        t = spread(load_weight(w + 4u * tap_stride));
        a00 = mac(a00, x11, t); a01 = mac(a01, x13, t); a10 = mac(a10, x31, t); a11 = mac(a11, x33, t);
        t = spread(load_weight(w + 5u * tap_stride));
        a00 = mac(a00, x12, t); a01 = mac(a01, x14, t); a10 = mac(a10, x32, t); a11 = mac(a11, x34, t);
        t = spread(load_weight(w + 6u * tap_stride));
        a00 = mac(a00, x20, t); a01 = mac(a01, x22, t); a10 = mac(a10, x40, t); a11 = mac(a11, x42, t);
        t = spread(load_weight(w + 7u * tap_stride));
        a00 = mac(a00, x21, t); a01 = mac(a01, x23, t); a10 = mac(a10, x41, t); a11 = mac(a11, x43, t);
        t = spread(load_weight(w + 8u * tap_stride));
        a00 = mac(a00, x22, t); a01 = mac(a01, x24, t); a10 = mac(a10, x42, t); a11 = mac(a11, x44, t);
        w += 8u;
    }
    store(row, col, og, a00);
    store(row, col + 1u, og, a01);
    store(row + 1u, col, og, a10);
    store(row + 1u, col + 1u, og, a11);
}

@compute @workgroup_size(64, 1, 1)
fn conv3x3_tiled_stride2(
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(local_invocation_index) local: u32,
    @builtin(subgroup_invocation_id) lane: u32,
) {
    run_stride2(wg, local, lane);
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
    return Tap1(
        vec4<f32>(subgroupBroadcast(w, 0u), subgroupBroadcast(w, 1u), subgroupBroadcast(w, 2u), subgroupBroadcast(w, 3u)),
        vec4<f32>(subgroupBroadcast(w, 4u), subgroupBroadcast(w, 5u), subgroupBroadcast(w, 6u), subgroupBroadcast(w, 7u)),
    );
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
// (`wb`) spread over the subgroup, times the tile's 4 input pixels. Each broadcast weight vec4
// (4 output channels, one input channel) goes to the 4 pixels at once, so that it and the 4
// accumulators it feeds stay in registers; every accumulator adds input channels x, y, z, w in
// `mac`'s order, so the sums are the same bits.
fn tap16(t: Tile16, x00: vec4<f32>, x01: vec4<f32>, x10: vec4<f32>, x11: vec4<f32>, wa: vec4<f32>, wb: vec4<f32>) -> Tile16 {
    var r = t;
    let walox = vec4<f32>(subgroupBroadcast(wa.x, 0u), subgroupBroadcast(wa.x, 1u), subgroupBroadcast(wa.x, 2u), subgroupBroadcast(wa.x, 3u));
    r.a00.a.lo = fma(walox, vec4<f32>(x00.x), r.a00.a.lo);
    r.a01.a.lo = fma(walox, vec4<f32>(x01.x), r.a01.a.lo);
    r.a10.a.lo = fma(walox, vec4<f32>(x10.x), r.a10.a.lo);
    r.a11.a.lo = fma(walox, vec4<f32>(x11.x), r.a11.a.lo);
    let waloy = vec4<f32>(subgroupBroadcast(wa.y, 0u), subgroupBroadcast(wa.y, 1u), subgroupBroadcast(wa.y, 2u), subgroupBroadcast(wa.y, 3u));
    r.a00.a.lo = fma(waloy, vec4<f32>(x00.y), r.a00.a.lo);
    r.a01.a.lo = fma(waloy, vec4<f32>(x01.y), r.a01.a.lo);
    r.a10.a.lo = fma(waloy, vec4<f32>(x10.y), r.a10.a.lo);
    r.a11.a.lo = fma(waloy, vec4<f32>(x11.y), r.a11.a.lo);
    let waloz = vec4<f32>(subgroupBroadcast(wa.z, 0u), subgroupBroadcast(wa.z, 1u), subgroupBroadcast(wa.z, 2u), subgroupBroadcast(wa.z, 3u));
    r.a00.a.lo = fma(waloz, vec4<f32>(x00.z), r.a00.a.lo);
    r.a01.a.lo = fma(waloz, vec4<f32>(x01.z), r.a01.a.lo);
    r.a10.a.lo = fma(waloz, vec4<f32>(x10.z), r.a10.a.lo);
    r.a11.a.lo = fma(waloz, vec4<f32>(x11.z), r.a11.a.lo);
    let walow = vec4<f32>(subgroupBroadcast(wa.w, 0u), subgroupBroadcast(wa.w, 1u), subgroupBroadcast(wa.w, 2u), subgroupBroadcast(wa.w, 3u));
    r.a00.a.lo = fma(walow, vec4<f32>(x00.w), r.a00.a.lo);
    r.a01.a.lo = fma(walow, vec4<f32>(x01.w), r.a01.a.lo);
    r.a10.a.lo = fma(walow, vec4<f32>(x10.w), r.a10.a.lo);
    r.a11.a.lo = fma(walow, vec4<f32>(x11.w), r.a11.a.lo);
    let wahix = vec4<f32>(subgroupBroadcast(wa.x, 4u), subgroupBroadcast(wa.x, 5u), subgroupBroadcast(wa.x, 6u), subgroupBroadcast(wa.x, 7u));
    r.a00.a.hi = fma(wahix, vec4<f32>(x00.x), r.a00.a.hi);
    r.a01.a.hi = fma(wahix, vec4<f32>(x01.x), r.a01.a.hi);
    r.a10.a.hi = fma(wahix, vec4<f32>(x10.x), r.a10.a.hi);
    r.a11.a.hi = fma(wahix, vec4<f32>(x11.x), r.a11.a.hi);
    let wahiy = vec4<f32>(subgroupBroadcast(wa.y, 4u), subgroupBroadcast(wa.y, 5u), subgroupBroadcast(wa.y, 6u), subgroupBroadcast(wa.y, 7u));
    r.a00.a.hi = fma(wahiy, vec4<f32>(x00.y), r.a00.a.hi);
    r.a01.a.hi = fma(wahiy, vec4<f32>(x01.y), r.a01.a.hi);
    r.a10.a.hi = fma(wahiy, vec4<f32>(x10.y), r.a10.a.hi);
    r.a11.a.hi = fma(wahiy, vec4<f32>(x11.y), r.a11.a.hi);
    let wahiz = vec4<f32>(subgroupBroadcast(wa.z, 4u), subgroupBroadcast(wa.z, 5u), subgroupBroadcast(wa.z, 6u), subgroupBroadcast(wa.z, 7u));
    r.a00.a.hi = fma(wahiz, vec4<f32>(x00.z), r.a00.a.hi);
    r.a01.a.hi = fma(wahiz, vec4<f32>(x01.z), r.a01.a.hi);
    r.a10.a.hi = fma(wahiz, vec4<f32>(x10.z), r.a10.a.hi);
    r.a11.a.hi = fma(wahiz, vec4<f32>(x11.z), r.a11.a.hi);
    let wahiw = vec4<f32>(subgroupBroadcast(wa.w, 4u), subgroupBroadcast(wa.w, 5u), subgroupBroadcast(wa.w, 6u), subgroupBroadcast(wa.w, 7u));
    r.a00.a.hi = fma(wahiw, vec4<f32>(x00.w), r.a00.a.hi);
    r.a01.a.hi = fma(wahiw, vec4<f32>(x01.w), r.a01.a.hi);
    r.a10.a.hi = fma(wahiw, vec4<f32>(x10.w), r.a10.a.hi);
    r.a11.a.hi = fma(wahiw, vec4<f32>(x11.w), r.a11.a.hi);
    let wblox = vec4<f32>(subgroupBroadcast(wb.x, 0u), subgroupBroadcast(wb.x, 1u), subgroupBroadcast(wb.x, 2u), subgroupBroadcast(wb.x, 3u));
    r.a00.b.lo = fma(wblox, vec4<f32>(x00.x), r.a00.b.lo);
    r.a01.b.lo = fma(wblox, vec4<f32>(x01.x), r.a01.b.lo);
    r.a10.b.lo = fma(wblox, vec4<f32>(x10.x), r.a10.b.lo);
    r.a11.b.lo = fma(wblox, vec4<f32>(x11.x), r.a11.b.lo);
    let wbloy = vec4<f32>(subgroupBroadcast(wb.y, 0u), subgroupBroadcast(wb.y, 1u), subgroupBroadcast(wb.y, 2u), subgroupBroadcast(wb.y, 3u));
    r.a00.b.lo = fma(wbloy, vec4<f32>(x00.y), r.a00.b.lo);
    r.a01.b.lo = fma(wbloy, vec4<f32>(x01.y), r.a01.b.lo);
    r.a10.b.lo = fma(wbloy, vec4<f32>(x10.y), r.a10.b.lo);
    r.a11.b.lo = fma(wbloy, vec4<f32>(x11.y), r.a11.b.lo);
    let wbloz = vec4<f32>(subgroupBroadcast(wb.z, 0u), subgroupBroadcast(wb.z, 1u), subgroupBroadcast(wb.z, 2u), subgroupBroadcast(wb.z, 3u));
    r.a00.b.lo = fma(wbloz, vec4<f32>(x00.z), r.a00.b.lo);
    r.a01.b.lo = fma(wbloz, vec4<f32>(x01.z), r.a01.b.lo);
    r.a10.b.lo = fma(wbloz, vec4<f32>(x10.z), r.a10.b.lo);
    r.a11.b.lo = fma(wbloz, vec4<f32>(x11.z), r.a11.b.lo);
    let wblow = vec4<f32>(subgroupBroadcast(wb.w, 0u), subgroupBroadcast(wb.w, 1u), subgroupBroadcast(wb.w, 2u), subgroupBroadcast(wb.w, 3u));
    r.a00.b.lo = fma(wblow, vec4<f32>(x00.w), r.a00.b.lo);
    r.a01.b.lo = fma(wblow, vec4<f32>(x01.w), r.a01.b.lo);
    r.a10.b.lo = fma(wblow, vec4<f32>(x10.w), r.a10.b.lo);
    r.a11.b.lo = fma(wblow, vec4<f32>(x11.w), r.a11.b.lo);
    let wbhix = vec4<f32>(subgroupBroadcast(wb.x, 4u), subgroupBroadcast(wb.x, 5u), subgroupBroadcast(wb.x, 6u), subgroupBroadcast(wb.x, 7u));
    r.a00.b.hi = fma(wbhix, vec4<f32>(x00.x), r.a00.b.hi);
    r.a01.b.hi = fma(wbhix, vec4<f32>(x01.x), r.a01.b.hi);
    r.a10.b.hi = fma(wbhix, vec4<f32>(x10.x), r.a10.b.hi);
    r.a11.b.hi = fma(wbhix, vec4<f32>(x11.x), r.a11.b.hi);
    let wbhiy = vec4<f32>(subgroupBroadcast(wb.y, 4u), subgroupBroadcast(wb.y, 5u), subgroupBroadcast(wb.y, 6u), subgroupBroadcast(wb.y, 7u));
    r.a00.b.hi = fma(wbhiy, vec4<f32>(x00.y), r.a00.b.hi);
    r.a01.b.hi = fma(wbhiy, vec4<f32>(x01.y), r.a01.b.hi);
    r.a10.b.hi = fma(wbhiy, vec4<f32>(x10.y), r.a10.b.hi);
    r.a11.b.hi = fma(wbhiy, vec4<f32>(x11.y), r.a11.b.hi);
    let wbhiz = vec4<f32>(subgroupBroadcast(wb.z, 4u), subgroupBroadcast(wb.z, 5u), subgroupBroadcast(wb.z, 6u), subgroupBroadcast(wb.z, 7u));
    r.a00.b.hi = fma(wbhiz, vec4<f32>(x00.z), r.a00.b.hi);
    r.a01.b.hi = fma(wbhiz, vec4<f32>(x01.z), r.a01.b.hi);
    r.a10.b.hi = fma(wbhiz, vec4<f32>(x10.z), r.a10.b.hi);
    r.a11.b.hi = fma(wbhiz, vec4<f32>(x11.z), r.a11.b.hi);
    let wbhiw = vec4<f32>(subgroupBroadcast(wb.w, 4u), subgroupBroadcast(wb.w, 5u), subgroupBroadcast(wb.w, 6u), subgroupBroadcast(wb.w, 7u));
    r.a00.b.hi = fma(wbhiw, vec4<f32>(x00.w), r.a00.b.hi);
    r.a01.b.hi = fma(wbhiw, vec4<f32>(x01.w), r.a01.b.hi);
    r.a10.b.hi = fma(wbhiw, vec4<f32>(x10.w), r.a10.b.hi);
    r.a11.b.hi = fma(wbhiw, vec4<f32>(x11.w), r.a11.b.hi);
    return r;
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
    var a00 = t.a00;
    var a01 = t.a01;
    var a10 = t.a10;
    var a11 = t.a11;
    var ta = spread1(load_weight_x(wa));
    var tb = spread1(load_weight_x(wb));
    a00 = mac1(a00, s00, ta, tb); a01 = mac1(a01, s01, ta, tb); a10 = mac1(a10, s10, ta, tb); a11 = mac1(a11, s11, ta, tb);
    ta = spread1(load_weight_x(wa + tap_stride));
    tb = spread1(load_weight_x(wb + tap_stride));
    a00 = mac1(a00, s01, ta, tb); a01 = mac1(a01, s02, ta, tb); a10 = mac1(a10, s11, ta, tb); a11 = mac1(a11, s12, ta, tb);
    ta = spread1(load_weight_x(wa + 2u * tap_stride));
    tb = spread1(load_weight_x(wb + 2u * tap_stride));
    a00 = mac1(a00, s02, ta, tb); a01 = mac1(a01, s03, ta, tb); a10 = mac1(a10, s12, ta, tb); a11 = mac1(a11, s13, ta, tb);
    ta = spread1(load_weight_x(wa + 3u * tap_stride));
    tb = spread1(load_weight_x(wb + 3u * tap_stride));
    a00 = mac1(a00, s10, ta, tb); a01 = mac1(a01, s11, ta, tb); a10 = mac1(a10, s20, ta, tb); a11 = mac1(a11, s21, ta, tb);
    ta = spread1(load_weight_x(wa + 4u * tap_stride));
    tb = spread1(load_weight_x(wb + 4u * tap_stride));
    a00 = mac1(a00, s11, ta, tb); a01 = mac1(a01, s12, ta, tb); a10 = mac1(a10, s21, ta, tb); a11 = mac1(a11, s22, ta, tb);
    ta = spread1(load_weight_x(wa + 5u * tap_stride));
    tb = spread1(load_weight_x(wb + 5u * tap_stride));
    a00 = mac1(a00, s12, ta, tb); a01 = mac1(a01, s13, ta, tb); a10 = mac1(a10, s22, ta, tb); a11 = mac1(a11, s23, ta, tb);
    ta = spread1(load_weight_x(wa + 6u * tap_stride));
    tb = spread1(load_weight_x(wb + 6u * tap_stride));
    a00 = mac1(a00, s20, ta, tb); a01 = mac1(a01, s21, ta, tb); a10 = mac1(a10, s30, ta, tb); a11 = mac1(a11, s31, ta, tb);
    ta = spread1(load_weight_x(wa + 7u * tap_stride));
    tb = spread1(load_weight_x(wb + 7u * tap_stride));
    a00 = mac1(a00, s21, ta, tb); a01 = mac1(a01, s22, ta, tb); a10 = mac1(a10, s31, ta, tb); a11 = mac1(a11, s32, ta, tb);
    ta = spread1(load_weight_x(wa + 8u * tap_stride));
    tb = spread1(load_weight_x(wb + 8u * tap_stride));
    a00 = mac1(a00, s22, ta, tb); a01 = mac1(a01, s23, ta, tb); a10 = mac1(a10, s32, ta, tb); a11 = mac1(a11, s33, ta, tb);
    return Tile16(a00, a01, a10, a11);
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
    let rt00 = term(row_terms + (r0 * 3u + ec0) * groups + og);
    let rt10 = term(row_terms + (r1 * 3u + ec0) * groups + og);
    var rt01 = rt00;
    var rt11 = rt10;
    if ec1 != ec0 {
        rt01 = term(row_terms + (r0 * 3u + ec1) * groups + og);
        rt11 = term(row_terms + (r1 * 3u + ec1) * groups + og);
    }
    let ct00 = term(col_terms + (c0 * 3u + er0) * groups + og);
    let ct01 = term(col_terms + (c1 * 3u + er0) * groups + og);
    var ct10 = ct00;
    var ct11 = ct01;
    if er1 != er0 {
        ct10 = term(col_terms + (c0 * 3u + er1) * groups + og);
        ct11 = term(col_terms + (c1 * 3u + er1) * groups + og);
    }
    return Tile16(
        add_terms(t.a00, rt00, ct00),
        add_terms(t.a01, rt01, ct01),
        add_terms(t.a10, rt10, ct10),
        add_terms(t.a11, rt11, ct11),
    );
}

// One input group `g` of `run16`: the 2×2 tile's 4×4 input patch times the group's 9 taps
// (this lane's weight vec4 of pair a at `wa`, of pair b at `wb`).
fn group16(t: Tile16, source: u32, y: i32, x: i32, g: u32, wa: u32, wb: u32, tap_stride: u32) -> Tile16 {
    let x00 = pixel(source, y, x, g);
    let x01 = pixel(source, y, x + 1, g);
    let x02 = pixel(source, y, x + 2, g);
    let x03 = pixel(source, y, x + 3, g);
    let x10 = pixel(source, y + 1, x, g);
    let x11 = pixel(source, y + 1, x + 1, g);
    let x12 = pixel(source, y + 1, x + 2, g);
    let x13 = pixel(source, y + 1, x + 3, g);
    let x20 = pixel(source, y + 2, x, g);
    let x21 = pixel(source, y + 2, x + 1, g);
    let x22 = pixel(source, y + 2, x + 2, g);
    let x23 = pixel(source, y + 2, x + 3, g);
    let x30 = pixel(source, y + 3, x, g);
    let x31 = pixel(source, y + 3, x + 1, g);
    let x32 = pixel(source, y + 3, x + 2, g);
    let x33 = pixel(source, y + 3, x + 3, g);
    var r = tap16(t, x00, x01, x10, x11, load_weight(wa), load_weight(wb));
    r = tap16(r, x01, x02, x11, x12, load_weight(wa + tap_stride), load_weight(wb + tap_stride));
    r = tap16(r, x02, x03, x12, x13, load_weight(wa + 2u * tap_stride), load_weight(wb + 2u * tap_stride));
    r = tap16(r, x10, x11, x20, x21, load_weight(wa + 3u * tap_stride), load_weight(wb + 3u * tap_stride));
    r = tap16(r, x11, x12, x21, x22, load_weight(wa + 4u * tap_stride), load_weight(wb + 4u * tap_stride));
    r = tap16(r, x12, x13, x22, x23, load_weight(wa + 5u * tap_stride), load_weight(wb + 5u * tap_stride));
    r = tap16(r, x20, x21, x30, x31, load_weight(wa + 6u * tap_stride), load_weight(wb + 6u * tap_stride));
    r = tap16(r, x21, x22, x31, x32, load_weight(wa + 7u * tap_stride), load_weight(wb + 7u * tap_stride));
    return tap16(r, x22, x23, x32, x33, load_weight(wa + 8u * tap_stride), load_weight(wb + 8u * tap_stride));
}

// As `run`, with two output-channel pairs (16 channels) per invocation: every input load feeds
// twice the FMAs, at the price of twice the accumulators.
fn run16(source: u32, wg: vec3<u32>, local: u32, lane: u32) {
    let pair = wg.z * 2u;
    let og = pair * 2u;
    let row = params.out_row0 + (wg.y * 8u + local / 8u) * 2u;
    let col = (wg.x * 8u + local % 8u) * 2u;
    let bias = Quad(pair_bias(og), pair_bias(og + 2u));
    var t = Tile16(bias, bias, bias, bias);
    let y = i32(row) - 1;
    let x = i32(col) - 1;
    let tap_stride = params.cin_groups * 8u;
    var wa = params.weight_offset + pair * 9u * tap_stride + (lane & 7u);
    var wb = wa + 9u * tap_stride;
    if source == SOURCE_OPM_INPUT {
        // OPM block 0: the frame's first group (r g b d), at a constant g so that `pixel` folds
        // to its one load; its second (s alone) in `stereo_group`; its position groups from the
        // precomputed terms.
        t = group16(t, SOURCE_OPM_INPUT, y, x, 0u, wa, wb, tap_stride);
        t = stereo_group(t, y, x, wa + 8u, wb + 8u, tap_stride);
        if params.pos_per_axis > 0u {
            t = add_position_terms(t, row, col, og);
        }
    } else {
        for (var g = 0u; g < params.cin_groups; g++) {
            t = group16(t, SOURCE_TENSOR, y, x, g, wa, wb, tap_stride);
            wa += 8u;
            wb += 8u;
        }
    }
    store16(row, col, og, t);
}

// The 2×2 tile's 16 channels from output group `og` on; the second pair is padding (not
// stored) in the DRM's 12-channel layers.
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

// As `run16` for a stride-2 layer (the DRM's conv1 and conv3): the 2×2 output tile reads a
// 5×5 input patch per input group, as `run_stride2` does, for both pairs at once.
fn run16_stride2(wg: vec3<u32>, local: u32, lane: u32) {
    let pair = wg.z * 2u;
    let og = pair * 2u;
    let row = params.out_row0 + (wg.y * 8u + local / 8u) * 2u;
    let col = (wg.x * 8u + local % 8u) * 2u;
    let bias = Quad(pair_bias(og), pair_bias(og + 2u));
    var t = Tile16(bias, bias, bias, bias);
    let y = 2 * i32(row) - 1;
    let x = 2 * i32(col) - 1;
    let tap_stride = params.cin_groups * 8u;
    var wa = params.weight_offset + pair * 9u * tap_stride + (lane & 7u);
    var wb = wa + 9u * tap_stride;
    for (var g = 0u; g < params.cin_groups; g++) {
        let x00 = pixel(SOURCE_TENSOR, y, x, g);
        let x01 = pixel(SOURCE_TENSOR, y, x + 1, g);
        let x02 = pixel(SOURCE_TENSOR, y, x + 2, g);
        let x03 = pixel(SOURCE_TENSOR, y, x + 3, g);
        let x04 = pixel(SOURCE_TENSOR, y, x + 4, g);
        let x10 = pixel(SOURCE_TENSOR, y + 1, x, g);
        let x11 = pixel(SOURCE_TENSOR, y + 1, x + 1, g);
        let x12 = pixel(SOURCE_TENSOR, y + 1, x + 2, g);
        let x13 = pixel(SOURCE_TENSOR, y + 1, x + 3, g);
        let x14 = pixel(SOURCE_TENSOR, y + 1, x + 4, g);
        let x20 = pixel(SOURCE_TENSOR, y + 2, x, g);
        let x21 = pixel(SOURCE_TENSOR, y + 2, x + 1, g);
        let x22 = pixel(SOURCE_TENSOR, y + 2, x + 2, g);
        let x23 = pixel(SOURCE_TENSOR, y + 2, x + 3, g);
        let x24 = pixel(SOURCE_TENSOR, y + 2, x + 4, g);
        let x30 = pixel(SOURCE_TENSOR, y + 3, x, g);
        let x31 = pixel(SOURCE_TENSOR, y + 3, x + 1, g);
        let x32 = pixel(SOURCE_TENSOR, y + 3, x + 2, g);
        let x33 = pixel(SOURCE_TENSOR, y + 3, x + 3, g);
        let x34 = pixel(SOURCE_TENSOR, y + 3, x + 4, g);
        let x40 = pixel(SOURCE_TENSOR, y + 4, x, g);
        let x41 = pixel(SOURCE_TENSOR, y + 4, x + 1, g);
        let x42 = pixel(SOURCE_TENSOR, y + 4, x + 2, g);
        let x43 = pixel(SOURCE_TENSOR, y + 4, x + 3, g);
        let x44 = pixel(SOURCE_TENSOR, y + 4, x + 4, g);
        t = tap16(t, x00, x02, x20, x22, load_weight(wa), load_weight(wb));
        t = tap16(t, x01, x03, x21, x23, load_weight(wa + tap_stride), load_weight(wb + tap_stride));
        t = tap16(t, x02, x04, x22, x24, load_weight(wa + 2u * tap_stride), load_weight(wb + 2u * tap_stride));
        t = tap16(t, x10, x12, x30, x32, load_weight(wa + 3u * tap_stride), load_weight(wb + 3u * tap_stride));
        t = tap16(t, x11, x13, x31, x33, load_weight(wa + 4u * tap_stride), load_weight(wb + 4u * tap_stride));
        t = tap16(t, x12, x14, x32, x34, load_weight(wa + 5u * tap_stride), load_weight(wb + 5u * tap_stride));
        t = tap16(t, x20, x22, x40, x42, load_weight(wa + 6u * tap_stride), load_weight(wb + 6u * tap_stride));
        t = tap16(t, x21, x23, x41, x43, load_weight(wa + 7u * tap_stride), load_weight(wb + 7u * tap_stride));
        t = tap16(t, x22, x24, x42, x44, load_weight(wa + 8u * tap_stride), load_weight(wb + 8u * tap_stride));
        wa += 8u;
        wb += 8u;
    }
    store16(row, col, og, t);
}

@compute @workgroup_size(64, 1, 1)
fn conv3x3_tiled16(
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(local_invocation_index) local: u32,
    @builtin(subgroup_invocation_id) lane: u32,
) {
    run16(SOURCE_TENSOR, wg, local, lane);
}

@compute @workgroup_size(64, 1, 1)
fn conv3x3_tiled16_opm_input(
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(local_invocation_index) local: u32,
    @builtin(subgroup_invocation_id) lane: u32,
) {
    run16(SOURCE_OPM_INPUT, wg, local, lane);
}

@compute @workgroup_size(64, 1, 1)
fn conv3x3_tiled16_stride2(
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(local_invocation_index) local: u32,
    @builtin(subgroup_invocation_id) lane: u32,
) {
    run16_stride2(wg, local, lane);
}
