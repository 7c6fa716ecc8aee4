// FMA-throughput microbenchmark: 2 independent vec4 FMA chains per invocation, 8 FMAs deep per
// iteration, no memory traffic in the loop. src/bench/fma.rs turns its time into the adapter's
// peak GFLOP/s, the denominator of the "fraction of peak" column in docs/PERFORMANCE.md.
//
// Why 2 chains: on a CPU adapter every f32 of an invocation is one vector register of the
// subgroup's lanes, so a vec4 chain holds 4 registers. 16 chains (64 registers, more than a
// CPU core has) read a quarter to two fifths under what 2 chains read; 2 chains are 8 registers at
// either vector width, and 8 independent FMAs cover their latency (docs/PERFORMANCE.md, "The FMA
// peak kernel"). A GPU hides the latency across invocations; it has not been re-measured.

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
    var a0 = c + 0.01;
    var a1 = c + 0.02;
    // 16 vec4 FMAs = 64 scalar FMAs = 128 flops per iteration.
    for (var i = 0u; i < params.iterations; i++) {
        a0 = fma(a0, m, c); a1 = fma(a1, m, c);
        a0 = fma(a0, m, c); a1 = fma(a1, m, c);
        a0 = fma(a0, m, c); a1 = fma(a1, m, c);
        a0 = fma(a0, m, c); a1 = fma(a1, m, c);
        a0 = fma(a0, m, c); a1 = fma(a1, m, c);
        a0 = fma(a0, m, c); a1 = fma(a1, m, c);
        a0 = fma(a0, m, c); a1 = fma(a1, m, c);
        a0 = fma(a0, m, c); a1 = fma(a1, m, c);
    }
    sink[id.x] = a0 + a1;
}
