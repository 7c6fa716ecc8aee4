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

fn spread(w: vec4<f32>) -> Tap {
    return Tap(
        vec4<f32>(subgroupBroadcast(w.x, 0u), subgroupBroadcast(w.x, 1u), subgroupBroadcast(w.x, 2u), subgroupBroadcast(w.x, 3u)),
        vec4<f32>(subgroupBroadcast(w.y, 0u), subgroupBroadcast(w.y, 1u), subgroupBroadcast(w.y, 2u), subgroupBroadcast(w.y, 3u)),
        vec4<f32>(subgroupBroadcast(w.z, 0u), subgroupBroadcast(w.z, 1u), subgroupBroadcast(w.z, 2u), subgroupBroadcast(w.z, 3u)),
        vec4<f32>(subgroupBroadcast(w.w, 0u), subgroupBroadcast(w.w, 1u), subgroupBroadcast(w.w, 2u), subgroupBroadcast(w.w, 3u)),
        vec4<f32>(subgroupBroadcast(w.x, 4u), subgroupBroadcast(w.x, 5u), subgroupBroadcast(w.x, 6u), subgroupBroadcast(w.x, 7u)),
        vec4<f32>(subgroupBroadcast(w.y, 4u), subgroupBroadcast(w.y, 5u), subgroupBroadcast(w.y, 6u), subgroupBroadcast(w.y, 7u)),
        vec4<f32>(subgroupBroadcast(w.z, 4u), subgroupBroadcast(w.z, 5u), subgroupBroadcast(w.z, 6u), subgroupBroadcast(w.z, 7u)),
        vec4<f32>(subgroupBroadcast(w.w, 4u), subgroupBroadcast(w.w, 5u), subgroupBroadcast(w.w, 6u), subgroupBroadcast(w.w, 7u)),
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
