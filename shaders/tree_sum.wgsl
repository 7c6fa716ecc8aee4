// Workgroup sums of two vec4 per invocation, shared by the reductions over a frame (reduce.wgsl,
// fill_fit.wgsl): each of WORKGROUP invocations puts its values in `scratch` and `scratch_hi`,
// then `tree_reduce` leaves their sums in element 0 (`reduce_pair` does both).

const WORKGROUP: u32 = 256u;
var<workgroup> scratch: array<vec4<f32>, WORKGROUP>;
var<workgroup> scratch_hi: array<vec4<f32>, WORKGROUP>;

// Sums `scratch` and `scratch_hi` over the workgroup into their element 0 (the means use
// only `scratch`; the fits' six moments need both).
fn tree_reduce(lane: u32) {
    for (var stride = WORKGROUP / 2u; stride > 0u; stride /= 2u) {
        workgroupBarrier();
        if lane < stride {
            scratch[lane] += scratch[lane + stride];
            scratch_hi[lane] += scratch_hi[lane + stride];
        }
    }
    workgroupBarrier();
}

// Puts this invocation's `lo` and `hi` in and sums them over the workgroup into element 0.
fn reduce_pair(lane: u32, lo: vec4<f32>, hi: vec4<f32>) {
    scratch[lane] = lo;
    scratch_hi[lane] = hi;
    tree_reduce(lane);
}
