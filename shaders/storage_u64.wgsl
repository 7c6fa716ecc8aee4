// The storage bindings 1–4 of a convolution family (weights, input, output, extra) as pairs of
// 64-bit words: the same 16 bytes per vec4 as shaders/storage_f32.wgsl, so buffers, offsets and
// results are unchanged (a bitcast is exact). lavapipe (Mesa 25.0) moves every lane's storage
// access one component at a time behind a bounds check; two 64-bit components cost measurably
// less than four 32-bit ones (docs/PERFORMANCE.md, "64-bit storage words"). Needs
// `Features::SHADER_INT64`.

@group(0) @binding(1) var<storage, read> weights: array<vec2<u64>>;
#ifndef INPUT_F16
@group(0) @binding(2) var<storage, read> input: array<vec2<u64>>;
#endif
#ifndef OUTPUT_F16
@group(0) @binding(3) var<storage, read_write> output: array<vec2<u64>>;
#endif
#ifndef EXTRA_F16
@group(0) @binding(4) var<storage, read> extra: array<vec2<u64>>;
#endif
// The input and output bindings again, as 32-byte pairs of vec4 (four 64-bit words), for the
// paired accessors at the end. An entry point uses one view of a binding, never both: the
// Winograd input transform writes its output in pairs, the output transform reads its input in
// pairs (on lavapipe a 32-byte access per lane costs less per vec4 than two 16-byte ones,
// docs/PERFORMANCE.md "The Winograd transforms' accesses four ξ at a time").
#ifndef INPUT_F16
@group(0) @binding(2) var<storage, read> input_pairs: array<vec4<u64>>;
#endif
#ifndef OUTPUT_F16
@group(0) @binding(3) var<storage, read_write> output_pairs: array<vec4<u64>>;
#endif

// The vec4 whose x, y are the low and high halves of `w.x`, and z, w those of `w.y`.
fn words_to_vec4(w: vec2<u64>) -> vec4<f32> {
    return bitcast<vec4<f32>>(vec4<u32>(
        u32(w.x & 0xFFFFFFFFlu),
        u32(w.x >> 32u),
        u32(w.y & 0xFFFFFFFFlu),
        u32(w.y >> 32u),
    ));
}

// The low half of `w` (a vec4's x, or z).
fn low_f32(w: u64) -> f32 {
    return bitcast<f32>(u32(w & 0xFFFFFFFFlu));
}

// The inverse of `words_to_vec4`.
fn vec4_to_words(v: vec4<f32>) -> vec2<u64> {
    let b = bitcast<vec4<u32>>(v);
    return vec2<u64>(u64(b.x) | (u64(b.y) << 32u), u64(b.z) | (u64(b.w) << 32u));
}

// Weight vec4 `i`.
fn load_weight(i: u32) -> vec4<f32> {
    return words_to_vec4(weights[i]);
}

// The first component of weight vec4 `i` (one 64-bit word read).
fn load_weight_x(i: u32) -> f32 {
    return low_f32(weights[i].x);
}

#ifndef INPUT_F16
// Input vec4 `i`.
fn load_input(i: u32) -> vec4<f32> {
    return words_to_vec4(input[i]);
}

// The first component of input vec4 `i` (one 64-bit word read).
fn load_input_x(i: u32) -> f32 {
    return low_f32(input[i].x);
}

// Input vec4 2j and 2j + 1, in one 32-byte access.
fn load_input_pair(j: u32) -> VecPair {
    let w = input_pairs[j];
    return VecPair(words_to_vec4(w.xy), words_to_vec4(w.zw));
}
#endif

#ifndef EXTRA_F16
// Extra-tensor vec4 `i`.
fn load_extra(i: u32) -> vec4<f32> {
    return words_to_vec4(extra[i]);
}
#endif

#ifndef OUTPUT_F16
// Writes output vec4 `i`.
fn store_output(i: u32, v: vec4<f32>) {
    output[i] = vec4_to_words(v);
}

// Writes output vec4 2j (`a`) and 2j + 1 (`b`), in one 32-byte access.
fn store_output_pair(j: u32, a: vec4<f32>, b: vec4<f32>) {
    let x = vec4_to_words(a);
    let y = vec4_to_words(b);
    output_pairs[j] = vec4<u64>(x.x, x.y, y.x, y.y);
}
#endif
