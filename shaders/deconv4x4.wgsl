// Transposed 3×3-family convolution k4 s2 p1 (the hourglass up-sampling) with folded BatchNorm,
// an optional skip-add and an optional LeakyReLU: out = act(deconv(input) + bias [+ skip]).
//
// Output (y, x) receives input (iy, ix) through tap (ky, kx) when y = 2·iy − 1 + ky and
// x = 2·ix − 1 + kx, so each output pixel has exactly 2×2 contributing taps per channel.
// Tensors use the layout of conv3x3.wgsl: a dispatch computes output rows out_row0 ..
// out_row0 + out_rows; its input binding starts at row in_row0, its output and skip bindings
// at row out_buf_row0 (row windows of large tensors, ARCHITECTURE.md "Bands"). One invocation
// computes one output pixel × 4 output channels.
#import common

// ConvParams: shaders/common.wgsl.

@group(0) @binding(0) var<uniform> params: ConvParams;
@group(0) @binding(1) var<storage, read> weights: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> input: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> output: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> skip: array<vec4<f32>>;

// The two (input index, tap) pairs that reach output coordinate `o`; tap < 0 marks none.
fn taps(o: u32, n_in: u32) -> vec4<i32> {
    let a = i32((o + 1u) / 2u);
    let ka = i32(o) + 1 - 2 * a;
    let b = a - 1;
    let kb = ka + 2;
    return vec4<i32>(
        a,
        select(-1, ka, a < i32(n_in)),
        b,
        select(-1, kb, b >= 0),
    );
}

@compute @workgroup_size(8, 8, 1)
fn deconv4x4(@builtin(global_invocation_id) id: vec3<u32>) {
    let x = id.x;
    let y = params.out_row0 + id.y;
    let og = id.z;
    if x >= params.out_width || id.y >= params.out_rows || og >= params.cout_groups {
        return;
    }
    var acc = weights[params.bias_offset + og];
    let ty = taps(y, params.in_height);
    let tx = taps(x, params.in_width);
    for (var a = 0u; a < 2u; a++) {
        let iy = ty[a * 2u];
        let ky = ty[a * 2u + 1u];
        if ky < 0 {
            continue;
        }
        for (var b = 0u; b < 2u; b++) {
            let ix = tx[b * 2u];
            let kx = tx[b * 2u + 1u];
            if kx < 0 {
                continue;
            }
            let pixel = (u32(iy) - params.in_row0) * params.in_width + u32(ix);
            for (var g = 0u; g < params.cin_groups; g++) {
                let v = input[pixel * params.cin_groups + g];
                let w = params.weight_offset
                    + (((og * 16u + u32(ky) * 4u + u32(kx)) * params.cin_groups + g) * 4u);
                acc += weights[w] * v.x + weights[w + 1u] * v.y + weights[w + 2u] * v.z
                    + weights[w + 3u] * v.w;
            }
        }
    }
    let out_index = ((y - params.out_buf_row0) * params.out_width + x) * params.cout_groups + og;
    if params.skip != 0u {
        acc += skip[out_index];
    }
    output[out_index] = activate(acc, params.leaky);
}
