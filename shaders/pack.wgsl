// Image normalisation, scale normalisation and replicate padding into the packed frame.
//
// Each canvas pixel gets two vec4: [r g b d] and [s M 0 0] (M is written later by the OPM head).
// Padded pixels copy the nearest frame pixel to their left/top (docs/MODEL.md §2 step 4).
// A dispatch packs canvas rows row0 .. row_end into a binding of the frame whose row 0 is canvas
// row row0 (ARCHITECTURE.md "Bands": row windows).
// The left image is any float-sampled texture (Rgba8Unorm, Rgba16Float, Rgba32Float …); the
// maps come from f32 storage buffers (`pack_frame_buffers`) or R32Float textures
// (`pack_frame_textures`).
#import common

// Keep in sync with `PackParams` in src/gpu/kernels/ (checked by the kernel tests).
struct PackParams {
    width: u32,
    height: u32,
    canvas_width: u32,
    row_end: u32,
    depth_is_inverse: u32,
    row0: u32,
    _pad0: u32,
    _pad1: u32,
    mean: vec4<f32>,
    std_dev: vec4<f32>,
}

@group(0) @binding(0) var<uniform> params: PackParams;
// stats[0] = (μS, μD, nS, nD); stats[1] = the depth fit (a, c, σ, state) of reduce.wgsl.
@group(0) @binding(1) var<storage, read> stats: array<vec4<f32>, 2>;
@group(0) @binding(2) var left: texture_2d<f32>;
@group(0) @binding(3) var<storage, read_write> frame: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> disparity_buffer: array<f32>;
@group(0) @binding(5) var<storage, read> depth_buffer: array<f32>;
@group(0) @binding(6) var disparity_texture: texture_2d<f32>;
@group(0) @binding(7) var depth_texture: texture_2d<f32>;

// is_valid: shaders/common.wgsl.

// The canvas row of invocation `id`.
fn canvas_row(id: vec3<u32>) -> u32 {
    return params.row0 + id.y;
}

// The frame pixel a canvas pixel replicates.
fn source_pixel(id: vec3<u32>) -> vec2<u32> {
    return vec2<u32>(min(id.x, params.width - 1u), min(canvas_row(id), params.height - 1u));
}

fn inside(id: vec3<u32>) -> bool {
    return id.x < params.canvas_width && canvas_row(id) < params.row_end;
}

fn pack(id: vec3<u32>, src: vec2<u32>, raw_s: f32, raw_d: f32) {
    let color = vec4<f32>(textureLoad(left, src, 0).xyz, 0.0);
    let x = (color - params.mean) / params.std_dev;
    let s = select(0.0, raw_s / stats[0].x, is_valid(raw_s));
    var d = 0.0;
    if is_valid(raw_d) {
        let inv = select(1.0 / raw_d, raw_d, params.depth_is_inverse != 0u);
        d = select(0.0, inv / stats[0].y, is_valid(inv));
    }
    // §2 step 3b: a fitted alignment with a positive slope maps valid d to a·(d − 1) + c + 1.
    let fit = stats[1];
    if d > 0.0 && fit.w == 1.0 && fit.x > 0.0 {
        d = fit.x * (d - 1.0) + fit.y + 1.0;
    }
    // Row id.y of the dispatch is row id.y of the bound window.
    let dst = (id.y * params.canvas_width + id.x) * 2u;
    frame[dst] = vec4<f32>(x.xyz, d);
    frame[dst + 1u] = vec4<f32>(s, 0.0, 0.0, 0.0);
}

@compute @workgroup_size(8, 8, 1)
fn pack_frame_buffers(@builtin(global_invocation_id) id: vec3<u32>) {
    if !inside(id) {
        return;
    }
    let src = source_pixel(id);
    let i = src.y * params.width + src.x;
    pack(id, src, disparity_buffer[i], depth_buffer[i]);
}

@compute @workgroup_size(8, 8, 1)
fn pack_frame_textures(@builtin(global_invocation_id) id: vec3<u32>) {
    if !inside(id) {
        return;
    }
    let src = source_pixel(id);
    pack(id, src, textureLoad(disparity_texture, src, 0).x, textureLoad(depth_texture, src, 0).x);
}
