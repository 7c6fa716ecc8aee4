// The sine position tables (docs/MODEL.md §2 step 5): the map is separable, so only its row
// values [Hp][N] and column values [Wp][N] are stored; conv3x3_opm_input combines them.
#import common

// Keep in sync with `PositionParams` in src/gpu/kernels/ (checked by the kernel tests).
struct PositionParams {
    canvas_height: u32,
    canvas_width: u32,
    per_axis: u32,
    _pad: u32,
}

@group(0) @binding(0) var<uniform> params: PositionParams;
@group(0) @binding(1) var<storage, read_write> table: array<f32>;

const TAU: f32 = 6.283185307179586;

@compute @workgroup_size(64, 1, 1)
fn position_tables(@builtin(global_invocation_id) id: vec3<u32>) {
    let n = params.per_axis;
    let lines = params.canvas_height + params.canvas_width;
    if id.x >= lines * n {
        return;
    }
    let line = id.x / n;
    let channel = id.x % n;
    let k = channel / 2u;
    var phase: f32;
    if line < params.canvas_height {
        phase = f32(line + 1u) / f32(params.canvas_height) * TAU;
    } else {
        phase = f32(line - params.canvas_height + 1u) / f32(params.canvas_width) * TAU;
    }
    let arg = phase / pow(10000.0, f32(2u * k) / f32(n));
    table[id.x] = select(cos(arg), sin(arg), channel % 2u == 0u);
}
