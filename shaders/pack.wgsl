// Image normalisation, scale normalisation and replicate padding into the packed frame.
//
// Each canvas pixel gets two vec4: [r g b d] and [s M 0 0] (M is written later by the OPM head).
// Padded pixels copy the nearest frame pixel to their left/top (docs/MODEL.md §2 step 4).

// Keep in sync with `PackParams` in src/gpu/params.rs (checked by tests/shaders.rs).
struct PackParams {
    width: u32,
    height: u32,
    canvas_width: u32,
    canvas_height: u32,
    depth_is_inverse: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
    mean: vec4<f32>,
    std_dev: vec4<f32>,
}

@group(0) @binding(0) var<uniform> params: PackParams;
@group(0) @binding(1) var<storage, read> stats: vec4<f32>;
@group(0) @binding(2) var<storage, read> rgb: array<f32>;
@group(0) @binding(3) var<storage, read> disparity: array<f32>;
@group(0) @binding(4) var<storage, read> depth: array<f32>;
@group(0) @binding(5) var<storage, read_write> frame: array<vec4<f32>>;

fn is_valid(v: f32) -> bool {
    let exponent = bitcast<u32>(v) & 0x7f800000u;
    return exponent != 0x7f800000u && v > 0.0;
}

@compute @workgroup_size(8, 8, 1)
fn pack_frame(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= params.canvas_width || id.y >= params.canvas_height {
        return;
    }
    let src = min(id.y, params.height - 1u) * params.width + min(id.x, params.width - 1u);
    let color = vec4<f32>(rgb[src * 3u], rgb[src * 3u + 1u], rgb[src * 3u + 2u], 0.0);
    let x = (color - params.mean) / params.std_dev;

    let raw_s = disparity[src];
    let s = select(0.0, raw_s / stats.x, is_valid(raw_s));

    let raw_d = depth[src];
    var d = 0.0;
    if is_valid(raw_d) {
        let inv = select(1.0 / raw_d, raw_d, params.depth_is_inverse != 0u);
        d = select(0.0, inv / stats.y, is_valid(inv));
    }

    let dst = (id.y * params.canvas_width + id.x) * 2u;
    frame[dst] = vec4<f32>(x.xyz, d);
    frame[dst + 1u] = vec4<f32>(s, 0.0, 0.0, 0.0);
}
