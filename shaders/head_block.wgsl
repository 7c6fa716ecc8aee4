// A head's 4×4 block of output pixels from one input group's 6×6 input patch, shared by the
// direct heads (conv3x3.wgsl) and the subgroup DRM head (conv3x3_tiled_head.wgsl): output row i
// takes patch rows i, i + 1, i + 2 through kernel rows 0, 1, 2, in that order. The importing
// file defines `HeadRow` (one output row's accumulators: four pixels), `HeadTap` (one tap's
// weights) and `head_row(acc, p, t0, t1, t2)` (one kernel row applied to patch row p, added to
// an output row), besides `pixel` and SOURCE_TENSOR for shaders/row6.wgsl.
#import row6

// The 9 taps of one input group, tap ky·3 + kx as `t<tap>`.
struct HeadKernel {
    t0: HeadTap,
    t1: HeadTap,
    t2: HeadTap,
    t3: HeadTap,
    t4: HeadTap,
    t5: HeadTap,
    t6: HeadTap,
    t7: HeadTap,
    t8: HeadTap,
}

// The block's four output rows.
struct HeadBlock {
    o0: HeadRow,
    o1: HeadRow,
    o2: HeadRow,
    o3: HeadRow,
}

// One output row plus the kernel applied to patch rows a, b, c (kernel rows 0, 1, 2).
fn head_rows(acc: HeadRow, a: Row6, b: Row6, c: Row6, k: HeadKernel) -> HeadRow {
    return head_row(head_row(head_row(acc, a, k.t0, k.t1, k.t2), b, k.t3, k.t4, k.t5), c, k.t6, k.t7, k.t8);
}

// The block plus input group g's patch from (y, x) convolved with its kernel `k`.
fn head_block(acc: HeadBlock, y: i32, x: i32, g: u32, k: HeadKernel) -> HeadBlock {
    let p0 = row6(y, x, g);
    let p1 = row6(y + 1, x, g);
    let p2 = row6(y + 2, x, g);
    let p3 = row6(y + 3, x, g);
    let p4 = row6(y + 4, x, g);
    let p5 = row6(y + 5, x, g);
    return HeadBlock(
        head_rows(acc.o0, p0, p1, p2, k),
        head_rows(acc.o1, p1, p2, p3, k),
        head_rows(acc.o2, p2, p3, p4, k),
        head_rows(acc.o3, p3, p4, p5, k),
    );
}
