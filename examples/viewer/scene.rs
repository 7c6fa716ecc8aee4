//! The built-in animated scene and the CPU frame that every source fills before upload.

/// One frame on the CPU, before upload: the left image as RGBA8, the coarse disparity and the
/// monocular depth, row-major. Sources fill it in place, so its buffers are reused frame to frame.
#[derive(Default)]
pub struct CpuFrame {
    pub rgba: Vec<u8>,
    pub disparity: Vec<f32>,
    pub depth: Vec<f32>,
}

/// The camera the built-in scene is rendered with: a 1280-pixel-wide laparoscope's 1035 px focal
/// length scaled to the frame, and a 4.4 mm baseline.
pub fn focal_px(width: usize) -> f64 {
    1035.0 * width as f64 / 1280.0
}

/// The built-in scene's stereo baseline in millimetres.
pub const BASELINE_MM: f64 = 4.4;

/// Tissue at 80–120 mm with a tool shaft at 45 mm sweeping across it; the stereo input misses a
/// band beside the tool, as a matcher does in the occluded region.
pub fn synthetic_frame(width: usize, height: usize, index: usize, frame: &mut CpuFrame) {
    let phase = index as f32 * 0.08;
    let f = focal_px(width) as f32;
    let baseline = BASELINE_MM as f32;
    frame.rgba.clear();
    frame.disparity.clear();
    frame.depth.clear();
    for y in 0..height {
        for x in 0..width {
            let (u, v) = (x as f32 / width as f32, y as f32 / height as f32);
            let tool_x = 0.35 + 0.2 * phase.sin() + 0.4 * v;
            let on_tool = (u - tool_x).abs() < 0.045;
            let tissue_z = 100.0 + 20.0 * ((u * 5.0 + phase).sin() * (v * 4.0).cos());
            let z = if on_tool { 45.0 } else { tissue_z };
            let shade = 0.6 + 0.4 * ((u * 37.0).sin() * (v * 29.0 + phase).cos());
            let (r, g, b) = if on_tool {
                (0.7, 0.7, 0.75)
            } else {
                (0.85 * shade, 0.35 * shade, 0.3 * shade)
            };
            frame
                .rgba
                .extend([r, g, b, 1.0].map(|c: f32| (c * 255.0) as u8));
            frame.depth.push(z * (1.0 + 0.05 * u));
            let occluded = !on_tool
                && u > tool_x + 0.045
                && u < tool_x + 0.045 + f * baseline / 45.0 / width as f32;
            frame
                .disparity
                .push(if occluded { 0.0 } else { f * baseline / z });
        }
    }
}
