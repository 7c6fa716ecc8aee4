// Shared by every kernel of the engine: each shader file imports it (`#import common`, put in
// place when the module is assembled: src/gpu/kernels/compose.rs), so nothing here is copied
// into a family's file. The constants the host also uses are checked against it by the kernel
// tests.

// The layer parameters of the 3×3 and 4×4 convolutions (every family but Winograd's).
// Keep in sync with `ConvParams` in src/gpu/kernels/direct.rs (checked by its naga test).
struct ConvParams {
    in_width: u32,
    in_height: u32,
    in_row0: u32,
    cin_groups: u32,
    out_width: u32,
    out_rows: u32,
    out_row0: u32,
    cout_groups: u32,
    out_buf_row0: u32,
    stride: u32,
    leaky: u32,
    weight_offset: u32,
    bias_offset: u32,
    pos_per_axis: u32,
    pos_cols_offset: u32,
    // Deconvolution only (deconv4x4.wgsl): non-zero adds a skip tensor before the activation.
    skip: u32,
}

// LeakyReLU's negative slope (docs/MODEL.md; `model::LEAKY_SLOPE` on the host).
const LEAKY_SLOPE: f32 = 0.1;

// The layer epilogue: LeakyReLU when `leaky` is non-zero, else the identity.
fn activate(v: vec4<f32>, leaky: u32) -> vec4<f32> {
    if leaky != 0u {
        return select(v * LEAKY_SLOPE, v, v >= vec4<f32>(0.0));
    }
    return v;
}

// docs/MODEL.md §1: finite and positive, tested on the bits so that no fast-math assumption
// can drop the check.
fn is_valid(v: f32) -> bool {
    let exponent = bitcast<u32>(v) & 0x7f800000u;
    return exponent != 0x7f800000u && v > 0.0;
}

// The weight the fusion puts on the stereo value (MODEL.md §4.3): the network's M where the
// stereo input is valid, 0 where it has none (s = 0 after normalisation).
fn stereo_weight(m: f32, s: f32) -> f32 {
    return select(0.0, m, s > 0.0);
}

// The fusion (paper eqs. 1–2) at one pixel: the aligned inverse depth d̂ = K·d + B and the
// refined disparity ŝ = M·s + (1 − M)·d̂, returned as (ŝ, d̂), both still normalised by μS.
fn fuse_pixel(m: f32, s: f32, d: f32, k: f32, b: f32) -> vec2<f32> {
    return fuse_fill(m, s, k * d + b);
}

// ŝ = M·s + (1 − M)·fill, returned as (ŝ, fill).
fn fuse_fill(m: f32, s: f32, fill: f32) -> vec2<f32> {
    return vec2<f32>(m * s + (1.0 - m) * fill, fill);
}

// The fill of MODEL.md §4.4 for d̂ under the fill fit (a, c, σ, state) of fill_fit.wgsl (centred
// coordinates): 1 + a·(d̂ − 1) + c where the fit succeeded with a positive finite slope and a
// finite shift and d̂ > 0, d̂ elsewhere.
fn aligned_fill(fit: vec4<f32>, dh: f32) -> f32 {
    let finite_shift = (bitcast<u32>(fit.y) & 0x7f800000u) != 0x7f800000u;
    let fitted = fit.w == 1.0 && is_valid(fit.x) && finite_shift;
    return select(dh, 1.0 + fit.x * (dh - 1.0) + fit.y, fitted && dh > 0.0);
}
