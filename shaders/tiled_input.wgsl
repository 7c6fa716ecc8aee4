// What the subgroup convolutions (conv3x3_tiled.wgsl, conv3x3_tiled_head.wgsl,
// deconv4x4_tiled.wgsl) read their layer and input through: the uniform ConvParams (binding 0)
// and `pixel`, on the storage of shaders/storage.wgsl.
#import common
#import storage

@group(0) @binding(0) var<uniform> params: ConvParams;

// Which source an entry point reads its input channels from.
const SOURCE_TENSOR: u32 = 0u;
const SOURCE_OPM_INPUT: u32 = 1u;

// Channel group `g` of input pixel (row, col), zero outside the tensor. The load always
// happens (at a clamped address) so that no lane branches.
fn pixel(source: u32, row: i32, col: i32, g: u32) -> vec4<f32> {
    let inside = row >= i32(params.in_row0) && col >= 0 && row < i32(params.in_height)
        && col < i32(params.in_width);
    let r = select(0u, u32(row) - params.in_row0, inside);
    let c = select(0u, u32(col), inside);
    var v: vec4<f32>;
    if source == SOURCE_TENSOR {
        v = load_input((r * params.in_width + c) * params.cin_groups + g);
    } else if g == 0u {
        // The packed frame: group 0 = r g b d, group 1 = s (M masked out).
        v = load_input((r * params.in_width + c) * 2u);
    } else {
        v = vec4<f32>(load_input_x((r * params.in_width + c) * 2u + 1u), 0.0, 0.0, 0.0);
    }
    return select(vec4<f32>(0.0), v, inside);
}
