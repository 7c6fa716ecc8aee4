// Weights shared through a subgroup: one vec4 load per lane, handed to every lane by
// subgroupBroadcast (needs subgroups of at least 8 lanes). Prepended to the families that use
// it (conv3x3_tiled.wgsl, deconv4x4_tiled.wgsl) after common.wgsl.
//
// A tap's weights are laid out `[lane 0..7] vec4`: lane l holds output channel l's weights for
// four input channels, so one load per lane gives the subgroup 4 input × 8 output channels.

// The 32 weights of one tap: column `lo_i` holds input channel i's weights for output channels
// 0–3 of the pair, `hi_i` for 4–7.
struct Tap {
    lo0: vec4<f32>,
    lo1: vec4<f32>,
    lo2: vec4<f32>,
    lo3: vec4<f32>,
    hi0: vec4<f32>,
    hi1: vec4<f32>,
    hi2: vec4<f32>,
    hi3: vec4<f32>,
}

// Each lane's vec4 is broadcast whole and transposed here (the same code as four scalar
// broadcasts once Mesa splits vector subgroup operations into components, and shorter).
fn spread(w: vec4<f32>) -> Tap {
    let l0 = subgroupBroadcast(w, 0u);
    let l1 = subgroupBroadcast(w, 1u);
    let l2 = subgroupBroadcast(w, 2u);
    let l3 = subgroupBroadcast(w, 3u);
    let l4 = subgroupBroadcast(w, 4u);
    let l5 = subgroupBroadcast(w, 5u);
    let l6 = subgroupBroadcast(w, 6u);
    let l7 = subgroupBroadcast(w, 7u);
    return Tap(
        vec4<f32>(l0.x, l1.x, l2.x, l3.x),
        vec4<f32>(l0.y, l1.y, l2.y, l3.y),
        vec4<f32>(l0.z, l1.z, l2.z, l3.z),
        vec4<f32>(l0.w, l1.w, l2.w, l3.w),
        vec4<f32>(l4.x, l5.x, l6.x, l7.x),
        vec4<f32>(l4.y, l5.y, l6.y, l7.y),
        vec4<f32>(l4.z, l5.z, l6.z, l7.z),
        vec4<f32>(l4.w, l5.w, l6.w, l7.w),
    );
}

// Eight output channels of one pixel.
struct Pair {
    lo: vec4<f32>,
    hi: vec4<f32>,
}

fn mac(p: Pair, x: vec4<f32>, t: Tap) -> Pair {
    let lo = fma(t.lo3, vec4<f32>(x.w), fma(t.lo2, vec4<f32>(x.z), fma(t.lo1, vec4<f32>(x.y), fma(t.lo0, vec4<f32>(x.x), p.lo))));
    let hi = fma(t.hi3, vec4<f32>(x.w), fma(t.hi2, vec4<f32>(x.z), fma(t.hi1, vec4<f32>(x.y), fma(t.hi0, vec4<f32>(x.x), p.hi))));
    return Pair(lo, hi);
}
