//! The preview PNG: left | coarse | refined | occlusion side by side, the two disparities in
//! turbo on one shared range with a labelled colour bar, the occlusion in grey.

use super::font::{draw_text, text_width, HEIGHT as FONT_HEIGHT};
use super::output::encode_png;
use super::turbo::turbo;
use crate::frame::is_valid_sample;

/// What the preview shows; all maps are `height×width`, row-major.
#[derive(Clone, Copy, Debug)]
pub struct PreviewInputs<'a> {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Interleaved RGB in `[0, 1]`.
    pub rgb: &'a [f32],
    /// The coarse disparity (invalid pixels are drawn black).
    pub coarse: &'a [f32],
    /// The refined disparity.
    pub refined: &'a [f32],
    /// The occlusion output, "stereo not trusted" `1 − W` (`Refined::occlusion`).
    pub occlusion: &'a [f32],
    /// A line printed under the panels, e.g. that the weights are placeholders.
    pub note: Option<&'a str>,
}

const MARGIN: usize = 12;
const BACKGROUND: [u8; 3] = [28, 28, 30];
const TEXT: [u8; 3] = [235, 235, 235];
const NOTE: [u8; 3] = [255, 190, 60];
/// Panels are scaled to at most this many pixels on a side…
const MAX_PANEL: f64 = 480.0;
/// …and at least this wide, so the labels fit.
const MIN_PANEL_WIDTH: f64 = 160.0;

/// The shared colour range of the two disparities: the 1st to 99th percentile of the valid
/// coarse and the finite refined values, so a few outliers do not wash out the picture.
pub fn disparity_range(coarse: &[f32], refined: &[f32]) -> (f32, f32) {
    let step = ((coarse.len() + refined.len()) / 1_000_000).max(1);
    let mut values: Vec<f32> = coarse
        .iter()
        .step_by(step)
        .copied()
        .filter(|v| is_valid_sample(*v))
        .chain(
            refined
                .iter()
                .step_by(step)
                .copied()
                .filter(|v| v.is_finite()),
        )
        .collect();
    if values.is_empty() {
        return (0.0, 1.0);
    }
    let n = values.len();
    let at = |values: &mut Vec<f32>, q: f64| {
        let k = ((n - 1) as f64 * q).round() as usize;
        *values.select_nth_unstable_by(k, f32::total_cmp).1
    };
    let lo = at(&mut values, 0.01);
    let hi = at(&mut values, 0.99);
    if hi > lo {
        (lo, hi)
    } else {
        (lo - 0.5, lo + 0.5)
    }
}

/// A number short enough for a bar label.
fn label(v: f32) -> String {
    if v.abs() >= 100.0 {
        format!("{v:.0}")
    } else if v.abs() >= 10.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.2}")
    }
}

struct Canvas {
    width: usize,
    pixels: Vec<u8>,
}

impl Canvas {
    fn new(width: usize, height: usize) -> Self {
        let mut pixels = vec![0u8; width * height * 3];
        for px in pixels.chunks_exact_mut(3) {
            px.copy_from_slice(&BACKGROUND);
        }
        Self { width, pixels }
    }

    fn set(&mut self, x: usize, y: usize, color: [u8; 3]) {
        let at = (y * self.width + x) * 3;
        self.pixels[at..at + 3].copy_from_slice(&color);
    }

    fn text(&mut self, at: (usize, usize), text: &str, scale: usize, color: [u8; 3]) {
        draw_text(&mut self.pixels, self.width, at, text, scale, color);
    }
}

/// Where the parts of the preview go, for a `w×h` frame.
struct Layout {
    /// Frame pixels → panel pixels.
    zoom: f64,
    /// Panel width.
    panel_width: usize,
    /// Panel height.
    panel_height: usize,
    /// Font scale.
    font: usize,
    /// First row of the panels.
    top: usize,
    /// First row of the colour bars.
    bar_y: usize,
    /// Height of the colour bars.
    bar_height: usize,
    /// Row of the bar labels.
    labels_y: usize,
    /// Row of the note, if any.
    note_y: usize,
    /// Image width.
    width: usize,
    /// Image height.
    height: usize,
}

impl Layout {
    fn new(w: usize, h: usize, has_note: bool) -> Self {
        let mut zoom = 1.0f64;
        if (w as f64) < MIN_PANEL_WIDTH {
            zoom = MIN_PANEL_WIDTH / w as f64;
        }
        zoom = zoom.min(MAX_PANEL / w as f64).min(MAX_PANEL / h as f64);
        let panel_width = ((w as f64 * zoom).round() as usize).max(1);
        let panel_height = ((h as f64 * zoom).round() as usize).max(1);
        let font = if panel_width >= 240 { 2 } else { 1 };
        let line = FONT_HEIGHT * font;
        let top = MARGIN + line + 4;
        let bar_y = top + panel_height + 6;
        let bar_height = 6 * font;
        let labels_y = bar_y + bar_height + 3;
        let note_y = labels_y + line + 6;
        let height = if has_note {
            note_y + line
        } else {
            labels_y + line
        } + MARGIN;
        Self {
            zoom,
            panel_width,
            panel_height,
            font,
            top,
            bar_y,
            bar_height,
            labels_y,
            note_y,
            width: 4 * panel_width + 5 * MARGIN,
            height,
        }
    }

    /// First column of panel `i`.
    fn panel_x(&self, i: usize) -> usize {
        MARGIN + i * (self.panel_width + MARGIN)
    }
}

fn grey(v: f32) -> [u8; 3] {
    let g = (v.clamp(0.0, 1.0) * 255.0).round() as u8;
    [g, g, g]
}

/// Renders the preview and encodes it as an RGB PNG.
pub fn encode_preview(inputs: &PreviewInputs<'_>) -> Result<Vec<u8>, String> {
    let (w, h) = (inputs.width, inputs.height);
    let n = w * h;
    if w == 0
        || h == 0
        || inputs.rgb.len() != n * 3
        || inputs.coarse.len() != n
        || inputs.refined.len() != n
        || inputs.occlusion.len() != n
    {
        return Err(format!("preview inputs do not match a {w}×{h} frame"));
    }
    let layout = Layout::new(w, h, inputs.note.is_some());
    let mut canvas = Canvas::new(layout.width, layout.height);
    let (lo, hi) = disparity_range(inputs.coarse, inputs.refined);
    draw_panels(&mut canvas, &layout, inputs, lo, hi);
    draw_scales(&mut canvas, &layout, lo, hi);
    if let Some(note) = inputs.note {
        canvas.text((MARGIN, layout.note_y), note, layout.font, NOTE);
    }
    encode_png(
        layout.width,
        layout.height,
        image::ExtendedColorType::Rgb8,
        &canvas.pixels,
    )
}

/// The four panels (left, coarse, refined, occlusion) with their titles; disparities in
/// `lo..hi` map onto the colour scale.
fn draw_panels(canvas: &mut Canvas, layout: &Layout, inputs: &PreviewInputs<'_>, lo: f32, hi: f32) {
    let (w, h) = (inputs.width, inputs.height);
    let scale = 1.0 / (hi - lo);
    let disparity = |v: f32| {
        if v.is_finite() {
            turbo((v - lo) * scale)
        } else {
            [0, 0, 0]
        }
    };
    let k = layout.zoom;
    for y in 0..layout.panel_height {
        let sy = (((y as f64 + 0.5) / k) as usize).min(h - 1);
        for x in 0..layout.panel_width {
            let sx = (((x as f64 + 0.5) / k) as usize).min(w - 1);
            let i = sy * w + sx;
            let rgb = &inputs.rgb[i * 3..i * 3 + 3];
            let left = [0, 1, 2].map(|c| (rgb[c].clamp(0.0, 1.0) * 255.0).round() as u8);
            let coarse = inputs.coarse[i];
            let coarse = if is_valid_sample(coarse) {
                disparity(coarse)
            } else {
                [0, 0, 0]
            };
            let colours = [
                left,
                coarse,
                disparity(inputs.refined[i]),
                grey(inputs.occlusion[i]),
            ];
            for (p, colour) in colours.into_iter().enumerate() {
                canvas.set(layout.panel_x(p) + x, layout.top + y, colour);
            }
        }
    }
    for (p, title) in ["left", "coarse", "refined", "occlusion"]
        .into_iter()
        .enumerate()
    {
        canvas.text((layout.panel_x(p), MARGIN), title, layout.font, TEXT);
    }
}

/// A horizontal bar over columns `x0..x1` coloured by `colour(t)`, `t` from 0 to 1.
fn draw_bar(
    canvas: &mut Canvas,
    layout: &Layout,
    (x0, x1): (usize, usize),
    colour: fn(f32) -> [u8; 3],
) {
    for x in x0..x1 {
        let t = (x - x0) as f32 / (x1 - x0 - 1).max(1) as f32;
        for y in layout.bar_y..layout.bar_y + layout.bar_height {
            canvas.set(x, y, colour(t));
        }
    }
}

/// The disparity bar under the coarse and refined panels, the grey bar under the occlusion
/// panel, and their labels.
fn draw_scales(canvas: &mut Canvas, layout: &Layout, lo: f32, hi: f32) {
    let (fs, labels_y, pw) = (layout.font, layout.labels_y, layout.panel_width);
    let (bar_x0, bar_x1) = (layout.panel_x(1), layout.panel_x(2) + pw);
    draw_bar(canvas, layout, (bar_x0, bar_x1), turbo);
    let (lo_text, hi_text) = (label(lo), label(hi));
    canvas.text((bar_x0, labels_y), &lo_text, fs, TEXT);
    canvas.text(
        (bar_x1 - text_width(&hi_text, fs), labels_y),
        &hi_text,
        fs,
        TEXT,
    );
    let unit = "disparity (px)";
    canvas.text(
        ((bar_x0 + bar_x1 - text_width(unit, fs)) / 2, labels_y),
        unit,
        fs,
        TEXT,
    );

    let (occ_x0, occ_x1) = (layout.panel_x(3), layout.panel_x(3) + pw);
    draw_bar(canvas, layout, (occ_x0, occ_x1), grey);
    canvas.text((occ_x0, labels_y), "0", fs, TEXT);
    canvas.text((occ_x1 - text_width("1", fs), labels_y), "1", fs, TEXT);
    let unit = "probability";
    if text_width(unit, fs) + 2 * text_width("0 ", fs) <= pw {
        canvas.text(
            ((occ_x0 + occ_x1 - text_width(unit, fs)) / 2, labels_y),
            unit,
            fs,
            TEXT,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn range_ignores_invalid_coarse_and_outliers() {
        let mut coarse: Vec<f32> = (1..=1000).map(|i| i as f32 / 10.0).collect();
        coarse[0] = f32::NAN;
        coarse[1] = -5.0;
        let mut refined = coarse.clone();
        refined[2] = 1e9;
        let (lo, hi) = disparity_range(&coarse, &refined);
        assert!(
            (0.9..=1.5).contains(&lo) && (98.0..=99.5).contains(&hi),
            "{lo} {hi}"
        );
        assert_eq!(disparity_range(&[f32::NAN], &[f32::NAN]), (0.0, 1.0));
        let (lo, hi) = disparity_range(&[5.0], &[5.0]);
        assert!(hi > lo);
    }

    #[test]
    fn preview_decodes_as_a_png_with_four_panels() {
        let (w, h) = (20, 10);
        let rgb = vec![0.5; w * h * 3];
        let coarse: Vec<f32> = (0..w * h).map(|i| 1.0 + i as f32).collect();
        let occlusion = vec![0.25; w * h];
        let bytes = encode_preview(&PreviewInputs {
            width: w,
            height: h,
            rgb: &rgb,
            coarse: &coarse,
            refined: &coarse,
            occlusion: &occlusion,
            note: Some("placeholder weights"),
        })
        .unwrap();
        let image = image::load_from_memory(&bytes).unwrap();
        // Tiny frames are scaled up to the minimum panel width.
        assert_eq!(image.width() as usize, 4 * 160 + 5 * MARGIN);
    }
}
