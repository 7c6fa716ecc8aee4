// The storage bindings 1–4 of a convolution family (weights, input, output, and the extra
// tensor: block 0's position tables or the DRM's skip input) as vec4<f32>, and the accessors the
// family reads and writes them through. shaders/storage_u64.wgsl declares the same bytes as
// 64-bit words; shaders/storage.wgsl imports one or the other, as the host's define says
// (src/gpu/kernels/storage.rs; ARCHITECTURE.md "Kernels").

@group(0) @binding(1) var<storage, read> weights: array<vec4<f32>>;
#ifndef INPUT_F16
@group(0) @binding(2) var<storage, read> input: array<vec4<f32>>;
#endif
#ifndef OUTPUT_F16
@group(0) @binding(3) var<storage, read_write> output: array<vec4<f32>>;
#endif
#ifndef EXTRA_F16
@group(0) @binding(4) var<storage, read> extra: array<vec4<f32>>;
#endif

// Weight vec4 `i`.
fn load_weight(i: u32) -> vec4<f32> {
    return weights[i];
}

// The first component of weight vec4 `i`.
fn load_weight_x(i: u32) -> f32 {
    return weights[i].x;
}

#ifndef INPUT_F16
// Input vec4 `i`.
fn load_input(i: u32) -> vec4<f32> {
    return input[i];
}

// The first component of input vec4 `i`.
fn load_input_x(i: u32) -> f32 {
    return input[i].x;
}

// Input vec4 2j and 2j + 1 (shaders/storage_u64.wgsl reads them as one 32-byte access).
fn load_input_pair(j: u32) -> VecPair {
    return VecPair(input[2u * j], input[2u * j + 1u]);
}
#endif

#ifndef EXTRA_F16
// Extra-tensor vec4 `i`.
fn load_extra(i: u32) -> vec4<f32> {
    return extra[i];
}
#endif

#ifndef OUTPUT_F16
// Writes output vec4 `i`.
fn store_output(i: u32, v: vec4<f32>) {
    output[i] = v;
}

// Writes output vec4 2j (`a`) and 2j + 1 (`b`).
fn store_output_pair(j: u32, a: vec4<f32>, b: vec4<f32>) {
    output[2u * j] = a;
    output[2u * j + 1u] = b;
}
#endif
