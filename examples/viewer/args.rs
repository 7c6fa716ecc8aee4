//! The viewer's command line, parsed once, up front: a bad value is an error (exit code 2),
//! never a default.

use std::path::PathBuf;

use dgor_gpu::pointcloud::Reprojection;
use dgor_gpu::Size;

use crate::{camera, scene};

/// The viewer's arguments.
#[derive(clap::Parser, Debug)]
#[command(
    name = "viewer",
    about = "Plays a frame sequence through DGORNet: the refined depth in 3D, or left | coarse | refined | occlusion"
)]
pub struct Args {
    /// Folder of left images, paired with the other folders by file stem.
    #[arg(long, value_name = "DIR", requires_all = ["disp_dir", "depth_dir"])]
    pub left_dir: Option<PathBuf>,
    /// Folder of coarse disparities.
    #[arg(long, value_name = "DIR", requires_all = ["left_dir", "depth_dir"])]
    pub disp_dir: Option<PathBuf>,
    /// Folder of monocular depths.
    #[arg(long, value_name = "DIR", requires_all = ["left_dir", "disp_dir"])]
    pub depth_dir: Option<PathBuf>,
    /// Size of the built-in scene (folders bring their own).
    #[arg(
        long,
        value_name = "WxH",
        default_value = "192x160",
        conflicts_with = "left_dir",
        value_parser = scene_size
    )]
    pub size: Size,
    /// Quit after this many frames [default: run until Esc].
    #[arg(long, value_name = "N", value_parser = at_least_one)]
    pub frames: Option<usize>,
    /// A DGORNet checkpoint (safetensors) instead of the embedded weights.
    #[arg(long, value_name = "FILE")]
    pub weights: Option<PathBuf>,
    /// Start in the 3D view (Tab switches).
    #[arg(long = "3d")]
    pub three_d: bool,
    /// 3D: focal length in pixels [default: the built-in scene's, 1035 px at 1280 columns].
    #[arg(long, value_name = "F", requires = "baseline", conflicts_with = "q_matrix", value_parser = positive)]
    pub focal: Option<f64>,
    /// 3D: stereo baseline, the unit of the surface [default: the built-in scene's 4.4 mm].
    #[arg(long, value_name = "B", requires = "focal", value_parser = positive)]
    pub baseline: Option<f64>,
    /// 3D: principal point column [default: the image centre].
    #[arg(long, value_name = "CX", requires = "focal")]
    pub cx: Option<f64>,
    /// 3D: principal point row [default: the image centre].
    #[arg(long, value_name = "CY", requires = "focal")]
    pub cy: Option<f64>,
    /// 3D: OpenCV's 4×4 Q matrix as 16 numbers, row-major, in a file.
    #[arg(long, value_name = "FILE")]
    pub q_matrix: Option<PathBuf>,
    /// 3D: the camera's turn about the surface at the start and after R, in degrees.
    #[arg(long, value_name = "DEG", default_value_t = camera::START_YAW_DEG, allow_negative_numbers = true)]
    pub yaw: f32,
    /// 3D: the camera's elevation at the start and after R, in degrees (−89 to 89).
    #[arg(long, value_name = "DEG", default_value_t = camera::START_PITCH_DEG, allow_negative_numbers = true,
          value_parser = elevation)]
    pub pitch: f32,
    /// 3D: the camera's distance from the surface at the start and after R, in multiples of
    /// the laparoscope's (C shows the laparoscope's own view).
    #[arg(long, value_name = "X", default_value_t = camera::START_DISTANCE, value_parser = positive_f32)]
    pub distance: f32,
}

/// A frame size given as `WxH` (`dgor_gpu::Size`'s parser), each side at most 16384 and at
/// least 2 (the surface joins neighbouring pixels).
fn scene_size(text: &str) -> Result<Size, String> {
    let size: Size = text.parse().map_err(|e: dgor_gpu::Error| e.to_string())?;
    match (
        size.width.max(size.height) <= 16384,
        size.width.min(size.height) >= 2,
    ) {
        (true, true) => Ok(size),
        (false, _) => Err(format!("{text:?}: each side must be at most 16384")),
        (_, false) => Err(format!("{text:?}: each side must be at least 2")),
    }
}

fn at_least_one(text: &str) -> Result<usize, String> {
    text.parse::<usize>()
        .ok()
        .filter(|&n| n >= 1)
        .ok_or_else(|| format!("{text:?} is not a whole number ≥ 1"))
}

fn positive(text: &str) -> Result<f64, String> {
    text.parse::<f64>()
        .ok()
        .filter(|v| v.is_finite() && *v > 0.0)
        .ok_or_else(|| format!("{text:?} is not a positive number"))
}

fn positive_f32(text: &str) -> Result<f32, String> {
    positive(text).map(|v| v as f32)
}

fn elevation(text: &str) -> Result<f32, String> {
    text.parse::<f32>()
        .ok()
        .filter(|v| (-89.0..=89.0).contains(v))
        .ok_or_else(|| format!("{text:?} is not a number from -89 to 89"))
}

/// The camera model: the user's, or the built-in scene's focal length and baseline.
pub fn reprojection(args: &Args, (w, h): (usize, usize)) -> Result<Reprojection, String> {
    if let Some(path) = &args.q_matrix {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
        return Reprojection::parse_q(&text)
            .ok_or_else(|| format!("{}: expected 16 numbers (a 4×4 Q matrix)", path.display()));
    }
    Ok(Reprojection::Pinhole {
        focal_px: args.focal.unwrap_or_else(|| scene::focal_px(w)),
        baseline: args.baseline.unwrap_or(scene::BASELINE_MM),
        cx: args.cx.unwrap_or((w as f64 - 1.0) / 2.0),
        cy: args.cy.unwrap_or((h as f64 - 1.0) / 2.0),
    })
}
