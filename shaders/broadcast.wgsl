// Weights shared through a subgroup: one vec4 load per lane, handed to every lane by
// subgroupBroadcast (needs subgroups of at least 8 lanes). Imported by conv3x3_tiled.wgsl and
// deconv4x4_tiled.wgsl.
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

// Four pixels' Pair (8 output channels each), accumulating one tap.
struct Pixels4 {
    p0: Pair,
    p1: Pair,
    p2: Pair,
    p3: Pair,
}

// One tap on four pixels x0 … x3: this lane's weight vec4 `w` (input channels x, y, z, w of
// output channel `lane`) spread over the subgroup one input channel and half pair at a time,
// each broadcast vec4 going to the four pixels at once, so that it and the 4 accumulators it
// feeds stay in registers. Every accumulator adds input channels x, y, z, w in that order.
fn tap_pixels4(a: Pixels4, x0: vec4<f32>, x1: vec4<f32>, x2: vec4<f32>, x3: vec4<f32>, w: vec4<f32>) -> Pixels4 {
    var r = a;
    let lox = lo4(w.x);
    r.p0.lo = fma(lox, vec4<f32>(x0.x), r.p0.lo);
    r.p1.lo = fma(lox, vec4<f32>(x1.x), r.p1.lo);
    r.p2.lo = fma(lox, vec4<f32>(x2.x), r.p2.lo);
    r.p3.lo = fma(lox, vec4<f32>(x3.x), r.p3.lo);
    let loy = lo4(w.y);
    r.p0.lo = fma(loy, vec4<f32>(x0.y), r.p0.lo);
    r.p1.lo = fma(loy, vec4<f32>(x1.y), r.p1.lo);
    r.p2.lo = fma(loy, vec4<f32>(x2.y), r.p2.lo);
    r.p3.lo = fma(loy, vec4<f32>(x3.y), r.p3.lo);
    let loz = lo4(w.z);
    r.p0.lo = fma(loz, vec4<f32>(x0.z), r.p0.lo);
    r.p1.lo = fma(loz, vec4<f32>(x1.z), r.p1.lo);
    r.p2.lo = fma(loz, vec4<f32>(x2.z), r.p2.lo);
    r.p3.lo = fma(loz, vec4<f32>(x3.z), r.p3.lo);
    let low = lo4(w.w);
    r.p0.lo = fma(low, vec4<f32>(x0.w), r.p0.lo);
    r.p1.lo = fma(low, vec4<f32>(x1.w), r.p1.lo);
    r.p2.lo = fma(low, vec4<f32>(x2.w), r.p2.lo);
    r.p3.lo = fma(low, vec4<f32>(x3.w), r.p3.lo);
    let hix = hi4(w.x);
    r.p0.hi = fma(hix, vec4<f32>(x0.x), r.p0.hi);
    r.p1.hi = fma(hix, vec4<f32>(x1.x), r.p1.hi);
    r.p2.hi = fma(hix, vec4<f32>(x2.x), r.p2.hi);
    r.p3.hi = fma(hix, vec4<f32>(x3.x), r.p3.hi);
    let hiy = hi4(w.y);
    r.p0.hi = fma(hiy, vec4<f32>(x0.y), r.p0.hi);
    r.p1.hi = fma(hiy, vec4<f32>(x1.y), r.p1.hi);
    r.p2.hi = fma(hiy, vec4<f32>(x2.y), r.p2.hi);
    r.p3.hi = fma(hiy, vec4<f32>(x3.y), r.p3.hi);
    let hiz = hi4(w.z);
    r.p0.hi = fma(hiz, vec4<f32>(x0.z), r.p0.hi);
    r.p1.hi = fma(hiz, vec4<f32>(x1.z), r.p1.hi);
    r.p2.hi = fma(hiz, vec4<f32>(x2.z), r.p2.hi);
    r.p3.hi = fma(hiz, vec4<f32>(x3.z), r.p3.hi);
    let hiw = hi4(w.w);
    r.p0.hi = fma(hiw, vec4<f32>(x0.w), r.p0.hi);
    r.p1.hi = fma(hiw, vec4<f32>(x1.w), r.p1.hi);
    r.p2.hi = fma(hiw, vec4<f32>(x2.w), r.p2.hi);
    r.p3.hi = fma(hiw, vec4<f32>(x3.w), r.p3.hi);
    return r;
}
