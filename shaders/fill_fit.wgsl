// The fill alignment of docs/MODEL.md §4.4 (checkpoints with fill_alignment = trusted-dense):
// after the DRM, §2 step 3b's robust fit of s ≈ a·d̂ + c over the frame pixels whose stereo
// weight W exceeds FILL_TRUST, on a frame where at least FILL_DENSE_FRACTION of the pixels have
// valid stereo. ALIGN_PASSES pairs of dispatches: `fill_partials` (half mode:
// `fill_partials_upsampled`, M, K and B sampled up as resample.wgsl does) runs once per fusion chunk
// (the packed frame and K/B bound from the chunk's first row, as fuse.wgsl binds them) and
// writes per workgroup the six weighted moments (two vec4) from `partial_offset` on;
// `finish_fill` folds every chunk's partials and solves the fit into stats[2]
// (robust_fit.wgsl's (a, c, σ, state); reduce.wgsl's finish_means reset it). fuse.wgsl applies
// it. Keep the constants in sync with src/preprocess.rs (the kernel tests check them).
#import common
#import robust_fit
#import tree_sum
#import upsample

// Keep in sync with `FillFitParams` in src/gpu/kernels/ (checked by the kernel tests).
struct FillFitParams {
    width: u32,
    rows: u32,
    canvas_width: u32,
    pixels_per_workgroup: u32,
    partial_offset: u32,
    partial_count: u32,
    pixel_count: u32,
    half_width: u32,
    half_height: u32,
    half_canvas_width: u32,
    _pad0: u32,
    _pad1: u32,
}

@group(0) @binding(0) var<uniform> params: FillFitParams;
@group(0) @binding(1) var<storage, read_write> stats: array<vec4<f32>, 3>;
@group(0) @binding(2) var<storage, read> frame: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> scale_shift: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> partials: array<vec4<f32>>;
// Half mode: the network's half-resolution packed canvas (its lane M), with K/B at binding 3
// the half-resolution ones.
@group(0) @binding(5) var<storage, read> half_network_frame: array<vec4<f32>>;

const FILL_DENSE_FRACTION: f32 = 0.98;
const FILL_TRUST: f32 = 0.5;

// The moments of one pixel with stereo weight `w`, s and d̂: zero unless its stereo is
// trusted and s, d̂ > 0.
fn fill_moments(w: f32, s: f32, dh: f32) -> array<vec4<f32>, 2> {
    if !(w > FILL_TRUST) || !(s > 0.0) || !(dh > 0.0) {
        return array<vec4<f32>, 2>(vec4<f32>(0.0), vec4<f32>(0.0));
    }
    return fit_moments(s, dh, stats[2]);
}

// The chunk's pixel `i` at full resolution: M, s, d from the packed frame, K/B of its canvas.
fn chunk_moments(i: u32) -> array<vec4<f32>, 2> {
    let canvas = (i / params.width) * params.canvas_width + i % params.width;
    let d = frame[canvas * 2u].w;
    let sm = frame[canvas * 2u + 1u];
    let kb = scale_shift[canvas];
    return fill_moments(stereo_weight(sm.y, sm.x), sm.x, kb.x * d + kb.y);
}

// (M, K, B) at half-canvas pixel (i, j).
fn half_mkb(i: u32, j: u32) -> vec3<f32> {
    let p = i * params.half_canvas_width + j;
    let kb = scale_shift[p];
    return vec3<f32>(half_network_frame[p * 2u + 1u].y, kb.x, kb.y);
}

// Half mode's frame pixel `i`: M, K and B sampled up as resample.wgsl's fusion samples them.
fn upsampled_moments(i: u32) -> array<vec4<f32>, 2> {
    let x = i % params.width;
    let y = i / params.width;
    let b = bilinear_at(x, y, params.half_width, params.half_height);
    let v = bilinear_mix(b, half_mkb(b.y0, b.x0), half_mkb(b.y0, b.x1), half_mkb(b.y1, b.x0), half_mkb(b.y1, b.x1));
    let canvas = y * params.canvas_width + x;
    let d = frame[canvas * 2u].w;
    let s = frame[canvas * 2u + 1u].x;
    return fill_moments(stereo_weight(v.x, s), s, v.y * d + v.z);
}

// Whether this frame's fit is off: given up, or the frame is not dense (too few valid stereo
// pixels, nS of reduce.wgsl). The moments passes then read nothing.
fn fill_skipped() -> bool {
    return stats[2].w == 2.0 || stats[0].z < FILL_DENSE_FRACTION * f32(params.pixel_count);
}

// The chunk pixels workgroup `group` sums: none where the fit is off.
fn workgroup_pixels(group: u32) -> vec2<u32> {
    let start = group * params.pixels_per_workgroup;
    let end = min(start + params.pixels_per_workgroup, params.width * params.rows);
    return vec2<u32>(start, select(end, start, fill_skipped()));
}

fn write_fill_partial(group: u32, lane: u32, lo: vec4<f32>, hi: vec4<f32>) {
    reduce_pair(lane, lo, hi);
    if lane == 0u {
        let at = params.partial_offset + group;
        partials[2u * at] = scratch[0];
        partials[2u * at + 1u] = scratch_hi[0];
    }
}

@compute @workgroup_size(256, 1, 1)
fn fill_partials(@builtin(workgroup_id) wg: vec3<u32>, @builtin(local_invocation_index) lane: u32) {
    let pixels = workgroup_pixels(wg.x);
    var lo = vec4<f32>(0.0);
    var hi = vec4<f32>(0.0);
    for (var i = pixels.x + lane; i < pixels.y; i += WORKGROUP) {
        let m = chunk_moments(i);
        lo += m[0];
        hi += m[1];
    }
    write_fill_partial(wg.x, lane, lo, hi);
}

@compute @workgroup_size(256, 1, 1)
fn fill_partials_upsampled(@builtin(workgroup_id) wg: vec3<u32>, @builtin(local_invocation_index) lane: u32) {
    let pixels = workgroup_pixels(wg.x);
    var lo = vec4<f32>(0.0);
    var hi = vec4<f32>(0.0);
    for (var i = pixels.x + lane; i < pixels.y; i += WORKGROUP) {
        let m = upsampled_moments(i);
        lo += m[0];
        hi += m[1];
    }
    write_fill_partial(wg.x, lane, lo, hi);
}

@compute @workgroup_size(256, 1, 1)
fn finish_fill(@builtin(local_invocation_index) lane: u32) {
    var lo = vec4<f32>(0.0);
    var hi = vec4<f32>(0.0);
    for (var i = lane; i < params.partial_count; i += WORKGROUP) {
        lo += partials[2u * i];
        hi += partials[2u * i + 1u];
    }
    reduce_pair(lane, lo, hi);
    if lane != 0u {
        return;
    }
    if fill_skipped() {
        stats[2] = vec4<f32>(1.0, 0.0, 0.0, 2.0);  // no refit
        return;
    }
    stats[2] = solve_fit(scratch[0], scratch_hi[0], stats[2]);
}
