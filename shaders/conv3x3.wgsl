// 3×3 convolution (stride 1 or 2, zero padding 1) with folded-BatchNorm bias and optional LeakyReLU.
//
// Tensors are row-major pixels of `groups` vec4 channel groups: element (row, col, g) sits at
// (row * width + col) * groups + g. A buffer may hold only a band of rows: its row 0 is canvas
// row `in_row0`. Each invocation computes 4 adjacent output pixels × 4 output channels.
//
// Entry points:
//   conv3x3            generic layer: `input` → `output`
//   conv3x3_opm_input  OPM block 0: reads the packed frame [r g b d | s M 0 0] and the position
//                      tables where they lie, so the 13-channel concatenation is never copied
//   conv3x3_mask_head  OPM head: σ(logit) written into lane 1 of the frame's second vec4 (M);
//                      4×4 pixels of its one output channel per invocation
//   conv3x3_narrow     a stride-1 layer with one output channel group (the DRM head): 4×4
//                      pixels × 4 channels per invocation
// The two heads are one entry point: conv3x3_mask_head in the module the host assembles with
// MASK_HEAD, conv3x3_narrow in the one without (with the first two).
#import common
#import head_block

// ConvParams: shaders/common.wgsl; HeadKernel, HeadBlock and `head_block`:
// shaders/head_block.wgsl (Row6 and `row6`: shaders/row6.wgsl).

@group(0) @binding(0) var<uniform> params: ConvParams;
@group(0) @binding(1) var<storage, read> weights: array<vec4<f32>>;
#ifdef INPUT_F16
// The input in half precision (the OPM head of an f16 plan): two pack2x16float words per vec4,
// as shaders/storage_f16.wgsl writes them.
@group(0) @binding(2) var<storage, read> input: array<vec2<u32>>;

// Input vec4 `i`.
fn load_input(i: u32) -> vec4<f32> {
    let w = input[i];
    return vec4<f32>(unpack2x16float(w.x), unpack2x16float(w.y));
}
#else
@group(0) @binding(2) var<storage, read> input: array<vec4<f32>>;

// Input vec4 `i`.
fn load_input(i: u32) -> vec4<f32> {
    return input[i];
}
#endif
@group(0) @binding(3) var<storage, read_write> output: array<vec4<f32>>;
// Only conv3x3_opm_input reads this: per-row then per-column sine tables (position.wgsl).
@group(0) @binding(4) var<storage, read> position: array<f32>;

// Which source the current entry point reads its input channels from.
const SOURCE_TENSOR: u32 = 0u;
const SOURCE_OPM_INPUT: u32 = 1u;

fn position_value(row: u32, col: u32, channel: u32) -> f32 {
    let n = params.pos_per_axis;
    if channel < n {
        return position[row * n + channel];
    }
    return position[params.pos_cols_offset + col * n + (channel - n)];
}

// Channel group `g` of input pixel (row, col), or zero outside the tensor (zero padding).
fn pixel(source: u32, row: i32, col: i32, g: u32) -> vec4<f32> {
    if row < 0 || col < 0 || u32(row) >= params.in_height || u32(col) >= params.in_width {
        return vec4<f32>(0.0);
    }
    let r = u32(row);
    let c = u32(col);
    let at = (r - params.in_row0) * params.in_width + c;
    if source == SOURCE_TENSOR {
        return load_input(at * params.cin_groups + g);
    }
    // Virtual OPM input: group 0 = r g b d, group 1 = s (M masked out), groups 2.. = position.
    if g == 0u {
        return load_input(at * 2u);
    }
    if g == 1u {
        return vec4<f32>(load_input(at * 2u + 1u).x, 0.0, 0.0, 0.0);
    }
    let base = (g - 2u) * 4u;
    return vec4<f32>(
        position_value(r, c, base),
        position_value(r, c, base + 1u),
        position_value(r, c, base + 2u),
        position_value(r, c, base + 3u),
    );
}

struct Block {
    p0: vec4<f32>,
    p1: vec4<f32>,
    p2: vec4<f32>,
    p3: vec4<f32>,
}

fn mac(acc: vec4<f32>, x: vec4<f32>, w0: vec4<f32>, w1: vec4<f32>, w2: vec4<f32>, w3: vec4<f32>) -> vec4<f32> {
    return acc + w0 * x.x + w1 * x.y + w2 * x.z + w3 * x.w;
}

// Pre-activation outputs of output channel group `og` at output pixels (row, col0 .. col0+3).
fn accumulate(source: u32, row: u32, col0: u32, og: u32) -> Block {
    let bias = weights[params.bias_offset + og];
    var b = Block(bias, bias, bias, bias);
    let s = i32(params.stride);
    for (var ky = 0u; ky < 3u; ky++) {
        let iy = i32(row) * s - 1 + i32(ky);
        for (var kx = 0u; kx < 3u; kx++) {
            let ix = i32(col0) * s - 1 + i32(kx);
            for (var g = 0u; g < params.cin_groups; g++) {
                let w = params.weight_offset + (((og * 9u + ky * 3u + kx) * params.cin_groups + g) * 4u);
                let w0 = weights[w];
                let w1 = weights[w + 1u];
                let w2 = weights[w + 2u];
                let w3 = weights[w + 3u];
                b.p0 = mac(b.p0, pixel(source, iy, ix, g), w0, w1, w2, w3);
                b.p1 = mac(b.p1, pixel(source, iy, ix + s, g), w0, w1, w2, w3);
                b.p2 = mac(b.p2, pixel(source, iy, ix + 2 * s, g), w0, w1, w2, w3);
                b.p3 = mac(b.p3, pixel(source, iy, ix + 3 * s, g), w0, w1, w2, w3);
            }
        }
    }
    return b;
}

fn store(row: u32, col: u32, og: u32, v: vec4<f32>) {
    if col < params.out_width {
        let at = (row - params.out_buf_row0) * params.out_width + col;
        output[at * params.cout_groups + og] = activate(v, params.leaky);
    }
}

fn run(source: u32, id: vec3<u32>) {
    let col0 = id.x * 4u;
    let og = id.z;
    if id.y >= params.out_rows || col0 >= params.out_width || og >= params.cout_groups {
        return;
    }
    let row = params.out_row0 + id.y;
    let b = accumulate(source, row, col0, og);
    store(row, col0, og, b.p0);
    store(row, col0 + 1u, og, b.p1);
    store(row, col0 + 2u, og, b.p2);
    store(row, col0 + 3u, og, b.p3);
}

@compute @workgroup_size(8, 8, 1)
fn conv3x3(@builtin(global_invocation_id) id: vec3<u32>) {
    run(SOURCE_TENSOR, id);
}

@compute @workgroup_size(8, 8, 1)
fn conv3x3_opm_input(@builtin(global_invocation_id) id: vec3<u32>) {
    run(SOURCE_OPM_INPUT, id);
}

#ifdef MASK_HEAD
fn store_mask(row: u32, col: u32, logit: f32) {
    if col < params.out_width {
        let slot = ((row - params.out_buf_row0) * params.out_width + col) * 2u + 1u;
        // Lane M alone: pack.wgsl and resample.wgsl write the vec4 as [s 0 0 0], so this one
        // component store replaces a vec4 load and store (on lavapipe each component of a lane's
        // access is its own bounds-checked move).
        output[slot].y = 1.0 / (1.0 + exp(-logit));
    }
}

// Output channel 0's weights of tap `tap` (ky·3 + kx) and input group g: component k of the
// direct layout's k-th vec4 (`mac`'s w0 … w3 hold output channels 0–3 of input channel 4g + k).
fn head_taps(tap: u32, g: u32) -> vec4<f32> {
    let w = params.weight_offset + (tap * params.cin_groups + g) * 4u;
    return vec4<f32>(weights[w].x, weights[w + 1u].x, weights[w + 2u].x, weights[w + 3u].x);
}

// Adds one kernel row (taps w0, w1, w2) applied to patch row p to the 4 outputs of an output row.
fn head_row(acc: vec4<f32>, p: Row6, w0: vec4<f32>, w1: vec4<f32>, w2: vec4<f32>) -> vec4<f32> {
    return acc + vec4<f32>(
        dot(p.p0, w0) + dot(p.p1, w1) + dot(p.p2, w2),
        dot(p.p1, w0) + dot(p.p2, w1) + dot(p.p3, w2),
        dot(p.p2, w0) + dot(p.p3, w1) + dot(p.p4, w2),
        dot(p.p3, w0) + dot(p.p4, w1) + dot(p.p5, w2),
    );
}

alias HeadTap = vec4<f32>;
alias HeadRow = vec4<f32>;

fn head_bias() -> vec4<f32> {
    return vec4<f32>(weights[params.bias_offset].x);
}

fn store_head_row(row: u32, col0: u32, logits: vec4<f32>) {
    store_mask(row, col0, logits.x);
    store_mask(row, col0 + 1u, logits.y);
    store_mask(row, col0 + 2u, logits.z);
    store_mask(row, col0 + 3u, logits.w);
}
#else
// The weights of one tap for output group 0 (direct layout: input channel 4g + k → vec4 k).
struct TapW {
    w0: vec4<f32>,
    w1: vec4<f32>,
    w2: vec4<f32>,
    w3: vec4<f32>,
}

// Four output pixels of one row, one channel group each.
struct Quad {
    c0: vec4<f32>,
    c1: vec4<f32>,
    c2: vec4<f32>,
    c3: vec4<f32>,
}

fn head_taps(tap: u32, g: u32) -> TapW {
    let w = params.weight_offset + (tap * params.cin_groups + g) * 4u;
    return TapW(weights[w], weights[w + 1u], weights[w + 2u], weights[w + 3u]);
}

// One tap's contribution: `mac` from zero.
fn tap_mac(x: vec4<f32>, k: TapW) -> vec4<f32> {
    return mac(vec4<f32>(0.0), x, k.w0, k.w1, k.w2, k.w3);
}

// Adds one kernel row (taps k0, k1, k2) applied to patch row p to an output row's 4 pixels.
fn head_row(acc: Quad, p: Row6, k0: TapW, k1: TapW, k2: TapW) -> Quad {
    return Quad(
        acc.c0 + tap_mac(p.p0, k0) + tap_mac(p.p1, k1) + tap_mac(p.p2, k2),
        acc.c1 + tap_mac(p.p1, k0) + tap_mac(p.p2, k1) + tap_mac(p.p3, k2),
        acc.c2 + tap_mac(p.p2, k0) + tap_mac(p.p3, k1) + tap_mac(p.p4, k2),
        acc.c3 + tap_mac(p.p3, k0) + tap_mac(p.p4, k1) + tap_mac(p.p5, k2),
    );
}

alias HeadTap = TapW;
alias HeadRow = Quad;

fn head_bias() -> Quad {
    let bias = weights[params.bias_offset];
    return Quad(bias, bias, bias, bias);
}

fn store_head_row(row: u32, col0: u32, q: Quad) {
    store(row, col0, 0u, q.c0);
    store(row, col0 + 1u, 0u, q.c1);
    store(row, col0 + 2u, 0u, q.c2);
    store(row, col0 + 3u, 0u, q.c3);
}
#endif

// Input group g's 9 taps.
fn head_kernel(g: u32) -> HeadKernel {
    return HeadKernel(
        head_taps(0u, g),
        head_taps(1u, g),
        head_taps(2u, g),
        head_taps(3u, g),
        head_taps(4u, g),
        head_taps(5u, g),
        head_taps(6u, g),
        head_taps(7u, g),
        head_taps(8u, g),
    );
}

// A head: an invocation computes a 4×4 block of pixels of one output channel group from its 6×6
// input patch, so each loaded pixel serves up to 9 taps (the generic kernel loads a pixel per
// tap and output pixel: for the OPM head 72 loads per pixel for 16 input channels, against 9
// weight and 9 pixel loads here). Rows of the block past `out_rows` are computed and not
// stored. With MASK_HEAD, the OPM head (one output channel, σ(logit) into the frame's M), else
// a stride-1 layer of one output channel group (the DRM head, 2 channels).
@compute @workgroup_size(8, 8, 1)
#ifdef MASK_HEAD
fn conv3x3_mask_head(@builtin(global_invocation_id) id: vec3<u32>) {
#else
fn conv3x3_narrow(@builtin(global_invocation_id) id: vec3<u32>) {
#endif
    let col0 = id.x * 4u;
    let block_row = id.y * 4u;
    if block_row >= params.out_rows || col0 >= params.out_width || id.z != 0u {
        return;
    }
    let row = params.out_row0 + block_row;
    let bias = head_bias();
    var o = HeadBlock(bias, bias, bias, bias);
    let iy = i32(row) - 1;
    let ix = i32(col0) - 1;
    for (var g = 0u; g < params.cin_groups; g++) {
        o = head_block(o, iy, ix, g, head_kernel(g));
    }
    store_head_row(row, col0, o.o0);
    if block_row + 1u < params.out_rows {
        store_head_row(row + 1u, col0, o.o1);
    }
    if block_row + 2u < params.out_rows {
        store_head_row(row + 2u, col0, o.o2);
    }
    if block_row + 3u < params.out_rows {
        store_head_row(row + 3u, col0, o.o3);
    }
}
