//! The text overlay (examples/viewer/overlay.wgsl): frame times and the view's state in a
//! 3×5 pixel font, composed without allocating.

use std::fmt;

use bytemuck::{Pod, Zeroable};

use crate::objects::{entry, Objects, PipelineDesc, UNIFORM};

/// Characters per line and lines, as the shader reads them.
pub const LINE_CHARS: usize = 16;
pub const LINES: usize = 4;

/// Keep in sync with `OverlayParams` in examples/viewer/overlay.wgsl (tests/viewer_render.rs
/// checks).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct OverlayParams {
    pub scale: u32,
    pub line_count: u32,
    pub _pad: [u32; 2],
    pub lengths: [u32; 4],
    pub glyphs: [u32; LINES * LINE_CHARS],
}

/// One line of overlay text, filled with `write!`; upper-case ASCII, cut at `LINE_CHARS`.
#[derive(Clone, Copy, Default)]
pub struct Line {
    chars: [u8; LINE_CHARS],
    len: usize,
}

impl Line {
    pub fn clear(&mut self) {
        self.len = 0;
    }

    #[cfg(test)]
    pub fn as_str(&self) -> &str {
        std::str::from_utf8(&self.chars[..self.len]).unwrap_or("")
    }
}

impl fmt::Write for Line {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        for c in s.bytes() {
            if self.len < LINE_CHARS {
                self.chars[self.len] = c.to_ascii_uppercase();
                self.len += 1;
            }
        }
        Ok(())
    }
}

/// The 15-bit pattern of a character (row-major from the top, bit 14 = top-left); characters
/// the font lacks are blank.
pub fn glyph(c: u8) -> u32 {
    let rows: [&str; 5] = match c {
        b'0' | b'O' => ["###", "#.#", "#.#", "#.#", "###"],
        b'1' => [".#.", "##.", ".#.", ".#.", "###"],
        b'2' => ["###", "..#", "###", "#..", "###"],
        b'3' => ["###", "..#", "###", "..#", "###"],
        b'4' => ["#.#", "#.#", "###", "..#", "..#"],
        b'5' | b'S' => ["###", "#..", "###", "..#", "###"],
        b'6' => ["###", "#..", "###", "#.#", "###"],
        b'7' => ["###", "..#", "..#", "..#", "..#"],
        b'8' => ["###", "#.#", "###", "#.#", "###"],
        b'9' => ["###", "#.#", "###", "..#", "###"],
        b'.' => ["...", "...", "...", "...", ".#."],
        b':' => ["...", ".#.", "...", ".#.", "..."],
        b'-' => ["...", "...", "###", "...", "..."],
        b'/' => ["..#", "..#", ".#.", "#..", "#.."],
        b'A' => ["###", "#.#", "###", "#.#", "#.#"],
        b'C' => ["###", "#..", "#..", "#..", "###"],
        b'D' => ["##.", "#.#", "#.#", "#.#", "##."],
        b'E' => ["###", "#..", "##.", "#..", "###"],
        b'F' => ["###", "#..", "##.", "#..", "#.."],
        b'G' => ["###", "#..", "#.#", "#.#", "###"],
        b'I' => ["###", ".#.", ".#.", ".#.", "###"],
        b'L' => ["#..", "#..", "#..", "#..", "###"],
        b'M' => ["#.#", "###", "###", "#.#", "#.#"],
        b'N' => ["##.", "#.#", "#.#", "#.#", "#.#"],
        b'P' => ["###", "#.#", "###", "#..", "#.."],
        b'R' => ["##.", "#.#", "##.", "#.#", "#.#"],
        b'T' => ["###", ".#.", ".#.", ".#.", ".#."],
        b'U' => ["#.#", "#.#", "#.#", "#.#", "###"],
        _ => return 0,
    };
    rows.iter()
        .flat_map(|r| r.bytes())
        .fold(0, |bits, b| (bits << 1) | u32::from(b == b'#'))
}

/// The overlay pipeline and its parameters.
pub struct Overlay {
    pipeline: wgpu::RenderPipeline,
    bind_group: wgpu::BindGroup,
    params: wgpu::Buffer,
}

impl Overlay {
    pub fn new(objects: &Objects, target: wgpu::TextureFormat) -> Self {
        let shader = objects.shader("viewer.overlay.shader", include_str!("overlay.wgsl"));
        let layout = objects.bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("viewer.overlay.bind_group_layout"),
            entries: &[entry(0, UNIFORM)],
        });
        let pipeline = objects.render_pipeline(&PipelineDesc {
            label: "viewer.overlay.pipeline",
            shader: &shader,
            bind_group_layout: &layout,
            target,
            blend: Some(wgpu::BlendState::ALPHA_BLENDING),
            depth_test: false,
        });
        let params = objects.uniform(
            "viewer.overlay.params",
            std::mem::size_of::<OverlayParams>(),
        );
        let bind_group =
            objects.uniform_and_textures("viewer.overlay.bind_group", &layout, &params, &[]);
        Self {
            pipeline,
            bind_group,
            params,
        }
    }

    /// Sets the text for the next submission, `scale` window pixels per font pixel.
    pub fn write_text(&self, queue: &wgpu::Queue, lines: &[Line; LINES], scale: u32) {
        let mut params = OverlayParams {
            scale,
            line_count: LINES as u32,
            _pad: [0; 2],
            lengths: [0; 4],
            glyphs: [0; LINES * LINE_CHARS],
        };
        for (l, line) in lines.iter().enumerate() {
            params.lengths[l] = line.len as u32;
            for (c, &byte) in line.chars[..line.len].iter().enumerate() {
                params.glyphs[l * LINE_CHARS + c] = glyph(byte);
            }
        }
        while params.line_count > 0 && params.lengths[params.line_count as usize - 1] == 0 {
            params.line_count -= 1;
        }
        queue.write_buffer(&self.params, 0, bytemuck::bytes_of(&params));
    }

    pub fn draw(&self, pass: &mut wgpu::RenderPass<'_>) {
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &self.bind_group, &[]);
        pass.draw(0..3, 0..1);
    }
}
