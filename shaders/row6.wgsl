// Six neighbouring input pixels of one row: a row of the 6×6 input patch from which the
// 4×4-pixel heads (conv3x3.wgsl, conv3x3_tiled_head.wgsl) compute a block of outputs, or of the
// 3×6 patch of deconv4x4_tiled.wgsl. The
// importing file defines `pixel(source, row, col, g)` (zero outside the tensor) and
// SOURCE_TENSOR.

struct Row6 {
    p0: vec4<f32>,
    p1: vec4<f32>,
    p2: vec4<f32>,
    p3: vec4<f32>,
    p4: vec4<f32>,
    p5: vec4<f32>,
}

// Channel group g of pixels (row, col) … (row, col + 5).
fn row6(row: i32, col: i32, g: u32) -> Row6 {
    return Row6(
        pixel(SOURCE_TENSOR, row, col, g),
        pixel(SOURCE_TENSOR, row, col + 1, g),
        pixel(SOURCE_TENSOR, row, col + 2, g),
        pixel(SOURCE_TENSOR, row, col + 3, g),
        pixel(SOURCE_TENSOR, row, col + 4, g),
        pixel(SOURCE_TENSOR, row, col + 5, g),
    );
}
