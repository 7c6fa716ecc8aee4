// Valid-pixel mean reductions (docs/MODEL.md §2 step 3): μS over valid disparity, μD over valid
// inverse depth. Pass 1 writes one (ΣS, nS, ΣD, nD) per workgroup; pass 2 (`finish_means`) folds
// them into stats[0] = (μS, μD, nS, nD) and resets the depth fit stats[1] and the fill fit
// stats[2] (§4.4, fill_fit.wgsl). Pass 1 reads the maps
// from f32 storage buffers (`partial_sums_buffers`) or from R32Float textures
// (`partial_sums_textures`).
//
// The robust depth alignment (§2 step 3b, checkpoints with depth_alignment = robust-affine)
// follows as ALIGN_PASSES pairs of dispatches: `align_partials_*` writes per workgroup the six
// weighted moments of the normalised maps about 1 (two vec4), `finish_align` folds them and
// solves the weighted least-squares fit (robust_fit.wgsl): stats[1] = (a, c, σ, state).
// pack.wgsl applies it (tests/gpu_vs_cpu.rs compares the aligned outputs with the CPU
// reference's f64 fit).
#import common
#import robust_fit
#import tree_sum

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
@group(0) @binding(2) var<storage, read_write> stats: array<vec4<f32>, 3>;
@group(0) @binding(3) var<storage, read> disparity_buffer: array<f32>;
@group(0) @binding(4) var<storage, read> depth_buffer: array<f32>;
@group(0) @binding(5) var disparity_texture: texture_2d<f32>;
@group(0) @binding(6) var depth_texture: texture_2d<f32>;

// is_valid: shaders/common.wgsl; WORKGROUP, scratch, scratch_hi and tree_reduce:
// shaders/tree_sum.wgsl.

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

fn write_partial(group: u32, lane: u32, acc: vec4<f32>) {
    reduce_pair(lane, acc, vec4<f32>(0.0));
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
    reduce_pair(lane, acc, vec4<f32>(0.0));
    if lane == 0u {
        let t = scratch[0];
        // An empty map gives NaN here; the CPU path refuses such frames before dispatch.
        stats[0] = vec4<f32>(t.x / t.y, t.z / t.w, t.y, t.w);
        stats[1] = vec4<f32>(1.0, 0.0, 0.0, 0.0);
        stats[2] = vec4<f32>(1.0, 0.0, 0.0, 0.0);
    }
}

// The moments of one pixel of the raw maps: zero unless both are valid (robust_fit.wgsl).
fn moments(raw_s: f32, raw_d: f32) -> array<vec4<f32>, 2> {
    let inv = select(1.0 / raw_d, raw_d, params.depth_is_inverse != 0u);
    if !is_valid(raw_s) || !is_valid(raw_d) || !is_valid(inv) {
        return array<vec4<f32>, 2>(vec4<f32>(0.0), vec4<f32>(0.0));
    }
    return fit_moments(raw_s / stats[0].x, inv / stats[0].y, stats[1]);
}

fn write_align_partial(group: u32, lane: u32, lo: vec4<f32>, hi: vec4<f32>) {
    reduce_pair(lane, lo, hi);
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
    reduce_pair(lane, lo, hi);
    if lane == 0u {
        stats[1] = solve_fit(scratch[0], scratch_hi[0], stats[1]);
    }
}
