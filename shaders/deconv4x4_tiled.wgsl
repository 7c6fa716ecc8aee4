// The DRM's transposed convolution k4 s2 p1 (as deconv4x4.wgsl: out = act(deconv(input) + bias
// [+ skip])) register-tiled with broadcast weights, for adapters with subgroups of ≥ 8 lanes.
//
// Output (2p + py, 2q + px) receives input (iy, ix) through tap (ky, kx) when 2p + py =
// 2·iy − 1 + ky, so each output phase (py, px) has its own 2×2 of the 16 taps, reading input
// rows p − 1 + a with (a, ky) ∈ {(1, 1), (0, 3)} for py = 0 and {(2, 0), (1, 2)} for py = 1 (the
// same for columns). An invocation computes four such 2×2 output blocks side by side (8 × 2
// output pixels) × 8 output channels (`deconv4x4_tiled`), or × 12 for a layer of 3 channel
// groups (`deconv4x4_tiled12`): per input group it loads the 3×6 input patch (18 loads) and one
// weight texel per tap and pair (16 loads, spread over the subgroup), against deconv4x4.wgsl's
// 5 loads per 16 FMAs. Every invocation runs the whole loop (no early return) so the broadcasts
// see all lanes.
//
// Tensors and row windows as in deconv4x4.wgsl. A dispatch covers output rows out_row0 ..
// out_row0 + out_rows, which may start or end inside a 2-row block; rows outside are computed
// and not stored. Weights: [pair][tap ky·4 + kx][g][lane 0..7] vec4, lane l of pair `pair`
// being output channel 8·pair + l (zero beyond cout) and the vec4 input channels 4g … 4g+3
// (src/gpu/kernels/deconv_tiled.rs `pack_weights`), read as texels of the weight texture
// (binding 5, shaders/weight_texels.wgsl); the bias is the direct layout's, from binding 1.

// ConvParams: shaders/common.wgsl. Pair, lo4, hi4: shaders/broadcast.wgsl.

@group(0) @binding(0) var<uniform> params: ConvParams;
// weights (binding 1), input (2), output (3) and the extra tensor (4: the skip input, added
// before the activation) come from shaders/storage_f32.wgsl or storage_u64.wgsl, read and
// written through their accessors.

// Channel group `g` of input pixel (row, col), zero outside the tensor; the load always happens
// (at a clamped address) so that no lane branches.
fn pixel(row: i32, col: i32, g: u32) -> vec4<f32> {
    let inside = row >= i32(params.in_row0) && col >= 0 && row < i32(params.in_height)
        && col < i32(params.in_width);
    let r = select(0u, u32(row) - params.in_row0, inside);
    let c = select(0u, u32(col), inside);
    let v = load_input((r * params.in_width + c) * params.cin_groups + g);
    return select(vec4<f32>(0.0), v, inside);
}

// The 3×6 input patch of the four blocks (row y + r, column x + c as `xrc`), one channel group.
struct BlockPatch {
    x00: vec4<f32>,
    x01: vec4<f32>,
    x02: vec4<f32>,
    x03: vec4<f32>,
    x04: vec4<f32>,
    x05: vec4<f32>,
    x10: vec4<f32>,
    x11: vec4<f32>,
    x12: vec4<f32>,
    x13: vec4<f32>,
    x14: vec4<f32>,
    x15: vec4<f32>,
    x20: vec4<f32>,
    x21: vec4<f32>,
    x22: vec4<f32>,
    x23: vec4<f32>,
    x24: vec4<f32>,
    x25: vec4<f32>,
}

fn block_patch(y: i32, x: i32, g: u32) -> BlockPatch {
    return BlockPatch(
        pixel(y, x, g),
        pixel(y, x + 1, g),
        pixel(y, x + 2, g),
        pixel(y, x + 3, g),
        pixel(y, x + 4, g),
        pixel(y, x + 5, g),
        pixel(y + 1, x, g),
        pixel(y + 1, x + 1, g),
        pixel(y + 1, x + 2, g),
        pixel(y + 1, x + 3, g),
        pixel(y + 1, x + 4, g),
        pixel(y + 1, x + 5, g),
        pixel(y + 2, x, g),
        pixel(y + 2, x + 1, g),
        pixel(y + 2, x + 2, g),
        pixel(y + 2, x + 3, g),
        pixel(y + 2, x + 4, g),
        pixel(y + 2, x + 5, g),
    );
}

// One output phase of the four blocks: 8 channels of one pixel in each.
struct Blocks {
    b0: Pair,
    b1: Pair,
    b2: Pair,
    b3: Pair,
}

// One tap on the four blocks' pixels x0 … x3 of one phase: this lane's weight vec4 spread over
// the subgroup one input channel and half pair at a time, each broadcast vec4 going to the four
// blocks at once so that few broadcast weights are live (as conv3x3_tiled.wgsl's `tap16`).
// Every accumulator still adds input channels x, y, z, w in that order.
fn tap_blocks(a: Blocks, x0: vec4<f32>, x1: vec4<f32>, x2: vec4<f32>, x3: vec4<f32>, w: vec4<f32>) -> Blocks {
    var r = a;
    let lox = lo4(w.x);
    r.b0.lo = fma(lox, vec4<f32>(x0.x), r.b0.lo);
    r.b1.lo = fma(lox, vec4<f32>(x1.x), r.b1.lo);
    r.b2.lo = fma(lox, vec4<f32>(x2.x), r.b2.lo);
    r.b3.lo = fma(lox, vec4<f32>(x3.x), r.b3.lo);
    let loy = lo4(w.y);
    r.b0.lo = fma(loy, vec4<f32>(x0.y), r.b0.lo);
    r.b1.lo = fma(loy, vec4<f32>(x1.y), r.b1.lo);
    r.b2.lo = fma(loy, vec4<f32>(x2.y), r.b2.lo);
    r.b3.lo = fma(loy, vec4<f32>(x3.y), r.b3.lo);
    let loz = lo4(w.z);
    r.b0.lo = fma(loz, vec4<f32>(x0.z), r.b0.lo);
    r.b1.lo = fma(loz, vec4<f32>(x1.z), r.b1.lo);
    r.b2.lo = fma(loz, vec4<f32>(x2.z), r.b2.lo);
    r.b3.lo = fma(loz, vec4<f32>(x3.z), r.b3.lo);
    let low = lo4(w.w);
    r.b0.lo = fma(low, vec4<f32>(x0.w), r.b0.lo);
    r.b1.lo = fma(low, vec4<f32>(x1.w), r.b1.lo);
    r.b2.lo = fma(low, vec4<f32>(x2.w), r.b2.lo);
    r.b3.lo = fma(low, vec4<f32>(x3.w), r.b3.lo);
    let hix = hi4(w.x);
    r.b0.hi = fma(hix, vec4<f32>(x0.x), r.b0.hi);
    r.b1.hi = fma(hix, vec4<f32>(x1.x), r.b1.hi);
    r.b2.hi = fma(hix, vec4<f32>(x2.x), r.b2.hi);
    r.b3.hi = fma(hix, vec4<f32>(x3.x), r.b3.hi);
    let hiy = hi4(w.y);
    r.b0.hi = fma(hiy, vec4<f32>(x0.y), r.b0.hi);
    r.b1.hi = fma(hiy, vec4<f32>(x1.y), r.b1.hi);
    r.b2.hi = fma(hiy, vec4<f32>(x2.y), r.b2.hi);
    r.b3.hi = fma(hiy, vec4<f32>(x3.y), r.b3.hi);
    let hiz = hi4(w.z);
    r.b0.hi = fma(hiz, vec4<f32>(x0.z), r.b0.hi);
    r.b1.hi = fma(hiz, vec4<f32>(x1.z), r.b1.hi);
    r.b2.hi = fma(hiz, vec4<f32>(x2.z), r.b2.hi);
    r.b3.hi = fma(hiz, vec4<f32>(x3.z), r.b3.hi);
    let hiw = hi4(w.w);
    r.b0.hi = fma(hiw, vec4<f32>(x0.w), r.b0.hi);
    r.b1.hi = fma(hiw, vec4<f32>(x1.w), r.b1.hi);
    r.b2.hi = fma(hiw, vec4<f32>(x2.w), r.b2.hi);
    r.b3.hi = fma(hiw, vec4<f32>(x3.w), r.b3.hi);
    return r;
}

fn inside_output(row: u32, col: u32) -> bool {
    return row >= params.out_row0 && row < params.out_row0 + params.out_rows && col < params.out_width;
}

fn output_index(row: u32, col: u32, og: u32) -> u32 {
    return ((row - params.out_buf_row0) * params.out_width + col) * params.cout_groups + og;
}

// Output vec4 `i`: v, plus the skip tensor's where the layer has one, activated.
fn store_group(i: u32, v: vec4<f32>) {
    var x = v;
    if params.skip != 0u {
        x += load_extra(i);
    }
    store_output(i, activate(x, params.leaky));
}

fn store(row: u32, col: u32, og: u32, p: Pair) {
    if !inside_output(row, col) {
        return;
    }
    let base = output_index(row, col, og);
    store_group(base, p.lo);
    // The pair's upper half is padding where cout is not a multiple of 8.
    if og + 1u < params.cout_groups {
        store_group(base + 1u, p.hi);
    }
}

// Output pixels (2p + py, 2·q0 + px), (…, 2·q0 + 2 + px), … of one phase.
fn store_blocks(row: u32, q0: u32, px: u32, og: u32, a: Blocks) {
    let col = 2u * q0 + px;
    store(row, col, og, a.b0);
    store(row, col + 2u, og, a.b1);
    store(row, col + 4u, og, a.b2);
    store(row, col + 6u, og, a.b3);
}

// 64 invocations as 8 × 8 block rows (subgroup builtins need a 1-D workgroup).
@compute @workgroup_size(64, 1, 1)
fn deconv4x4_tiled(
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(local_invocation_index) local: u32,
    @builtin(subgroup_invocation_id) lane: u32,
) {
    let pair = wg.z;
    let og = pair * 2u;
    // Block row p covers output rows 2p and 2p + 1; the first holds out_row0.
    let p = params.out_row0 / 2u + wg.y * 8u + local / 8u;
    let q0 = (wg.x * 8u + local % 8u) * 4u;
    let hi_bias = select(vec4<f32>(0.0), load_weight(params.bias_offset + og + 1u), og + 1u < params.cout_groups);
    let bias = Pair(load_weight(params.bias_offset + og), hi_bias);
    let b = Blocks(bias, bias, bias, bias);
    var a00 = b;
    var a01 = b;
    var a10 = b;
    var a11 = b;
    let y = i32(p) - 1;
    let x = i32(q0) - 1;
    let groups = params.cin_groups;
    // Taps of one (pair, g) are `groups · 8` vec4 apart.
    let tap_stride = groups * 8u;
    var w = params.weight_offset + pair * 16u * tap_stride + (lane & 7u);
    for (var g = 0u; g < groups; g++) {
        let q = block_patch(y, x, g);
        a00 = tap_blocks(a00, q.x11, q.x12, q.x13, q.x14, load_weight_texel(w + 5u * tap_stride));
        a00 = tap_blocks(a00, q.x10, q.x11, q.x12, q.x13, load_weight_texel(w + 7u * tap_stride));
        a01 = tap_blocks(a01, q.x12, q.x13, q.x14, q.x15, load_weight_texel(w + 4u * tap_stride));
        a01 = tap_blocks(a01, q.x11, q.x12, q.x13, q.x14, load_weight_texel(w + 6u * tap_stride));
        a00 = tap_blocks(a00, q.x01, q.x02, q.x03, q.x04, load_weight_texel(w + 13u * tap_stride));
        a00 = tap_blocks(a00, q.x00, q.x01, q.x02, q.x03, load_weight_texel(w + 15u * tap_stride));
        a01 = tap_blocks(a01, q.x02, q.x03, q.x04, q.x05, load_weight_texel(w + 12u * tap_stride));
        a01 = tap_blocks(a01, q.x01, q.x02, q.x03, q.x04, load_weight_texel(w + 14u * tap_stride));
        a10 = tap_blocks(a10, q.x21, q.x22, q.x23, q.x24, load_weight_texel(w + 1u * tap_stride));
        a10 = tap_blocks(a10, q.x20, q.x21, q.x22, q.x23, load_weight_texel(w + 3u * tap_stride));
        a11 = tap_blocks(a11, q.x22, q.x23, q.x24, q.x25, load_weight_texel(w));
        a11 = tap_blocks(a11, q.x21, q.x22, q.x23, q.x24, load_weight_texel(w + 2u * tap_stride));
        a10 = tap_blocks(a10, q.x11, q.x12, q.x13, q.x14, load_weight_texel(w + 9u * tap_stride));
        a10 = tap_blocks(a10, q.x10, q.x11, q.x12, q.x13, load_weight_texel(w + 11u * tap_stride));
        a11 = tap_blocks(a11, q.x12, q.x13, q.x14, q.x15, load_weight_texel(w + 8u * tap_stride));
        a11 = tap_blocks(a11, q.x11, q.x12, q.x13, q.x14, load_weight_texel(w + 10u * tap_stride));
        w += 8u;
    }
    store_blocks(2u * p, q0, 0u, og, a00);
    store_blocks(2u * p, q0, 1u, og, a01);
    store_blocks(2u * p + 1u, q0, 0u, og, a10);
    store_blocks(2u * p + 1u, q0, 1u, og, a11);
}

// Twelve output channels of one pixel: a pair, and the first half of the next (`ex`).
struct Trio {
    p: Pair,
    ex: vec4<f32>,
}

struct Blocks12 {
    b0: Trio,
    b1: Trio,
    b2: Trio,
    b3: Trio,
}

// `tap_blocks` for pair 0 (this lane's weights `wa`), and the first half of pair 1 (`wb`).
fn tap_blocks12(a: Blocks12, x0: vec4<f32>, x1: vec4<f32>, x2: vec4<f32>, x3: vec4<f32>, wa: vec4<f32>, wb: vec4<f32>) -> Blocks12 {
    let p = tap_blocks(Blocks(a.b0.p, a.b1.p, a.b2.p, a.b3.p), x0, x1, x2, x3, wa);
    var r = Blocks12(Trio(p.b0, a.b0.ex), Trio(p.b1, a.b1.ex), Trio(p.b2, a.b2.ex), Trio(p.b3, a.b3.ex));
    let exx = lo4(wb.x);
    r.b0.ex = fma(exx, vec4<f32>(x0.x), r.b0.ex);
    r.b1.ex = fma(exx, vec4<f32>(x1.x), r.b1.ex);
    r.b2.ex = fma(exx, vec4<f32>(x2.x), r.b2.ex);
    r.b3.ex = fma(exx, vec4<f32>(x3.x), r.b3.ex);
    let exy = lo4(wb.y);
    r.b0.ex = fma(exy, vec4<f32>(x0.y), r.b0.ex);
    r.b1.ex = fma(exy, vec4<f32>(x1.y), r.b1.ex);
    r.b2.ex = fma(exy, vec4<f32>(x2.y), r.b2.ex);
    r.b3.ex = fma(exy, vec4<f32>(x3.y), r.b3.ex);
    let exz = lo4(wb.z);
    r.b0.ex = fma(exz, vec4<f32>(x0.z), r.b0.ex);
    r.b1.ex = fma(exz, vec4<f32>(x1.z), r.b1.ex);
    r.b2.ex = fma(exz, vec4<f32>(x2.z), r.b2.ex);
    r.b3.ex = fma(exz, vec4<f32>(x3.z), r.b3.ex);
    let exw = lo4(wb.w);
    r.b0.ex = fma(exw, vec4<f32>(x0.w), r.b0.ex);
    r.b1.ex = fma(exw, vec4<f32>(x1.w), r.b1.ex);
    r.b2.ex = fma(exw, vec4<f32>(x2.w), r.b2.ex);
    r.b3.ex = fma(exw, vec4<f32>(x3.w), r.b3.ex);
    return r;
}

fn store12(row: u32, col: u32, t: Trio) {
    if !inside_output(row, col) {
        return;
    }
    let base = output_index(row, col, 0u);
    store_group(base, t.p.lo);
    store_group(base + 1u, t.p.hi);
    store_group(base + 2u, t.ex);
}

fn store_blocks12(row: u32, q0: u32, px: u32, a: Blocks12) {
    let col = 2u * q0 + px;
    store12(row, col, a.b0);
    store12(row, col + 2u, a.b1);
    store12(row, col + 4u, a.b2);
    store12(row, col + 6u, a.b3);
}

// A layer of 9–12 output channels (3 groups: the DRM's conv5) in one invocation per four
// blocks: pair 0 and the first half of pair 1, so that every loaded input pixel feeds all 12
// channels, where `deconv4x4_tiled` loads the patch once per pair and computes pair 1's padded
// half too. The grid's z is 1.
@compute @workgroup_size(64, 1, 1)
fn deconv4x4_tiled12(
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(local_invocation_index) local: u32,
    @builtin(subgroup_invocation_id) lane: u32,
) {
    let p = params.out_row0 / 2u + wg.y * 8u + local / 8u;
    let q0 = (wg.x * 8u + local % 8u) * 4u;
    let bias = Trio(Pair(load_weight(params.bias_offset), load_weight(params.bias_offset + 1u)), load_weight(params.bias_offset + 2u));
    let b = Blocks12(bias, bias, bias, bias);
    var a00 = b;
    var a01 = b;
    var a10 = b;
    var a11 = b;
    let y = i32(p) - 1;
    let x = i32(q0) - 1;
    let groups = params.cin_groups;
    let tap_stride = groups * 8u;
    // Pair 1's weights follow pair 0's 16 taps.
    let pair1 = 16u * tap_stride;
    var w = params.weight_offset + (lane & 7u);
    for (var g = 0u; g < groups; g++) {
        let q = block_patch(y, x, g);
        a00 = tap_blocks12(a00, q.x11, q.x12, q.x13, q.x14, load_weight_texel(w + 5u * tap_stride), load_weight_texel(pair1 + w + 5u * tap_stride));
        a00 = tap_blocks12(a00, q.x10, q.x11, q.x12, q.x13, load_weight_texel(w + 7u * tap_stride), load_weight_texel(pair1 + w + 7u * tap_stride));
        a01 = tap_blocks12(a01, q.x12, q.x13, q.x14, q.x15, load_weight_texel(w + 4u * tap_stride), load_weight_texel(pair1 + w + 4u * tap_stride));
        a01 = tap_blocks12(a01, q.x11, q.x12, q.x13, q.x14, load_weight_texel(w + 6u * tap_stride), load_weight_texel(pair1 + w + 6u * tap_stride));
        a00 = tap_blocks12(a00, q.x01, q.x02, q.x03, q.x04, load_weight_texel(w + 13u * tap_stride), load_weight_texel(pair1 + w + 13u * tap_stride));
        a00 = tap_blocks12(a00, q.x00, q.x01, q.x02, q.x03, load_weight_texel(w + 15u * tap_stride), load_weight_texel(pair1 + w + 15u * tap_stride));
        a01 = tap_blocks12(a01, q.x02, q.x03, q.x04, q.x05, load_weight_texel(w + 12u * tap_stride), load_weight_texel(pair1 + w + 12u * tap_stride));
        a01 = tap_blocks12(a01, q.x01, q.x02, q.x03, q.x04, load_weight_texel(w + 14u * tap_stride), load_weight_texel(pair1 + w + 14u * tap_stride));
        a10 = tap_blocks12(a10, q.x21, q.x22, q.x23, q.x24, load_weight_texel(w + 1u * tap_stride), load_weight_texel(pair1 + w + 1u * tap_stride));
        a10 = tap_blocks12(a10, q.x20, q.x21, q.x22, q.x23, load_weight_texel(w + 3u * tap_stride), load_weight_texel(pair1 + w + 3u * tap_stride));
        a11 = tap_blocks12(a11, q.x22, q.x23, q.x24, q.x25, load_weight_texel(w), load_weight_texel(pair1 + w));
        a11 = tap_blocks12(a11, q.x21, q.x22, q.x23, q.x24, load_weight_texel(w + 2u * tap_stride), load_weight_texel(pair1 + w + 2u * tap_stride));
        a10 = tap_blocks12(a10, q.x11, q.x12, q.x13, q.x14, load_weight_texel(w + 9u * tap_stride), load_weight_texel(pair1 + w + 9u * tap_stride));
        a10 = tap_blocks12(a10, q.x10, q.x11, q.x12, q.x13, load_weight_texel(w + 11u * tap_stride), load_weight_texel(pair1 + w + 11u * tap_stride));
        a11 = tap_blocks12(a11, q.x12, q.x13, q.x14, q.x15, load_weight_texel(w + 8u * tap_stride), load_weight_texel(pair1 + w + 8u * tap_stride));
        a11 = tap_blocks12(a11, q.x11, q.x12, q.x13, q.x14, load_weight_texel(w + 10u * tap_stride), load_weight_texel(pair1 + w + 10u * tap_stride));
        w += 8u;
    }
    store_blocks12(2u * p, q0, 0u, a00);
    store_blocks12(2u * p, q0, 1u, a01);
    store_blocks12(2u * p + 1u, q0, 0u, a10);
    store_blocks12(2u * p + 1u, q0, 1u, a11);
}
