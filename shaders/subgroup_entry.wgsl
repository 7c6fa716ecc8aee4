// The builtins of a subgroup kernel's entry point: 64 invocations in a 1-D workgroup (subgroup
// builtins need one): the workgroup's id, the invocation's index in it and its subgroup lane.
struct SubgroupInvocation {
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(local_invocation_index) local: u32,
    @builtin(subgroup_invocation_id) lane: u32,
}
