// The text overlay: up to four lines in a 3×5 pixel font on a translucent box, top left.
// The font lives on the host (examples/viewer/overlay.rs): each character arrives as its
// 15-bit pattern. Keep OverlayParams in sync with `OverlayParams` in examples/viewer/overlay.rs.

struct OverlayParams {
    // Window pixels per font pixel.
    scale: u32,
    line_count: u32,
    _pad0: u32,
    _pad1: u32,
    // Characters on each line.
    lengths: vec4<u32>,
    // Line l's character c at glyphs[l * 4 + c / 4][c % 4]: row-major from the top,
    // bit 14 = top-left.
    glyphs: array<vec4<u32>, 16>,
}

@group(0) @binding(0) var<uniform> overlay: OverlayParams;

@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    // One triangle that covers the window.
    let xy = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4<f32>(xy * 2.0 - 1.0, 0.0, 1.0);
}

const CHARS_PER_LINE: u32 = 16u;
// Font pixels from one line's top to the next's, and from one character's left to the next's.
const LINE_PITCH: i32 = 7;
const CHAR_PITCH: i32 = 4;

@fragment
fn fs_main(@builtin(position) position: vec4<f32>) -> @location(0) vec4<f32> {
    let cell = vec2<i32>(floor(position.xy / f32(max(overlay.scale, 1u)))) - vec2<i32>(2, 2);
    let lines = i32(min(overlay.line_count, 4u));
    let widest = i32(max(max(overlay.lengths.x, overlay.lengths.y), max(overlay.lengths.z, overlay.lengths.w)));
    let in_box = cell.x >= -1 && cell.y >= -1 && cell.x < widest * CHAR_PITCH
        && cell.y < lines * LINE_PITCH - 1;
    if !in_box {
        discard;
    }
    let line = u32(max(cell.y, 0) / LINE_PITCH);
    let row = max(cell.y, 0) % LINE_PITCH;
    let index = u32(max(cell.x, 0) / CHAR_PITCH);
    let column = max(cell.x, 0) % CHAR_PITCH;
    var lit = 0u;
    if cell.x >= 0 && cell.y >= 0 && row < 5 && column < 3 && index < overlay.lengths[line] {
        let slot = line * CHARS_PER_LINE + index;
        let glyph = overlay.glyphs[slot / 4u][slot % 4u];
        lit = (glyph >> (14u - u32(row * 3 + column))) & 1u;
    }
    if lit == 1u {
        return vec4<f32>(1.0, 1.0, 1.0, 1.0);
    }
    return vec4<f32>(0.0, 0.0, 0.0, 0.6);
}
