// FMA-throughput microbenchmark: 16 independent vec4 FMA chains per invocation, no memory
// traffic in the loop. src/bench/fma.rs turns its time into the adapter's peak GFLOP/s, the
// denominator of the "fraction of peak" column in docs/PERFORMANCE.md.

// Keep in sync with `FmaParams` in src/bench/fma.rs (checked by src/gpu/kernels/tests.rs).
struct FmaParams {
    iterations: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

@group(0) @binding(0) var<uniform> params: FmaParams;
@group(0) @binding(1) var<storage, read_write> sink: array<vec4<f32>>;

@compute @workgroup_size(64, 1, 1)
fn fma_peak(@builtin(global_invocation_id) id: vec3<u32>) {
    let seed = f32(id.x) * 1e-7;
    let m = vec4<f32>(0.999, 0.998, 0.997, 0.996);
    let c = vec4<f32>(seed);
    var a0 = c + 0.01; var a1 = c + 0.02; var a2 = c + 0.03; var a3 = c + 0.04;
    var a4 = c + 0.05; var a5 = c + 0.06; var a6 = c + 0.07; var a7 = c + 0.08;
    var a8 = c + 0.09; var a9 = c + 0.10; var a10 = c + 0.11; var a11 = c + 0.12;
    var a12 = c + 0.13; var a13 = c + 0.14; var a14 = c + 0.15; var a15 = c + 0.16;
    // 16 vec4 FMAs = 64 scalar FMAs = 128 flops per iteration.
    for (var i = 0u; i < params.iterations; i++) {
        a0 = fma(a0, m, c); a1 = fma(a1, m, c); a2 = fma(a2, m, c); a3 = fma(a3, m, c);
        a4 = fma(a4, m, c); a5 = fma(a5, m, c); a6 = fma(a6, m, c); a7 = fma(a7, m, c);
        a8 = fma(a8, m, c); a9 = fma(a9, m, c); a10 = fma(a10, m, c); a11 = fma(a11, m, c);
        a12 = fma(a12, m, c); a13 = fma(a13, m, c); a14 = fma(a14, m, c); a15 = fma(a15, m, c);
    }
    sink[id.x] = a0 + a1 + a2 + a3 + a4 + a5 + a6 + a7 + a8 + a9 + a10 + a11 + a12 + a13 + a14 + a15;
}
