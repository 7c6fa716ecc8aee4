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

// One half of four pixels' accumulators: output channels 0–3 or 4–7 of each one's Pair.
struct Half4 {
    p0: vec4<f32>,
    p1: vec4<f32>,
    p2: vec4<f32>,
    p3: vec4<f32>,
}

// One input channel of the four pixels (x0 … x3) times its broadcast weights `s` (that input
// channel's, for the half's 4 output channels), added to their accumulators.
fn mac_channel(a: Half4, s: vec4<f32>, x0: f32, x1: f32, x2: f32, x3: f32) -> Half4 {
    return Half4(fma(s, vec4<f32>(x0), a.p0), fma(s, vec4<f32>(x1), a.p1), fma(s, vec4<f32>(x2), a.p2), fma(s, vec4<f32>(x3), a.p3));
}

// One tap on a half of four pixels x0 … x3: their input channels x, y, z, w in that order,
// each times its broadcast weights (`wx` … `ww`: `lo4` or `hi4` of one component of this lane's
// weight vec4), each broadcast vec4 going to the four pixels at once.
fn tap_half(a: Half4, x0: vec4<f32>, x1: vec4<f32>, x2: vec4<f32>, x3: vec4<f32>, wx: vec4<f32>, wy: vec4<f32>, wz: vec4<f32>, ww: vec4<f32>) -> Half4 {
    let rx = mac_channel(a, wx, x0.x, x1.x, x2.x, x3.x);
    let ry = mac_channel(rx, wy, x0.y, x1.y, x2.y, x3.y);
    let rz = mac_channel(ry, wz, x0.z, x1.z, x2.z, x3.z);
    return mac_channel(rz, ww, x0.w, x1.w, x2.w, x3.w);
}

// One tap on four pixels x0 … x3: this lane's weight vec4 `w` (input channels x, y, z, w of
// output channel `lane`) spread over the subgroup one input channel and half pair at a time
// (`tap_half`). Every accumulator adds input channels x, y, z, w in that order.
fn tap_pixels4(a: Pixels4, x0: vec4<f32>, x1: vec4<f32>, x2: vec4<f32>, x3: vec4<f32>, w: vec4<f32>) -> Pixels4 {
    let lo = tap_half(Half4(a.p0.lo, a.p1.lo, a.p2.lo, a.p3.lo), x0, x1, x2, x3, lo4(w.x), lo4(w.y), lo4(w.z), lo4(w.w));
    let hi = tap_half(Half4(a.p0.hi, a.p1.hi, a.p2.hi, a.p3.hi), x0, x1, x2, x3, hi4(w.x), hi4(w.y), hi4(w.z), hi4(w.w));
    return Pixels4(Pair(lo.p0, hi.p0), Pair(lo.p1, hi.p1), Pair(lo.p2, hi.p2), Pair(lo.p3, hi.p3));
}
