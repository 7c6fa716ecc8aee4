// Valid-pixel mean reductions (docs/MODEL.md §2 step 3): μS over valid disparity, μD over valid
// inverse depth. Pass 1 (`partial_sums`) writes one (ΣS, nS, ΣD, nD) per workgroup; pass 2
// (`finish_means`) folds them into stats = (μS, μD, nS, nD).

// Keep in sync with `ReduceParams` in src/gpu/params.rs (checked by tests/shaders.rs).
struct ReduceParams {
    pixel_count: u32,
    depth_is_inverse: u32,
    pixels_per_workgroup: u32,
    partial_count: u32,
}

@group(0) @binding(0) var<uniform> params: ReduceParams;
@group(0) @binding(1) var<storage, read> disparity: array<f32>;
@group(0) @binding(2) var<storage, read> depth: array<f32>;
@group(0) @binding(3) var<storage, read_write> partials: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> stats: vec4<f32>;

const WORKGROUP: u32 = 256u;
var<workgroup> scratch: array<vec4<f32>, WORKGROUP>;

// Finite and positive, tested on the bits so that no fast-math assumption can drop the check.
fn is_valid(v: f32) -> bool {
    let exponent = bitcast<u32>(v) & 0x7f800000u;
    return exponent != 0x7f800000u && v > 0.0;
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

@compute @workgroup_size(256, 1, 1)
fn partial_sums(@builtin(workgroup_id) wg: vec3<u32>, @builtin(local_invocation_index) lane: u32) {
    let start = wg.x * params.pixels_per_workgroup;
    let end = min(start + params.pixels_per_workgroup, params.pixel_count);
    var acc = vec4<f32>(0.0);
    for (var i = start + lane; i < end; i += WORKGROUP) {
        let s = disparity[i];
        if is_valid(s) {
            acc += vec4<f32>(s, 1.0, 0.0, 0.0);
        }
        let raw = depth[i];
        if is_valid(raw) {
            let inv = select(1.0 / raw, raw, params.depth_is_inverse != 0u);
            if is_valid(inv) {
                acc += vec4<f32>(0.0, 0.0, inv, 1.0);
            }
        }
    }
    scratch[lane] = acc;
    tree_reduce(lane);
    if lane == 0u {
        partials[wg.x] = scratch[0];
    }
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
        // An empty map gives NaN here; the host refuses such frames before dispatch.
        stats = vec4<f32>(t.x / t.y, t.z / t.w, t.y, t.w);
    }
}
