//! What every command shares: failures and their exit codes, loading the weights, opening the
//! device, reading one frame from disk.

use std::fmt::Display;
use std::path::Path;

use dgor_gpu::default_weights::default_weights;
use dgor_gpu::gpu::{create_device, AdapterSelection, GpuContext};
use dgor_gpu::io::map::InvalidCounts;
use dgor_gpu::io::{read_left, read_map, Limits, MapOptions};
use dgor_gpu::preprocess::inverse_depth;
use dgor_gpu::{DepthKind, Error, Frame, Weights};

/// The hint that ends every "no adapter" message.
const INSTALL_HINT: &str = "list adapters with `dgor-gpu devices`; without a GPU driver, install \
     the CPU one: `apt-get install mesa-vulkan-drivers libvulkan1`";

/// Exit code of usage and input errors (clap uses it for bad arguments too).
pub const EXIT_INPUT: u8 = 2;
/// Exit code of device errors: no adapter, a device limit or missing feature, a GPU failure.
pub const EXIT_DEVICE: u8 = 1;

/// Why the command failed, and with which exit code.
pub struct Failure {
    pub code: u8,
    pub message: String,
}

/// A usage or input error: exit code 2.
pub fn input(message: impl Display) -> Failure {
    Failure {
        code: EXIT_INPUT,
        message: message.to_string(),
    }
}

/// True for the errors that come from the device rather than from the user's input.
fn is_device_error(error: &Error) -> bool {
    matches!(
        error,
        Error::NoAdapter(_) | Error::DeviceLimit(_) | Error::Gpu { .. }
    )
}

impl From<Error> for Failure {
    fn from(error: Error) -> Self {
        let code = if is_device_error(&error) {
            EXIT_DEVICE
        } else {
            EXIT_INPUT
        };
        let message = match error {
            Error::NoAdapter(_) => format!("{error}; {INSTALL_HINT}"),
            other => other.to_string(),
        };
        Failure { code, message }
    }
}

/// Prefixes a library error with the file it concerns, unless it names one already or comes
/// from the device.
pub fn about(path: &Path) -> impl FnOnce(Error) -> Failure + '_ {
    move |error| match error {
        Error::Io { .. } | Error::Format { .. } => error.into(),
        device if is_device_error(&device) => device.into(),
        other => input(format!("{}: {other}", path.display())),
    }
}

/// The checkpoint to run, with its warnings and the placeholder notice printed.
pub fn load_weights(path: Option<&Path>) -> Result<(Weights, String), Failure> {
    let (weights, source) = match path {
        Some(p) => (
            Weights::from_file(p).map_err(about(p))?,
            p.display().to_string(),
        ),
        None => (
            default_weights().map_err(|e| input(format!("embedded weights: {e}")))?,
            "embedded weights".to_string(),
        ),
    };
    for warning in weights.warnings() {
        eprintln!("warning: {source}: {warning}");
    }
    if weights.is_placeholder() {
        eprintln!(
            "note: {source} are untrained PLACEHOLDER weights: the outputs exercise the pipeline \
             but are not meaningful refinements (see weights/README.md)"
        );
    }
    Ok((weights, source))
}

pub fn open_device(adapter: Option<&str>) -> Result<GpuContext, Failure> {
    let selection = adapter.map(AdapterSelection::parse).unwrap_or_default();
    let context = create_device(&selection)?;
    eprintln!(
        "adapter: {} ({:?}, {:?}, {})",
        context.info.name, context.info.backend, context.info.device_type, context.info.driver
    );
    Ok(context)
}

/// `--png-scale` must be a positive number when given.
pub fn check_png_scale(scale: Option<f32>) -> Result<(), Failure> {
    match scale {
        Some(s) if !(s.is_finite() && s > 0.0) => {
            Err(input(format!("--png-scale {s}: must be a positive number")))
        }
        _ => Ok(()),
    }
}

/// One frame read from disk and checked.
pub struct LoadedFrame {
    pub width: usize,
    pub height: usize,
    pub rgb: Vec<f32>,
    pub disparity: Vec<f32>,
    pub depth: Vec<f32>,
    pub depth_kind: DepthKind,
    /// Warnings about invalid pixels, one per map that has some.
    pub warnings: Vec<String>,
}

impl LoadedFrame {
    pub fn frame(&self) -> Frame<'_> {
        Frame {
            width: self.width,
            height: self.height,
            rgb: &self.rgb,
            disparity: &self.disparity,
            depth: &self.depth,
            depth_kind: self.depth_kind,
        }
    }
}

/// Reads LEFT, DISP and DEPTH, checks that their sizes agree and that each map has a valid
/// pixel, and notes how many pixels are invalid.
pub fn load_frame(
    left: &Path,
    disp: &Path,
    depth: &Path,
    png_scale: Option<f32>,
    kind: DepthKind,
) -> Result<LoadedFrame, Failure> {
    let limits = Limits::default();
    let image = read_left(left, &limits)?;
    let disparity = read_map(disp, &MapOptions { png_scale, limits })?;
    // The depth's scale does not matter (the network normalises it), so PNG depth needs none.
    let depth_map = read_map(
        depth,
        &MapOptions {
            png_scale: Some(png_scale.unwrap_or(1.0)),
            limits,
        },
    )?;
    for (path, w, h) in [
        (disp, disparity.width, disparity.height),
        (depth, depth_map.width, depth_map.height),
    ] {
        if (w, h) != (image.width, image.height) {
            return Err(input(format!(
                "{}: size mismatch: it is {w}×{h} but the left image {} is {}×{}",
                path.display(),
                left.display(),
                image.width,
                image.height
            )));
        }
    }
    let mut warnings = Vec::new();
    for (path, values, what) in [
        (disp, &disparity.values, "disparity"),
        (depth, &depth_map.values, "depth"),
    ] {
        let counts = InvalidCounts::of(values);
        let usable = if what == "depth" {
            values
                .iter()
                .filter(|v| inverse_depth(**v, kind).is_some())
                .count()
        } else {
            counts.total - counts.invalid()
        };
        if usable == 0 {
            return Err(input(format!(
                "{}: no valid {what} pixel: all {} are NaN, infinite or ≤ 0 ({})",
                path.display(),
                counts.total,
                breakdown(&counts)
            )));
        }
        let invalid = counts.total - usable;
        if invalid > 0 {
            warnings.push(format!(
                "{}: {invalid} of {} {what} pixels are invalid ({}); they are treated as missing",
                path.display(),
                counts.total,
                breakdown(&counts)
            ));
        }
    }
    Ok(LoadedFrame {
        width: image.width,
        height: image.height,
        rgb: image.rgb,
        disparity: disparity.values,
        depth: depth_map.values,
        depth_kind: kind,
        warnings,
    })
}

fn breakdown(c: &InvalidCounts) -> String {
    format!(
        "{} NaN, {} infinite, {} ≤ 0",
        c.nan, c.infinite, c.non_positive
    )
}
