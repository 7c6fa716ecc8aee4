// A 3×3 convolution (stride 1, zero padding 1) as an implicit GEMM on cooperative matrices:
// f16 activations and weights, products summed in f32, bias and LeakyReLU in f32.
//
// Keep in sync with src/gpu/coop.rs (`Conv3x3CoopParams`, the weight packing, the workgroup
// count, the tile-edge substitution), checked by its naga tests.
//
// One workgroup is one subgroup (`LANES` lanes, the adapter's subgroup size: a subgroup-scope
// matrix is spread over one subgroup's lanes) and computes one E×E tile of the output: E
// neighbouring pixels of one row (the GEMM's M) × E output channels (N). K runs over the 9 taps
// × the input channels in blocks of E: for tap (dy, dx) and channels [c0, c0 + E), A is the E
// pixels' channels read from a workgroup copy of the 3 input rows the tile needs (zeros outside
// the image, which is the padding), B the weights `[tap][ci][co]` read straight from storage.
// The accumulator starts at the bias, goes through workgroup memory once at the end, and each
// lane applies LeakyReLU and stores the pixels inside the image.
//
// Layouts (row-major, channel innermost): input `[y][x][ci]` f16, output `[y][x][co]` f32,
// weights `[tap = 3·dy + dx][ci][co]` f16, bias `[co]` f32. `cin` and `cout` are multiples of
// E and at most MAX_CIN (input); every matrix row then starts 16-byte aligned, as
// VK_KHR_cooperative_matrix requires of a load's pointer and stride.
//
// The tile edge E is 8, or 16 where the host defines TILE_16 (src/gpu/coop.rs).

enable f16;
enable wgpu_cooperative_matrix;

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
// LeakyReLU's negative slope (docs/MODEL.md; `model::LEAKY_SLOPE` on the host).
const LEAKY_SLOPE: f32 = 0.1;

// Keep in sync with `Conv3x3CoopParams` in src/gpu/coop.rs.
struct Conv3x3CoopParams {
    width: u32,
    height: u32,
    cin: u32,
    cout: u32,
}

@group(0) @binding(0) var<uniform> params: Conv3x3CoopParams;
@group(0) @binding(1) var<storage, read> weights: array<f16>;
@group(0) @binding(2) var<storage, read> bias: array<f32>;
@group(0) @binding(3) var<storage, read> input: array<f16>;
@group(0) @binding(4) var<storage, read_write> output: array<f32>;

// The 3 input rows × PATCH_PIXELS pixels × cin channels of the tile, `[row][pixel][ci]`.
var<workgroup> input_rows: array<f16, 3u * PATCH_PIXELS * MAX_CIN>;
// The bias rows the accumulator starts from, then the accumulator, `[pixel][co]`.
var<workgroup> tile_out: array<f32, TILE * TILE>;

// Workgroups: (ceil(width / E), height, cout / E).
@compute @workgroup_size(LANES)
fn conv3x3_coop(
    @builtin(workgroup_id) group: vec3<u32>,
    @builtin(local_invocation_index) lane: u32,
) {
    let x0 = group.x * TILE;
    let y = group.y;
    let n0 = group.z * TILE;
    let cin = params.cin;
    let cout = params.cout;

    let rows_len = 3u * PATCH_PIXELS * cin;
    for (var i = lane; i < rows_len; i += LANES) {
        let c = i % cin;
        let pixel = i / cin;
        let iy = i32(y + pixel / PATCH_PIXELS) - 1;
        let ix = i32(x0 + pixel % PATCH_PIXELS) - 1;
        var value = f16(0.0);
        if iy >= 0 && iy < i32(params.height) && ix >= 0 && ix < i32(params.width) {
            value = input[(u32(iy) * params.width + u32(ix)) * cin + c];
        }
        input_rows[i] = value;
    }
    for (var i = lane; i < TILE * TILE; i += LANES) {
        tile_out[i] = bias[n0 + i % TILE];
    }
    workgroupBarrier();

    var acc = coopLoadT<TileC>(&tile_out[0], TILE);
    for (var tap = 0u; tap < 9u; tap++) {
        let row0 = (tap / 3u * PATCH_PIXELS + tap % 3u) * cin;
        for (var c0 = 0u; c0 < cin; c0 += TILE) {
            let a = coopLoadT<TileA>(&input_rows[row0 + c0], cin);
            let b = coopLoadT<TileB>(&weights[(tap * cin + c0) * cout + n0], cout);
            acc = coopMultiplyAdd(a, b, acc);
        }
    }
    workgroupBarrier();
    coopStoreT(acc, &tile_out[0], TILE);
    workgroupBarrier();

    for (var i = lane; i < TILE * TILE; i += LANES) {
        let x = x0 + i / TILE;
        if x < params.width {
            let v = tile_out[i];
            output[(y * params.width + x) * cout + n0 + i % TILE] = select(LEAKY_SLOPE * v, v, v >= 0.0);
        }
    }
}
