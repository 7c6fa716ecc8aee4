// Half-resolution mode (Resolution::Half, ARCHITECTURE.md "Half-resolution mode"):
// `downsample_frame` box-filters the packed full-resolution canvas 2×2 into the network's
// half-resolution canvas; `fuse_upsampled` samples M, K and B bilinearly back up and fuses them
// with the full-resolution s and d (the fusion and crop of fuse.wgsl, with the fill fit of
// fill_fit.wgsl's `fill_partials_upsampled` where it ran).
#import common
#import upsample

// Keep in sync with `ResampleParams` in src/gpu/kernels/ (checked by the kernel tests).
struct ResampleParams {
    width: u32,
    height: u32,
    canvas_width: u32,
    half_width: u32,
    half_height: u32,
    half_canvas_width: u32,
    half_canvas_height: u32,
    _pad: u32,
}

@group(0) @binding(0) var<uniform> params: ResampleParams;

// downsample_frame bindings.
@group(0) @binding(1) var<storage, read> full_frame: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read_write> half_frame: array<vec4<f32>>;

// Half canvas pixel (i, j) replicates half-frame pixel (min(i, h2−1), min(j, w2−1)), which is
// the mean of full-canvas pixels (2i′ + a, 2j′ + b), a, b ∈ {0, 1}. M is left 0 for the OPM head.
@compute @workgroup_size(8, 8, 1)
fn downsample_frame(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= params.half_canvas_width || id.y >= params.half_canvas_height {
        return;
    }
    let i = min(id.y, params.half_height - 1u) * 2u;
    let j = min(id.x, params.half_width - 1u) * 2u;
    let w = params.canvas_width;
    let p00 = (i * w + j) * 2u;
    let p01 = p00 + 2u;
    let p10 = p00 + w * 2u;
    let p11 = p10 + 2u;
    let a = (full_frame[p00] + full_frame[p01] + full_frame[p10] + full_frame[p11]) * 0.25;
    let b = (full_frame[p00 + 1u] + full_frame[p01 + 1u] + full_frame[p10 + 1u] + full_frame[p11 + 1u]) * 0.25;
    let dst = (id.y * params.half_canvas_width + id.x) * 2u;
    half_frame[dst] = a;
    half_frame[dst + 1u] = vec4<f32>(b.x, 0.0, 0.0, 0.0);
}

// fuse_upsampled bindings (the first ones as in fuse.wgsl).
@group(0) @binding(1) var<storage, read> stats: array<vec4<f32>, 3>;
@group(0) @binding(2) var<storage, read> frame: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> half_scale_shift: array<vec4<f32>>;
@group(0) @binding(4) var refined_disparity: texture_storage_2d<r32float, write>;
@group(0) @binding(5) var occlusion: texture_storage_2d<r32float, write>;
@group(0) @binding(6) var refined_inverse_depth: texture_storage_2d<r32float, write>;
@group(0) @binding(7) var<storage, read> half_network_frame: array<vec4<f32>>;

// (M, K, B) at half-canvas pixel (i, j).
fn mkb(i: u32, j: u32) -> vec3<f32> {
    let p = i * params.half_canvas_width + j;
    let kb = half_scale_shift[p];
    return vec3<f32>(half_network_frame[p * 2u + 1u].y, kb.x, kb.y);
}

// (M, K, B) at frame pixel (x, y), sampled up (upsample.wgsl).
fn upsampled_mkb(x: u32, y: u32) -> vec3<f32> {
    let b = bilinear_at(x, y, params.half_width, params.half_height);
    return bilinear_mix(b, mkb(b.y0, b.x0), mkb(b.y0, b.x1), mkb(b.y1, b.x0), mkb(b.y1, b.x1));
}

@compute @workgroup_size(8, 8, 1)
fn fuse_upsampled(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= params.width || id.y >= params.height {
        return;
    }
    let v = upsampled_mkb(id.x, id.y);
    let canvas = id.y * params.canvas_width + id.x;
    let d = frame[canvas * 2u].w;
    let s = frame[canvas * 2u + 1u].x;
    let m = stereo_weight(v.x, s);
    let fused = fuse_fill(m, s, aligned_fill(stats[2], v.y * d + v.z));
    let xy = id.xy;
    textureStore(refined_disparity, xy, vec4<f32>(stats[0].x * fused.x, 0.0, 0.0, 1.0));
    textureStore(occlusion, xy, vec4<f32>(1.0 - m, 0.0, 0.0, 1.0));
    textureStore(refined_inverse_depth, xy, vec4<f32>(stats[0].x * fused.y, 0.0, 0.0, 1.0));
}
