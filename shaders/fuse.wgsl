// The mask-weighted fusion (paper eqs. 1–2), the crop back to the frame and the μS rescale:
// d̂ = K·d + B, ŝ = M·s + (1 − M)·d̂ (d̂ refitted by §4.4's fill fit, stats[2], where that
// ran: fill_fit.wgsl); writes μS·ŝ, 1 − M and μS·d̂ into three H×W R32Float
// textures the host can sample. A dispatch writes frame rows row0 .. row_end and binds the
// packed frame and K/B from canvas row row0 on (ARCHITECTURE.md "Bands": row windows).
#import common

// Keep in sync with `FuseParams` in src/gpu/kernels/ (checked by the kernel tests).
struct FuseParams {
    width: u32,
    row_end: u32,
    canvas_width: u32,
    row0: u32,
}

@group(0) @binding(0) var<uniform> params: FuseParams;
// stats[0] = (μS, μD, nS, nD); stats[2] = the fill fit (reduce.wgsl, fill_fit.wgsl).
@group(0) @binding(1) var<storage, read> stats: array<vec4<f32>, 3>;
@group(0) @binding(2) var<storage, read> frame: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> scale_shift: array<vec4<f32>>;
@group(0) @binding(4) var refined_disparity: texture_storage_2d<r32float, write>;
@group(0) @binding(5) var occlusion: texture_storage_2d<r32float, write>;
@group(0) @binding(6) var refined_inverse_depth: texture_storage_2d<r32float, write>;

@compute @workgroup_size(8, 8, 1)
fn fuse(@builtin(global_invocation_id) id: vec3<u32>) {
    let row = params.row0 + id.y;
    if id.x >= params.width || row >= params.row_end {
        return;
    }
    let canvas = id.y * params.canvas_width + id.x;
    let d = frame[canvas * 2u].w;
    let sm = frame[canvas * 2u + 1u];
    let kb = scale_shift[canvas];
    let m = stereo_weight(sm.y, sm.x);
    let fused = fuse_fill(m, sm.x, aligned_fill(stats[2], kb.x * d + kb.y));
    let xy = vec2<u32>(id.x, row);
    textureStore(refined_disparity, xy, vec4<f32>(stats[0].x * fused.x, 0.0, 0.0, 1.0));
    textureStore(occlusion, xy, vec4<f32>(1.0 - m, 0.0, 0.0, 1.0));
    textureStore(refined_inverse_depth, xy, vec4<f32>(stats[0].x * fused.y, 0.0, 0.0, 1.0));
}
