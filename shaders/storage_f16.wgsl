// The activation bindings of a convolution family in half precision, each where the host defines
// its name: INPUT_F16 (binding 2), OUTPUT_F16 (binding 3), EXTRA_F16 (binding 4). A vec4 of
// channels is 8 bytes, two `pack2x16float` words (channels 0–1, then 2–3), so a tensor of
// `groups` channel groups per pixel is the row-major `[pixel][channel]` f16 array a
// cooperative-matrix kernel loads (src/gpu/kernels/storage.rs `Halves`). Values are widened to
// f32 on load and rounded to f16 on store; every sum stays in f32. Core WGSL: it needs no
// `Features::SHADER_F16`. The bindings left out stay in shaders/storage_f32.wgsl's or
// storage_u64.wgsl's word size; shaders/storage.wgsl imports this file first.

// The vec4 of the two pack2x16float words `w`.
fn halves_to_vec4(w: vec2<u32>) -> vec4<f32> {
    return vec4<f32>(unpack2x16float(w.x), unpack2x16float(w.y));
}

// The inverse of `halves_to_vec4`, each channel rounded to f16.
fn vec4_to_halves(v: vec4<f32>) -> vec2<u32> {
    return vec2<u32>(pack2x16float(v.xy), pack2x16float(v.zw));
}

#ifdef INPUT_F16
@group(0) @binding(2) var<storage, read> input: array<vec2<u32>>;
// Two channel groups side by side (the pixel-pair view of the same binding, for the paired
// accessor; an entry point uses one view, never both).
@group(0) @binding(2) var<storage, read> input_pairs: array<vec4<u32>>;

// Input vec4 `i`.
fn load_input(i: u32) -> vec4<f32> {
    return halves_to_vec4(input[i]);
}

// The first component of input vec4 `i`.
fn load_input_x(i: u32) -> f32 {
    return unpack2x16float(input[i].x).x;
}

// Input vec4 2j and 2j + 1, in one 16-byte access.
fn load_input_pair(j: u32) -> VecPair {
    let w = input_pairs[j];
    return VecPair(halves_to_vec4(w.xy), halves_to_vec4(w.zw));
}
#endif

#ifdef OUTPUT_F16
@group(0) @binding(3) var<storage, read_write> output: array<vec2<u32>>;
@group(0) @binding(3) var<storage, read_write> output_pairs: array<vec4<u32>>;

// Writes output vec4 `i`.
fn store_output(i: u32, v: vec4<f32>) {
    output[i] = vec4_to_halves(v);
}

// Writes output vec4 2j (`a`) and 2j + 1 (`b`), in one 16-byte access.
fn store_output_pair(j: u32, a: vec4<f32>, b: vec4<f32>) {
    output_pairs[j] = vec4<u32>(vec4_to_halves(a), vec4_to_halves(b));
}
#endif

#ifdef EXTRA_F16
@group(0) @binding(4) var<storage, read> extra: array<vec2<u32>>;

// Extra-tensor vec4 `i`.
fn load_extra(i: u32) -> vec4<f32> {
    return halves_to_vec4(extra[i]);
}
#endif
