// Weights shared through a subgroup: one vec4 load per lane, handed to every lane by
// subgroupBroadcast (needs subgroups of at least 8 lanes). Prepended to the families that use
// it (conv3x3_tiled.wgsl, deconv4x4_tiled.wgsl) after common.wgsl.
//
// A tap's weights are laid out `[lane 0..7] vec4`: lane l holds output channel l's weights for
// four input channels, so one load per lane gives the subgroup 4 input × 8 output channels.

// Input channel weights `w` (one component of this lane's vec4) of output channels 0–3 (`lo4`)
// and 4–7 (`hi4`) of the pair, broadcast from the lanes that hold them, one component at a
// time, each straight into the FMAs of every pixel it feeds. (This form alone measured no
// faster than broadcasting a lane's vec4 whole; with it, the transposed convolutions gained from
// texel weights: docs/PERFORMANCE.md, "Weights as texels".)
fn lo4(w: f32) -> vec4<f32> {
    return vec4<f32>(subgroupBroadcast(w, 0u), subgroupBroadcast(w, 1u), subgroupBroadcast(w, 2u), subgroupBroadcast(w, 3u));
}

fn hi4(w: f32) -> vec4<f32> {
    return vec4<f32>(subgroupBroadcast(w, 4u), subgroupBroadcast(w, 5u), subgroupBroadcast(w, 6u), subgroupBroadcast(w, 7u));
}

// Eight output channels of one pixel.
struct Pair {
    lo: vec4<f32>,
    hi: vec4<f32>,
}
