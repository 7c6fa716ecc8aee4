// The DRM head (2 output channels, K and B) on subgroups of at least 8 lanes: 4×4 px per
// invocation from a 6×6 input patch per input group, as conv3x3.wgsl's `conv3x3_narrow`, but
// with the group's weights spread over the subgroup: its 18 weight vec4 (9 taps × 2 output
// channels, each holding input channels 4g … 4g+3) are padded to HEAD_WEIGHTS_PER_GROUP, and
// each of 8 lanes loads 3 texels where the direct kernel loads all 36 of its 4-channel layout
// per lane (per lane and component on lavapipe). Only the two real output channels are
// computed. Weights: [g][tap·2 + o] vec4 (src/gpu/kernels/tiled.rs `pack_head_weights`), read
// as texels of the weight texture (binding 5); the bias is the direct layout's, from binding 1.
// Tensors and band rows as in conv3x3.wgsl.
#import common
#import storage
#import tiled_input
#import head_block
#import subgroup_entry

// The uniform (binding 0) and `pixel`: shaders/tiled_input.wgsl; the storage bindings and their
// accessors: shaders/storage.wgsl; HeadKernel, HeadBlock and `head_block`:
// shaders/head_block.wgsl (Row6 and `row6`: shaders/row6.wgsl).

// Weight vec4 per input group in the head's layout (`tiled::HEAD_WEIGHTS_PER_GROUP`).
const HEAD_WEIGHTS_PER_GROUP: u32 = 24u;

// One tap's weights for K (`k`) and B (`b`), input channels x, y, z, w.
struct HeadTap {
    k: vec4<f32>,
    b: vec4<f32>,
}

// The 9 taps of one input group, from the group's weights at `w` (this lane's first vec4).
fn head_weights(w: u32) -> HeadKernel {
    let a = load_weight_texel(w);
    let b = load_weight_texel(w + 8u);
    let c = load_weight_texel(w + 16u);
    return HeadKernel(
        HeadTap(subgroupBroadcast(a, 0u), subgroupBroadcast(a, 1u)),
        HeadTap(subgroupBroadcast(a, 2u), subgroupBroadcast(a, 3u)),
        HeadTap(subgroupBroadcast(a, 4u), subgroupBroadcast(a, 5u)),
        HeadTap(subgroupBroadcast(a, 6u), subgroupBroadcast(a, 7u)),
        HeadTap(subgroupBroadcast(b, 0u), subgroupBroadcast(b, 1u)),
        HeadTap(subgroupBroadcast(b, 2u), subgroupBroadcast(b, 3u)),
        HeadTap(subgroupBroadcast(b, 4u), subgroupBroadcast(b, 5u)),
        HeadTap(subgroupBroadcast(b, 6u), subgroupBroadcast(b, 7u)),
        HeadTap(subgroupBroadcast(c, 0u), subgroupBroadcast(c, 1u)),
    );
}

// One tap on one pixel: K and B plus the pixel's 4 input channels times the tap's weights.
fn head_mac(acc: vec2<f32>, x: vec4<f32>, t: HeadTap) -> vec2<f32> {
    let k = fma(t.k.w, x.w, fma(t.k.z, x.z, fma(t.k.y, x.y, fma(t.k.x, x.x, acc.x))));
    let b = fma(t.b.w, x.w, fma(t.b.z, x.z, fma(t.b.y, x.y, fma(t.b.x, x.x, acc.y))));
    return vec2<f32>(k, b);
}

// K and B of four output pixels of one row.
struct HeadQuad {
    c0: vec2<f32>,
    c1: vec2<f32>,
    c2: vec2<f32>,
    c3: vec2<f32>,
}

alias HeadRow = HeadQuad;

// One kernel row (taps t0, t1, t2) applied to patch row p, added to an output row's 4 pixels.
fn head_row(acc: HeadQuad, p: Row6, t0: HeadTap, t1: HeadTap, t2: HeadTap) -> HeadQuad {
    return HeadQuad(
        head_mac(head_mac(head_mac(acc.c0, p.p0, t0), p.p1, t1), p.p2, t2),
        head_mac(head_mac(head_mac(acc.c1, p.p1, t0), p.p2, t1), p.p3, t2),
        head_mac(head_mac(head_mac(acc.c2, p.p2, t0), p.p3, t1), p.p4, t2),
        head_mac(head_mac(head_mac(acc.c3, p.p3, t0), p.p4, t1), p.p5, t2),
    );
}

fn store_head_pixel(row: u32, col: u32, v: vec2<f32>) {
    if row < params.out_row0 + params.out_rows && col < params.out_width {
        let i = (row - params.out_buf_row0) * params.out_width + col;
        store_output(i, activate(vec4<f32>(v, 0.0, 0.0), params.leaky));
    }
}

fn store_head_row(row: u32, col: u32, q: HeadQuad) {
    store_head_pixel(row, col, q.c0);
    store_head_pixel(row, col + 1u, q.c1);
    store_head_pixel(row, col + 2u, q.c2);
    store_head_pixel(row, col + 3u, q.c3);
}

// 64 invocations as 8 × 8 blocks of 4×4 px (`SubgroupInvocation`); every
// invocation runs the loop, so the broadcasts see all lanes, and stores only its pixels inside
// the dispatch's rows and the tensor.
@compute @workgroup_size(64, 1, 1)
fn conv3x3_tiled_head(inv: SubgroupInvocation) {
    let row = params.out_row0 + (inv.wg.y * 8u + inv.local / 8u) * 4u;
    let col = (inv.wg.x * 8u + inv.local % 8u) * 4u;
    let bias = load_weight(params.bias_offset).xy;
    let start = HeadQuad(bias, bias, bias, bias);
    var o = HeadBlock(start, start, start, start);
    let y = i32(row) - 1;
    let x = i32(col) - 1;
    var w = params.weight_offset + (inv.lane & 7u);
    for (var g = 0u; g < params.cin_groups; g++) {
        o = head_block(o, y, x, g, head_weights(w));
        w += HEAD_WEIGHTS_PER_GROUP;
    }
    store_head_row(row, col, o.o0);
    store_head_row(row + 1u, col, o.o1);
    store_head_row(row + 2u, col, o.o2);
    store_head_row(row + 3u, col, o.o3);
}
