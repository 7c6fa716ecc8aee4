// The DRM's transposed convolution k4 s2 p1 (as deconv4x4.wgsl: out = act(deconv(input) + bias
// [+ skip])) register-tiled with broadcast weights, for adapters with subgroups of ≥ 8 lanes.
//
// Output (2p + py, 2q + px) receives input (iy, ix) through tap (ky, kx) when 2p + py =
// 2·iy − 1 + ky, so each output phase (py, px) has its own 2×2 of the 16 taps, reading input
// rows p − 1 + a with (a, ky) ∈ {(1, 1), (0, 3)} for py = 0 and {(2, 0), (1, 2)} for py = 1 (the
// same for columns). An invocation computes four such 2×2 output blocks side by side (8 × 2
// output pixels) × 8 output channels (`deconv4x4_tiled`), or × 12 for a layer of 3 channel
// groups (`deconv4x4_tiled12`, the module the host assembles with CHANNELS_12): per input group
// it loads the 3×6 input patch (18 loads) and one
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

#import common
#import storage
#import tiled_input
#import broadcast
#import row6
#import subgroup_entry

// The uniform (binding 0) and `pixel`: shaders/tiled_input.wgsl. Weights (binding 1), input (2),
// output (3) and the extra tensor (4: the skip input, added before the activation) come from
// shaders/storage.wgsl, read and written through its accessors. Pair, Pixels4, Half4,
// `tap_pixels4`, `tap_half`: shaders/broadcast.wgsl; Row6 and `row6`: shaders/row6.wgsl.

// The 3×6 input patch of the four blocks (rows y, y + 1, y + 2 from column x), one channel
// group: row r, column c is `r<r>.p<c>`.
struct BlockPatch {
    r0: Row6,
    r1: Row6,
    r2: Row6,
}

fn block_patch(y: i32, x: i32, g: u32) -> BlockPatch {
    return BlockPatch(row6(y, x, g), row6(y + 1, x, g), row6(y + 2, x, g));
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

#ifdef CHANNELS_12
// Twelve output channels of one pixel: a pair, and the first half of the next (`ex`).
struct Trio {
    p: Pair,
    ex: vec4<f32>,
}

// One output phase of the four blocks: 12 channels of one pixel in each.
struct Blocks12 {
    p0: Trio,
    p1: Trio,
    p2: Trio,
    p3: Trio,
}

alias Phase = Blocks12;

// All 12 channels' biases, in each block (the grid's z is 1, so `og` is 0).
fn phase_bias(og: u32) -> Blocks12 {
    let bias = Trio(Pair(load_weight(params.bias_offset), load_weight(params.bias_offset + 1u)), load_weight(params.bias_offset + 2u));
    return Blocks12(bias, bias, bias, bias);
}

// One tap on the four blocks' pixels x0 … x3 of one phase (this lane's weights at `w`): pair 0
// as `tap_pixels4`, then the first half of pair 1, whose weights follow pair 0's 16 taps.
fn tap(a: Blocks12, x0: vec4<f32>, x1: vec4<f32>, x2: vec4<f32>, x3: vec4<f32>, w: u32, tap_stride: u32) -> Blocks12 {
    let wb = load_weight_texel(w + 16u * tap_stride);
    let p = tap_pixels4(Pixels4(a.p0.p, a.p1.p, a.p2.p, a.p3.p), x0, x1, x2, x3, load_weight_texel(w));
    let ex = tap_half(Half4(a.p0.ex, a.p1.ex, a.p2.ex, a.p3.ex), x0, x1, x2, x3, lo4(wb.x), lo4(wb.y), lo4(wb.z), lo4(wb.w));
    return Blocks12(Trio(p.p0, ex.p0), Trio(p.p1, ex.p1), Trio(p.p2, ex.p2), Trio(p.p3, ex.p3));
}

fn store_pixel(row: u32, col: u32, og: u32, t: Trio) {
    if !inside_output(row, col) {
        return;
    }
    let base = output_index(row, col, og);
    store_group(base, t.p.lo);
    store_group(base + 1u, t.p.hi);
    store_group(base + 2u, t.ex);
}
#else
// One output phase of the four blocks: 8 channels of one pixel in each.
alias Phase = Pixels4;

// Pair `og / 2`'s biases in each block (zero in its upper half where that is padding).
fn phase_bias(og: u32) -> Pixels4 {
    let hi_bias = select(vec4<f32>(0.0), load_weight(params.bias_offset + og + 1u), og + 1u < params.cout_groups);
    let bias = Pair(load_weight(params.bias_offset + og), hi_bias);
    return Pixels4(bias, bias, bias, bias);
}

// One tap on the four blocks' pixels x0 … x3 of one phase (this lane's weights at `w`).
fn tap(a: Pixels4, x0: vec4<f32>, x1: vec4<f32>, x2: vec4<f32>, x3: vec4<f32>, w: u32, tap_stride: u32) -> Pixels4 {
    return tap_pixels4(a, x0, x1, x2, x3, load_weight_texel(w));
}

fn store_pixel(row: u32, col: u32, og: u32, p: Pair) {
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
#endif

// Output pixels (2p + py, 2·q0 + px), (…, 2·q0 + 2 + px), … of one phase.
fn store_phase(row: u32, q0: u32, px: u32, og: u32, a: Phase) {
    let col = 2u * q0 + px;
    store_pixel(row, col, og, a.p0);
    store_pixel(row, col + 2u, og, a.p1);
    store_pixel(row, col + 4u, og, a.p2);
    store_pixel(row, col + 6u, og, a.p3);
}

// 64 invocations as 8 × 8 block rows (`SubgroupInvocation`). With CHANNELS_12, a layer of 9–12
// output channels (3 groups: the DRM's conv5) in one invocation per four blocks: pair 0 and the
// first half of pair 1, so that every loaded input pixel feeds all 12 channels, where
// `deconv4x4_tiled` loads the patch once per pair and computes pair 1's padded half too.
@compute @workgroup_size(64, 1, 1)
#ifdef CHANNELS_12
fn deconv4x4_tiled12(inv: SubgroupInvocation) {
#else
fn deconv4x4_tiled(inv: SubgroupInvocation) {
#endif
    let pair = inv.wg.z;
    let og = pair * 2u;
    // Block row p covers output rows 2p and 2p + 1; the first holds out_row0.
    let p = params.out_row0 / 2u + inv.wg.y * 8u + inv.local / 8u;
    let q0 = (inv.wg.x * 8u + inv.local % 8u) * 4u;
    let b = phase_bias(og);
    var a00 = b;
    var a01 = b;
    var a10 = b;
    var a11 = b;
    let y = i32(p) - 1;
    let x = i32(q0) - 1;
    let groups = params.cin_groups;
    // Taps of one (pair, g) are `groups · 8` vec4 apart.
    let tap_stride = groups * 8u;
    var w = params.weight_offset + pair * 16u * tap_stride + (inv.lane & 7u);
    for (var g = 0u; g < groups; g++) {
        let q = block_patch(y, x, g);
        a00 = tap(a00, q.r1.p1, q.r1.p2, q.r1.p3, q.r1.p4, w + 5u * tap_stride, tap_stride);
        a00 = tap(a00, q.r1.p0, q.r1.p1, q.r1.p2, q.r1.p3, w + 7u * tap_stride, tap_stride);
        a01 = tap(a01, q.r1.p2, q.r1.p3, q.r1.p4, q.r1.p5, w + 4u * tap_stride, tap_stride);
        a01 = tap(a01, q.r1.p1, q.r1.p2, q.r1.p3, q.r1.p4, w + 6u * tap_stride, tap_stride);
        a00 = tap(a00, q.r0.p1, q.r0.p2, q.r0.p3, q.r0.p4, w + 13u * tap_stride, tap_stride);
        a00 = tap(a00, q.r0.p0, q.r0.p1, q.r0.p2, q.r0.p3, w + 15u * tap_stride, tap_stride);
        a01 = tap(a01, q.r0.p2, q.r0.p3, q.r0.p4, q.r0.p5, w + 12u * tap_stride, tap_stride);
        a01 = tap(a01, q.r0.p1, q.r0.p2, q.r0.p3, q.r0.p4, w + 14u * tap_stride, tap_stride);
        a10 = tap(a10, q.r2.p1, q.r2.p2, q.r2.p3, q.r2.p4, w + 1u * tap_stride, tap_stride);
        a10 = tap(a10, q.r2.p0, q.r2.p1, q.r2.p2, q.r2.p3, w + 3u * tap_stride, tap_stride);
        a11 = tap(a11, q.r2.p2, q.r2.p3, q.r2.p4, q.r2.p5, w, tap_stride);
        a11 = tap(a11, q.r2.p1, q.r2.p2, q.r2.p3, q.r2.p4, w + 2u * tap_stride, tap_stride);
        a10 = tap(a10, q.r1.p1, q.r1.p2, q.r1.p3, q.r1.p4, w + 9u * tap_stride, tap_stride);
        a10 = tap(a10, q.r1.p0, q.r1.p1, q.r1.p2, q.r1.p3, w + 11u * tap_stride, tap_stride);
        a11 = tap(a11, q.r1.p2, q.r1.p3, q.r1.p4, q.r1.p5, w + 8u * tap_stride, tap_stride);
        a11 = tap(a11, q.r1.p1, q.r1.p2, q.r1.p3, q.r1.p4, w + 10u * tap_stride, tap_stride);
        w += 8u;
    }
    store_phase(2u * p, q0, 0u, og, a00);
    store_phase(2u * p, q0, 1u, og, a01);
    store_phase(2u * p + 1u, q0, 0u, og, a10);
    store_phase(2u * p + 1u, q0, 1u, og, a11);
}
