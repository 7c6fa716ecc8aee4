// The subgroup probe (src/gpu/subgroups.rs): one workgroup of the subgroup kernels' shape
// (64 invocations, one dimension) writes each invocation's lane id, from which the host reads
// the size the shaders run at, and whether broadcasts from lanes 0–7, with constant lane
// indices as the kernels use them, returned those lanes' ids.
//
// Output: probe[i] = lane id of invocation i; probe[64 + i] = 1 when all eight broadcasts of
// invocation i were right, else 0.

@group(0) @binding(0) var<storage, read_write> probe: array<u32>;

@compute @workgroup_size(64, 1, 1)
fn subgroup_probe(
    @builtin(local_invocation_index) i: u32,
    @builtin(subgroup_invocation_id) lane: u32,
) {
    let got = array<u32, 8>(
        subgroupBroadcast(lane, 0u), subgroupBroadcast(lane, 1u),
        subgroupBroadcast(lane, 2u), subgroupBroadcast(lane, 3u),
        subgroupBroadcast(lane, 4u), subgroupBroadcast(lane, 5u),
        subgroupBroadcast(lane, 6u), subgroupBroadcast(lane, 7u),
    );
    var ok = 1u;
    for (var k = 0u; k < 8u; k++) {
        if got[k] != k {
            ok = 0u;
        }
    }
    probe[i] = lane;
    probe[64u + i] = ok;
}
