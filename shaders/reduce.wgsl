// Valid-pixel mean reductions (docs/MODEL.md §2 step 3): μS over valid disparity, μD over valid
// inverse depth. Pass 1 writes one (ΣS, nS, ΣD, nD) per workgroup; pass 2 (`finish_means`) folds
// them into stats = (μS, μD, nS, nD). Pass 1 reads the maps from f32 storage buffers
// (`partial_sums_buffers`) or from R32Float textures (`partial_sums_textures`).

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
@group(0) @binding(2) var<storage, read_write> stats: vec4<f32>;
@group(0) @binding(3) var<storage, read> disparity_buffer: array<f32>;
@group(0) @binding(4) var<storage, read> depth_buffer: array<f32>;
@group(0) @binding(5) var disparity_texture: texture_2d<f32>;
@group(0) @binding(6) var depth_texture: texture_2d<f32>;

const WORKGROUP: u32 = 256u;
var<workgroup> scratch: array<vec4<f32>, WORKGROUP>;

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

fn tree_reduce(lane: u32) {
    for (var stride = WORKGROUP / 2u; stride > 0u; stride /= 2u) {
        workgroupBarrier();
        if lane < stride {
            scratch[lane] += scratch[lane + stride];
        }
    }
    workgroupBarrier();
}

fn write_partial(group: u32, lane: u32, acc: vec4<f32>) {
    scratch[lane] = acc;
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
    tree_reduce(lane);
    if lane == 0u {
        let t = scratch[0];
        // An empty map gives NaN here; the CPU path refuses such frames before dispatch.
        stats = vec4<f32>(t.x / t.y, t.z / t.w, t.y, t.w);
    }
}
