// The GEMMs of Winograd F(6×6, 3×3) (shaders/winograd_common.wgsl): 64 independent products
// M[ξ] = U[ξ] · V[ξ], V read from the input binding, M written to the output binding, with the
// weights spread over a subgroup of at least 8 lanes. Entry points:
//   winograd_gemm32   4 tiles × 32 output channels per invocation (cout a multiple of 32)
//   winograd_gemm64   4 tiles × 64 output channels per invocation (cout a multiple of 64)
#import common
#import storage
#import winograd_common
#import subgroup_entry

// The uniform, the constants and the layouts: shaders/winograd_common.wgsl; the storage
// bindings, their accessors and the weight texture: shaders/storage.wgsl.

// Tiles one workgroup of winograd_gemm32 computes (64 invocations × 4); the host pads each
// chunk's tiles to a multiple of it (`kernels::winograd::GEMM_TILES`, checked by its test).
const GEMM_TILES: u32 = 256u;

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

// `gemm_group` with this lane's 4 weight vec4 of the block, read as texels from `w` on.
fn gemm_block(a: Acc32, x: Four, w: u32) -> Acc32 {
    return gemm_group(a, x, load_weight_texel(w), load_weight_texel(w + 1u), load_weight_texel(w + 2u), load_weight_texel(w + 3u));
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

// Where a GEMM invocation works: the lowest of its tiles (t0, t0 + 64, t0 + 128, t0 + 192), its
// ξ, this lane's first weight vec4 of 32-channel block `block`, the first V vec4 of its tiles and
// the step between them, and how many input groups it runs (`live_groups`).
struct GemmInvocation {
    t0: u32,
    xi: u32,
    w: u32,
    v: u32,
    step: u32,
    steps: u32,
}

// The invocation `inv` of workgroup (block, ξ, tile block of 256), for weight block `block`.
fn gemm_invocation(inv: SubgroupInvocation, block: u32) -> GemmInvocation {
    let t0 = inv.wg.z * GEMM_TILES + inv.local;
    let xi = inv.wg.y;
    let groups = params.cin_groups;
    let w = params.weight_offset + ((block * XI_COUNT + xi) * groups) * 32u + (inv.lane & 7u) * 4u;
    return GemmInvocation(t0, xi, w, m_index(xi, t0, 0u, groups), 64u * groups * XI_UNIT, live_groups(t0, groups));
}

// workgroup (32-channel block, ξ, tile block of 256); invocation = tiles t, t + 64, t + 128,
// t + 192 × 32 output channels: 128 accumulators and 8 loads per 512 FMAs (measured ~18 % faster
// than 2 tiles × 32 on lavapipe although the accumulators spill). The channel blocks of one
// (ξ, tile block) are adjacent workgroups, so their V stays in cache.
@compute @workgroup_size(64, 1, 1)
fn winograd_gemm32(inv: SubgroupInvocation) {
    let block = inv.wg.x;
    let at = gemm_invocation(inv, block);
    var a = zero_acc32();
    var w = at.w;
    var v = at.v;
    for (var g = 0u; g < at.steps; g++) {
        a = gemm_block(a, load_tiles(v, at.step), w);
        w += 32u;
        v += XI_UNIT;
    }
    if at.steps > 0u {
        store_acc32(at.xi, block, at.t0, a);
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
fn winograd_gemm64(inv: SubgroupInvocation) {
    let block = 2u * inv.wg.x;
    let at = gemm_invocation(inv, block);
    // From one 32-channel weight block to the next.
    let next = XI_COUNT * params.cin_groups * 32u;
    var a = zero_acc32();
    var b = zero_acc32();
    var w = at.w;
    var v = at.v;
    for (var g = 0u; g < at.steps; g++) {
        let x = load_tiles(v, at.step);
        a = gemm_block(a, x, w);
        b = gemm_block(b, x, w + next);
        w += 32u;
        v += XI_UNIT;
    }
    if at.steps > 0u {
        store_acc32(at.xi, block, at.t0, a);
        store_acc32(at.xi, block + 1u, at.t0, b);
    }
}
