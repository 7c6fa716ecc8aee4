// The DRM's transposed convolution k4 s2 p1 (as deconv4x4.wgsl: out = act(deconv(input) + bias
// [+ skip])) register-tiled with broadcast weights, for adapters with subgroups of ≥ 8 lanes.
//
// Output (2p + py, 2q + px) receives input (iy, ix) through tap (ky, kx) when 2p + py =
// 2·iy − 1 + ky, so each output phase (py, px) has its own 2×2 of the 16 taps, reading input
// rows p − 1 + a with (a, ky) ∈ {(1, 1), (0, 3)} for py = 0 and {(2, 0), (1, 2)} for py = 1 (the
// same for columns). An invocation computes four such 2×2 output blocks side by side (8 × 2
// output pixels) × 8 output channels: per input group it loads the 3×6 input patch (18 loads)
// and one weight vec4 per tap (16 loads, spread over the subgroup), against deconv4x4.wgsl's 5
// loads per 16 FMAs. Every invocation runs the whole loop (no early return) so the broadcasts
// see all lanes.
//
// Tensors and row windows as in deconv4x4.wgsl. A dispatch covers output rows out_row0 ..
// out_row0 + out_rows, which may start or end inside a 2-row block; rows outside are computed
// and not stored. Weights: [pair][tap ky·4 + kx][g][lane 0..7] vec4, lane l of pair `pair`
// being output channel 8·pair + l (zero beyond cout) and the vec4 input channels 4g … 4g+3
// (src/gpu/kernels/deconv.rs `pack_tiled_weights`); the bias is the direct layout's.

// ConvParams: shaders/common.wgsl. Tap, spread, Pair, mac: shaders/broadcast.wgsl.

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

// One output phase of the four blocks: 8 channels of one pixel in each.
struct Blocks {
    b0: Pair,
    b1: Pair,
    b2: Pair,
    b3: Pair,
}

fn mac_blocks(a: Blocks, x0: vec4<f32>, x1: vec4<f32>, x2: vec4<f32>, x3: vec4<f32>, t: Tap) -> Blocks {
    return Blocks(mac(a.b0, x0, t), mac(a.b1, x1, t), mac(a.b2, x2, t), mac(a.b3, x3, t));
}

fn store(row: u32, col: u32, og: u32, p: Pair) {
    if row < params.out_row0 || row >= params.out_row0 + params.out_rows || col >= params.out_width {
        return;
    }
    let base = ((row - params.out_buf_row0) * params.out_width + col) * params.cout_groups + og;
    var lo = p.lo;
    var hi = p.hi;
    if params.skip != 0u {
        lo += load_extra(base);
    }
    store_output(base, activate(lo, params.leaky));
    // The pair's upper half is padding where cout is not a multiple of 8.
    if og + 1u < params.cout_groups {
        if params.skip != 0u {
            hi += load_extra(base + 1u);
        }
        store_output(base + 1u, activate(hi, params.leaky));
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
        var t: Tap;
        let x00 = pixel(y, x, g);
        let x01 = pixel(y, x + 1, g);
        let x02 = pixel(y, x + 2, g);
        let x03 = pixel(y, x + 3, g);
        let x04 = pixel(y, x + 4, g);
        let x05 = pixel(y, x + 5, g);
        let x10 = pixel(y + 1, x, g);
        let x11 = pixel(y + 1, x + 1, g);
        let x12 = pixel(y + 1, x + 2, g);
        let x13 = pixel(y + 1, x + 3, g);
        let x14 = pixel(y + 1, x + 4, g);
        let x15 = pixel(y + 1, x + 5, g);
        let x20 = pixel(y + 2, x, g);
        let x21 = pixel(y + 2, x + 1, g);
        let x22 = pixel(y + 2, x + 2, g);
        let x23 = pixel(y + 2, x + 3, g);
        let x24 = pixel(y + 2, x + 4, g);
        let x25 = pixel(y + 2, x + 5, g);
        t = spread(load_weight(w + 5u * tap_stride));
        a00 = mac_blocks(a00, x11, x12, x13, x14, t);
        t = spread(load_weight(w + 7u * tap_stride));
        a00 = mac_blocks(a00, x10, x11, x12, x13, t);
        t = spread(load_weight(w + 4u * tap_stride));
        a01 = mac_blocks(a01, x12, x13, x14, x15, t);
        t = spread(load_weight(w + 6u * tap_stride));
        a01 = mac_blocks(a01, x11, x12, x13, x14, t);
        t = spread(load_weight(w + 13u * tap_stride));
        a00 = mac_blocks(a00, x01, x02, x03, x04, t);
        t = spread(load_weight(w + 15u * tap_stride));
        a00 = mac_blocks(a00, x00, x01, x02, x03, t);
        t = spread(load_weight(w + 12u * tap_stride));
        a01 = mac_blocks(a01, x02, x03, x04, x05, t);
        t = spread(load_weight(w + 14u * tap_stride));
        a01 = mac_blocks(a01, x01, x02, x03, x04, t);
        t = spread(load_weight(w + 1u * tap_stride));
        a10 = mac_blocks(a10, x21, x22, x23, x24, t);
        t = spread(load_weight(w + 3u * tap_stride));
        a10 = mac_blocks(a10, x20, x21, x22, x23, t);
        t = spread(load_weight(w));
        a11 = mac_blocks(a11, x22, x23, x24, x25, t);
        t = spread(load_weight(w + 2u * tap_stride));
        a11 = mac_blocks(a11, x21, x22, x23, x24, t);
        t = spread(load_weight(w + 9u * tap_stride));
        a10 = mac_blocks(a10, x11, x12, x13, x14, t);
        t = spread(load_weight(w + 11u * tap_stride));
        a10 = mac_blocks(a10, x10, x11, x12, x13, t);
        t = spread(load_weight(w + 8u * tap_stride));
        a11 = mac_blocks(a11, x12, x13, x14, x15, t);
        t = spread(load_weight(w + 10u * tap_stride));
        a11 = mac_blocks(a11, x11, x12, x13, x14, t);
        w += 8u;
    }
    store_blocks(2u * p, q0, 0u, og, a00);
    store_blocks(2u * p, q0, 1u, og, a01);
    store_blocks(2u * p + 1u, q0, 0u, og, a10);
    store_blocks(2u * p + 1u, q0, 1u, og, a11);
}
