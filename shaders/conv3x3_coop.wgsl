// A 3×3 convolution (stride 1, zero padding 1) as an implicit GEMM on cooperative matrices, for
// the OPM blocks of a half-precision plan (`ConvAlgorithm::Cooperative`): f16 activations and
// weights, products summed in f32, bias and LeakyReLU in f32, the output rounded to f16.
//
// Keep in sync with src/gpu/coop.rs (the weight packing, the workgroup count, the tile-edge
// define), checked by its naga tests.
//
// One workgroup is one subgroup (`LANES` lanes, the adapter's subgroup size: a subgroup-scope
// matrix is spread over one subgroup's lanes) and computes E neighbouring pixels of one row (the
// GEMM's M) × every output channel, one E×E tile (E channels, N) after another. K runs over the 9 taps
// × the input channels in blocks of E: for tap (dy, dx) and channels [c0, c0 + E), A is the E
// pixels' channels read from a workgroup copy of the 3 input rows the tile needs (zeros outside
// the image, which is the padding), B the weights `[tap][ci][co]` read straight from storage.
// The accumulator starts at the bias, goes through workgroup memory once at the end, and each
// lane applies LeakyReLU and stores the pixels inside the image.
//
// Layouts. The tensors are the plan's (shaders/storage_f16.wgsl): row-major pixels of `groups`
// channel groups, f16 channels innermost, so `[row][x][c]` with row 0 the buffer's first row
// (canvas row `in_row0` of the input, `out_buf_row0` of the output). The weights sit in the
// packed weights buffer at vec4 `weight_offset`, that is f16 `8 · weight_offset`:
// `[tap = 3·dy + dx][ci][co]`, then each output channel's bias as two f16 whose sum is the f32
// bias to 2⁻²² relative or 3e-8 absolute (a high part and the remainder). `cin` and `cout` (4 × their groups) are
// multiples of E and at most MAX_CIN (input); every matrix row then starts 16-byte aligned, as
// VK_KHR_cooperative_matrix requires of a load's pointer and stride.
//
// The tile edge E is 8, or 16 where the host defines TILE_16 (src/gpu/coop.rs).

enable f16;
enable wgpu_cooperative_matrix;
#import common

#ifdef TILE_16
const TILE: u32 = 16u;
alias TileA = coop_mat16x16<f16, A>;
alias TileB = coop_mat16x16<f16, B>;
alias TileC = coop_mat16x16<f32, C>;
#else
const TILE: u32 = 8u;
alias TileA = coop_mat8x8<f16, A>;
alias TileB = coop_mat8x8<f16, B>;
alias TileC = coop_mat8x8<f32, C>;
#endif

// The workgroup size: the adapter's subgroup size (the host sets it).
override LANES: u32 = 8u;
// The widest input the workgroup copy holds (the engine's widest layer, docs/MODEL.md).
const MAX_CIN: u32 = 128u;
// Pixels of one input row the tile reads: its E and one either side.
const PATCH_PIXELS: u32 = TILE + 2u;

// ConvParams: shaders/common.wgsl.
@group(0) @binding(0) var<uniform> params: ConvParams;
@group(0) @binding(1) var<storage, read> weights: array<f16>;
@group(0) @binding(2) var<storage, read> input: array<f16>;
@group(0) @binding(3) var<storage, read_write> output: array<f16>;

// The 3 input rows × PATCH_PIXELS pixels × cin channels of the tile, `[row][pixel][ci]`.
var<workgroup> input_rows: array<f16, 3u * PATCH_PIXELS * MAX_CIN>;
// The bias rows the accumulator starts from, then the accumulator, `[pixel][co]`.
var<workgroup> tile_out: array<f32, TILE * TILE>;

// Output channel `co`'s bias: the sum of its two f16 parts.
fn bias(co: u32, weights0: u32, cin: u32, cout: u32) -> f32 {
    let at = weights0 + 9u * cin * cout + 2u * co;
    return f32(weights[at]) + f32(weights[at + 1u]);
}

// Workgroups: (ceil(out_width / E), out_rows, 1). Each copies its 3 input rows once and computes
// every E-channel block of its E pixels from that copy.
@compute @workgroup_size(LANES)
fn conv3x3_coop(
    @builtin(workgroup_id) group: vec3<u32>,
    @builtin(local_invocation_index) lane: u32,
) {
    let x0 = group.x * TILE;
    let row = params.out_row0 + group.y;
    let cin = params.cin_groups * 4u;
    let cout = params.cout_groups * 4u;
    let weights0 = params.weight_offset * 8u;

    let rows_len = 3u * PATCH_PIXELS * cin;
    for (var i = lane; i < rows_len; i += LANES) {
        let c = i % cin;
        let pixel = i / cin;
        let iy = i32(row + pixel / PATCH_PIXELS) - 1;
        let ix = i32(x0 + pixel % PATCH_PIXELS) - 1;
        var value = f16(0.0);
        if iy >= 0 && iy < i32(params.in_height) && ix >= 0 && ix < i32(params.in_width) {
            let at = (u32(iy) - params.in_row0) * params.in_width + u32(ix);
            value = input[at * cin + c];
        }
        input_rows[i] = value;
    }
    for (var n0 = 0u; n0 < cout; n0 += TILE) {
        for (var i = lane; i < TILE * TILE; i += LANES) {
            tile_out[i] = bias(n0 + i % TILE, weights0, cin, cout);
        }
        workgroupBarrier();

        var acc = coopLoadT<TileC>(&tile_out[0], TILE);
        for (var tap = 0u; tap < 9u; tap++) {
            let row0 = (tap / 3u * PATCH_PIXELS + tap % 3u) * cin;
            for (var c0 = 0u; c0 < cin; c0 += TILE) {
                let a = coopLoadT<TileA>(&input_rows[row0 + c0], cin);
                let b = coopLoadT<TileB>(&weights[weights0 + (tap * cin + c0) * cout + n0], cout);
                acc = coopMultiplyAdd(a, b, acc);
            }
        }
        workgroupBarrier();
        coopStoreT(acc, &tile_out[0], TILE);
        workgroupBarrier();

        for (var i = lane; i < TILE * TILE; i += LANES) {
            let x = x0 + i / TILE;
            if x < params.out_width {
                var v = tile_out[i];
                if params.leaky != 0u {
                    v = select(LEAKY_SLOPE * v, v, v >= 0.0);
                }
                let at = (row - params.out_buf_row0) * params.out_width + x;
                output[at * cout + n0 + i % TILE] = f16(v);
            }
        }
        // The next block's bias goes where this block's results were read.
        workgroupBarrier();
    }
}
