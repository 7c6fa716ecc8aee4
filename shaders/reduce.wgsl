// Valid-pixel mean reductions (docs/MODEL.md §2 step 3): μS over valid disparity, μD over valid
// inverse depth. Pass 1 writes one (ΣS, nS, ΣD, nD) per workgroup; pass 2 (`finish_means`) folds
// them into stats[0] = (μS, μD, nS, nD) and resets the depth fit stats[1]. Pass 1 reads the maps
// from f32 storage buffers (`partial_sums_buffers`) or from R32Float textures
// (`partial_sums_textures`).
//
// The robust depth alignment (§2 step 3b, checkpoints with depth_alignment = robust-affine)
// follows as ALIGN_PASSES pairs of dispatches: `align_partials_*` writes per workgroup the six
// weighted moments of the normalised maps about 1 (two vec4), `finish_align` folds them and
// solves the weighted least-squares fit. stats[1] = (a, c, σ, state) in the centred
// coordinates (s − 1 ≈ a·(d − 1) + c): state 0 = no fit yet (the next pass weights every pixel
// 1), 1 = fitted, 2 = given up (no alignment). pack.wgsl applies it. Keep the constants below in
// sync with src/preprocess.rs (the kernel tests check them; tests/gpu_vs_cpu.rs compares the
// aligned outputs with the CPU reference's f64 fit).
#import common

// Keep in sync with `ReduceParams` in src/gpu/kernels/ (checked by the kernel tests).
struct ReduceParams {
    pixel_count: u32,
    depth_is_inverse: u32,
    pixels_per_workgroup: u32,
    partial_count: u32,
    width: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

@group(0) @binding(0) var<uniform> params: ReduceParams;
@group(0) @binding(1) var<storage, read_write> partials: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read_write> stats: array<vec4<f32>, 2>;
@group(0) @binding(3) var<storage, read> disparity_buffer: array<f32>;
@group(0) @binding(4) var<storage, read> depth_buffer: array<f32>;
@group(0) @binding(5) var disparity_texture: texture_2d<f32>;
@group(0) @binding(6) var depth_texture: texture_2d<f32>;

const WORKGROUP: u32 = 256u;
var<workgroup> scratch: array<vec4<f32>, WORKGROUP>;
var<workgroup> scratch_hi: array<vec4<f32>, WORKGROUP>;

// is_valid: shaders/common.wgsl.

fn contribution(s: f32, raw: f32) -> vec4<f32> {
    var acc = vec4<f32>(0.0);
    if is_valid(s) {
        acc += vec4<f32>(s, 1.0, 0.0, 0.0);
    }
    if is_valid(raw) {
        let inv = select(1.0 / raw, raw, params.depth_is_inverse != 0u);
        if is_valid(inv) {
            acc += vec4<f32>(0.0, 0.0, inv, 1.0);
        }
    }
    return acc;
}

// Sums `scratch` and `scratch_hi` over the workgroup into their element 0 (the means use
// only `scratch`; the alignment's six moments need both).
fn tree_reduce(lane: u32) {
    for (var stride = WORKGROUP / 2u; stride > 0u; stride /= 2u) {
        workgroupBarrier();
        if lane < stride {
            scratch[lane] += scratch[lane + stride];
            scratch_hi[lane] += scratch_hi[lane + stride];
        }
    }
    workgroupBarrier();
}

fn write_partial(group: u32, lane: u32, acc: vec4<f32>) {
    scratch[lane] = acc;
    scratch_hi[lane] = vec4<f32>(0.0);
    tree_reduce(lane);
    if lane == 0u {
        partials[group] = scratch[0];
    }
}

@compute @workgroup_size(256, 1, 1)
fn partial_sums_buffers(@builtin(workgroup_id) wg: vec3<u32>, @builtin(local_invocation_index) lane: u32) {
    let start = wg.x * params.pixels_per_workgroup;
    let end = min(start + params.pixels_per_workgroup, params.pixel_count);
    var acc = vec4<f32>(0.0);
    for (var i = start + lane; i < end; i += WORKGROUP) {
        acc += contribution(disparity_buffer[i], depth_buffer[i]);
    }
    write_partial(wg.x, lane, acc);
}

@compute @workgroup_size(256, 1, 1)
fn partial_sums_textures(@builtin(workgroup_id) wg: vec3<u32>, @builtin(local_invocation_index) lane: u32) {
    let start = wg.x * params.pixels_per_workgroup;
    let end = min(start + params.pixels_per_workgroup, params.pixel_count);
    var acc = vec4<f32>(0.0);
    for (var i = start + lane; i < end; i += WORKGROUP) {
        let xy = vec2<u32>(i % params.width, i / params.width);
        acc += contribution(textureLoad(disparity_texture, xy, 0).x, textureLoad(depth_texture, xy, 0).x);
    }
    write_partial(wg.x, lane, acc);
}

@compute @workgroup_size(256, 1, 1)
fn finish_means(@builtin(local_invocation_index) lane: u32) {
    var acc = vec4<f32>(0.0);
    for (var i = lane; i < params.partial_count; i += WORKGROUP) {
        acc += partials[i];
    }
    scratch[lane] = acc;
    scratch_hi[lane] = vec4<f32>(0.0);
    tree_reduce(lane);
    if lane == 0u {
        let t = scratch[0];
        // An empty map gives NaN here; the CPU path refuses such frames before dispatch.
        stats[0] = vec4<f32>(t.x / t.y, t.z / t.w, t.y, t.w);
        stats[1] = vec4<f32>(1.0, 0.0, 0.0, 0.0);
    }
}

const ALIGN_CAUCHY_WIDTH: f32 = 1.0;
const ALIGN_SIGMA_FLOOR: f32 = 0.01;
const ALIGN_MIN_PIXELS: f32 = 16.0;
const ALIGN_MIN_VARIANCE: f32 = 1e-8;

// The weighted moments of one pixel: (w, w·d, w·s, w·d²) and (w·d·s, w·s², 0, 0) of the
// normalised maps about 1; zero unless both are valid.
fn moments(raw_s: f32, raw_d: f32) -> array<vec4<f32>, 2> {
    var out = array<vec4<f32>, 2>(vec4<f32>(0.0), vec4<f32>(0.0));
    let fit = stats[1];
    if !is_valid(raw_s) || !is_valid(raw_d) || fit.w == 2.0 {
        return out;
    }
    let inv = select(1.0 / raw_d, raw_d, params.depth_is_inverse != 0u);
    if !is_valid(inv) {
        return out;
    }
    let s = raw_s / stats[0].x - 1.0;
    let d = inv / stats[0].y - 1.0;
    var w = 1.0;
    if fit.w == 1.0 {
        let r = (s - fit.x * d - fit.y) / (ALIGN_CAUCHY_WIDTH * fit.z);
        w = 1.0 / (1.0 + r * r);
    }
    out[0] = vec4<f32>(w, w * d, w * s, w * d * d);
    out[1] = vec4<f32>(w * d * s, w * s * s, 0.0, 0.0);
    return out;
}

fn write_align_partial(group: u32, lane: u32, lo: vec4<f32>, hi: vec4<f32>) {
    scratch[lane] = lo;
    scratch_hi[lane] = hi;
    tree_reduce(lane);
    if lane == 0u {
        partials[2u * group] = scratch[0];
        partials[2u * group + 1u] = scratch_hi[0];
    }
}

@compute @workgroup_size(256, 1, 1)
fn align_partials_buffers(@builtin(workgroup_id) wg: vec3<u32>, @builtin(local_invocation_index) lane: u32) {
    let start = wg.x * params.pixels_per_workgroup;
    let end = min(start + params.pixels_per_workgroup, params.pixel_count);
    var lo = vec4<f32>(0.0);
    var hi = vec4<f32>(0.0);
    for (var i = start + lane; i < end; i += WORKGROUP) {
        let m = moments(disparity_buffer[i], depth_buffer[i]);
        lo += m[0];
        hi += m[1];
    }
    write_align_partial(wg.x, lane, lo, hi);
}

@compute @workgroup_size(256, 1, 1)
fn align_partials_textures(@builtin(workgroup_id) wg: vec3<u32>, @builtin(local_invocation_index) lane: u32) {
    let start = wg.x * params.pixels_per_workgroup;
    let end = min(start + params.pixels_per_workgroup, params.pixel_count);
    var lo = vec4<f32>(0.0);
    var hi = vec4<f32>(0.0);
    for (var i = start + lane; i < end; i += WORKGROUP) {
        let xy = vec2<u32>(i % params.width, i / params.width);
        let m = moments(textureLoad(disparity_texture, xy, 0).x, textureLoad(depth_texture, xy, 0).x);
        lo += m[0];
        hi += m[1];
    }
    write_align_partial(wg.x, lane, lo, hi);
}

@compute @workgroup_size(256, 1, 1)
fn finish_align(@builtin(local_invocation_index) lane: u32) {
    var lo = vec4<f32>(0.0);
    var hi = vec4<f32>(0.0);
    for (var i = lane; i < params.partial_count; i += WORKGROUP) {
        lo += partials[2u * i];
        hi += partials[2u * i + 1u];
    }
    scratch[lane] = lo;
    scratch_hi[lane] = hi;
    tree_reduce(lane);
    if lane != 0u || stats[1].w == 2.0 {
        return;
    }
    let m = scratch[0];
    let n = scratch_hi[0];
    // The first fit weights every pixel 1, so its Σw is the pixel count.
    if stats[1].w == 0.0 && m.x < ALIGN_MIN_PIXELS {
        stats[1] = vec4<f32>(1.0, 0.0, 0.0, 2.0);
        return;
    }
    let md = m.y / m.x;
    let ms = m.z / m.x;
    let vd = m.w / m.x - md * md;
    let cds = n.x / m.x - md * ms;
    let vs = n.y / m.x - ms * ms;
    if !(vd > ALIGN_MIN_VARIANCE) {
        stats[1] = vec4<f32>(1.0, 0.0, 0.0, 2.0);
        return;
    }
    let a = cds / vd;
    let c = ms - a * md;
    let sigma = max(sqrt(max(vs - a * cds, 0.0)), ALIGN_SIGMA_FLOOR);
    stats[1] = vec4<f32>(a, c, sigma, 1.0);
}
