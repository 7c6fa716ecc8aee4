//! `dgor-gpu`, the command line: refine one frame or a sequence, list the GPU adapters, and
//! evaluate a refined disparity against ground truth.
//!
//! Exit codes: 0 success, 2 usage or input errors (bad arguments, unreadable or invalid files,
//! bad weights), 1 device errors (no adapter, GPU failure). Every failure prints one line on
//! stderr that names the file and the problem.

use std::collections::BTreeMap;
use std::fmt::Display;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use clap::{Args, Parser, Subcommand, ValueEnum};
use dgor_gpu::bench::{fma_peak_gflops, BenchOptions};
use dgor_gpu::default_weights::default_weights;
use dgor_gpu::gpu::device::{list_adapters, pick_adapter, ADAPTER_ENV};
use dgor_gpu::gpu::{create_device, AdapterSelection, GpuContext};
use dgor_gpu::io::map::InvalidCounts;
use dgor_gpu::io::{
    encode_preview, extension, read_left, read_map, read_mask, stage, write_atomic, Limits,
    MapOptions, OutputFormat, PendingWrite, PreviewInputs,
};
use dgor_gpu::metrics::{evaluate, Calibration, Metrics, BAD_THRESHOLD_PX};
use dgor_gpu::pointcloud::{write_ply, Reprojection};
use dgor_gpu::preprocess::inverse_depth;
use dgor_gpu::{ConvAlgorithm, DepthKind, Error, Frame, Refined, Refiner, RefinerOptions, Weights};

/// The hint that ends every "no adapter" message.
const INSTALL_HINT: &str = "list adapters with `dgor-gpu devices`; without a GPU driver, install \
     the CPU one: `apt-get install mesa-vulkan-drivers libvulkan1`";

#[derive(Parser)]
#[command(
    name = "dgor-gpu",
    version,
    about = "DGORNet occlusion-aware disparity refinement on the GPU (wgpu/Vulkan)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Refine one frame (LEFT DISP DEPTH) or a sequence (--left-dir, --disp-dir, --depth-dir,
    /// --out-dir).
    Refine(Box<RefineArgs>),
    /// List the Vulkan adapters, their limits, and which one would be picked.
    Devices(DevicesArgs),
    /// Score a disparity against ground truth: EPE, Bad3 and, with calibration, depth RMSE.
    Eval(EvalArgs),
    /// Time the refinement: ms per frame, CPU encode time, GFLOP/s per layer.
    Bench(BenchArgs),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum ConvArg {
    /// The fastest variant the adapter supports.
    Auto,
    /// The reference direct kernel.
    Direct,
    /// Register-tiled kernels with subgroup weight sharing.
    Tiled,
    /// Winograd F(4×4, 3×3) for the wide OPM layers, tiled kernels elsewhere.
    Winograd,
}

#[derive(Args)]
struct BenchArgs {
    /// Frame size.
    #[arg(long, value_name = "WxH", default_value = "640x512")]
    size: String,
    /// Timed frames (the median is reported).
    #[arg(long, default_value_t = 5)]
    frames: usize,
    /// Convolution kernels.
    #[arg(long, value_enum, default_value_t = ConvArg::Auto)]
    conv: ConvArg,
    /// 2 runs the network at half resolution (an approximation; ARCHITECTURE.md).
    #[arg(long, default_value_t = 1)]
    scale: u32,
    /// Skip the per-layer timing.
    #[arg(long)]
    no_layers: bool,
    /// One row per kernel of each layer (a Winograd layer's three passes apart).
    #[arg(long)]
    split_kernels: bool,
    /// A checkpoint instead of the embedded weights.
    #[arg(long, value_name = "FILE")]
    weights: Option<PathBuf>,
    /// Adapter to use (name substring or index).
    #[arg(long, value_name = "NAME")]
    adapter: Option<String>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum DepthKindArg {
    /// Depth up to scale and shift (as LeReS writes it); the network uses 1/depth.
    Depth,
    /// Already inverse depth (larger is nearer).
    Inverse,
}

#[derive(Args)]
#[command(
    after_help = "Outputs are written to a temporary file in the destination folder and \
renamed into place when complete: a failed run leaves no partial file and an existing file \
untouched; a successful run replaces it. Writing over an input is refused.\n\n\
Exit codes: 0 success, 2 usage or input error, 1 device error."
)]
struct RefineArgs {
    /// Left image: PNG, JPEG or TIFF; 8 or 16 bit; grey, RGB or RGBA.
    #[arg(
        value_name = "LEFT",
        required_unless_present = "left_dir",
        requires_all = ["disp", "depth"]
    )]
    left: Option<PathBuf>,
    /// Coarse disparity in pixels: OpenEXR, PFM, or 16-bit PNG with --png-scale.
    #[arg(value_name = "DISP")]
    disp: Option<PathBuf>,
    /// Monocular depth (or inverse depth, see --depth-kind): OpenEXR, PFM or 16-bit PNG.
    #[arg(value_name = "DEPTH")]
    depth: Option<PathBuf>,
    /// Refined disparity: .exr (float32, channel Y) or .pfm [default: <DISP stem>.refined.exr
    /// beside DISP].
    #[arg(short = 'o', long = "output", value_name = "OUT")]
    output: Option<PathBuf>,
    /// Also write the occlusion probability (1 − M): .exr, .pfm or 8-bit .png.
    #[arg(long, value_name = "OUT")]
    occlusion: Option<PathBuf>,
    /// Also write the refined inverse depth (in disparity units): .exr or .pfm.
    #[arg(long = "inverse-depth", value_name = "OUT")]
    inverse_depth: Option<PathBuf>,
    /// Also write a preview PNG: left | coarse | refined | occlusion.
    #[arg(long, value_name = "OUT.png")]
    preview: Option<PathBuf>,
    /// Also write a coloured point cloud (binary PLY) of the refined disparity; needs
    /// --focal and --baseline, or --q-matrix.
    #[arg(long, value_name = "OUT.ply")]
    ply: Option<PathBuf>,
    /// Point cloud: focal length in pixels.
    #[arg(
        long,
        value_name = "F",
        requires = "baseline",
        conflicts_with = "q_matrix"
    )]
    focal: Option<f64>,
    /// Point cloud: stereo baseline (its unit, e.g. mm, is the cloud's unit).
    #[arg(long, value_name = "B", requires = "focal")]
    baseline: Option<f64>,
    /// Point cloud: principal point column [default: the image centre].
    #[arg(long, value_name = "CX", requires = "focal")]
    cx: Option<f64>,
    /// Point cloud: principal point row [default: the image centre].
    #[arg(long, value_name = "CY", requires = "focal")]
    cy: Option<f64>,
    /// Point cloud: a file with OpenCV's 4×4 Q matrix (16 numbers, row-major).
    #[arg(long, value_name = "FILE")]
    q_matrix: Option<PathBuf>,
    /// A DGORNet checkpoint (safetensors) instead of the embedded weights.
    #[arg(long, value_name = "FILE")]
    weights: Option<PathBuf>,
    /// Adapter to use: a name substring or an index from `dgor-gpu devices` [default: the
    /// DGOR_ADAPTER variable, else the best by type].
    #[arg(long, value_name = "NAME")]
    adapter: Option<String>,
    /// What DEPTH holds.
    #[arg(long, value_enum, default_value_t = DepthKindArg::Depth)]
    depth_kind: DepthKindArg,
    /// PNG maps store value × S (KITTI disparity: 256); needed for a PNG DISP.
    #[arg(long, value_name = "S")]
    png_scale: Option<f32>,
    /// Sequence mode: folder of left images, paired with the other folders by file stem.
    #[arg(
        long,
        value_name = "DIR",
        requires_all = ["disp_dir", "depth_dir", "out_dir"],
        conflicts_with_all = ["left", "output", "occlusion", "inverse_depth", "preview", "ply"]
    )]
    left_dir: Option<PathBuf>,
    /// Sequence mode: folder of coarse disparities.
    #[arg(long, value_name = "DIR", requires = "left_dir")]
    disp_dir: Option<PathBuf>,
    /// Sequence mode: folder of monocular depths.
    #[arg(long, value_name = "DIR", requires = "left_dir")]
    depth_dir: Option<PathBuf>,
    /// Sequence mode: where `<stem>.refined.exr` files go (created if missing).
    #[arg(long, value_name = "DIR", requires = "left_dir")]
    out_dir: Option<PathBuf>,
    /// Sequence mode: skip frames whose output already exists.
    #[arg(long = "continue", requires = "left_dir")]
    resume: bool,
}

#[derive(Args)]
struct DevicesArgs {
    /// Show which adapter this selection (name substring or index) would pick.
    #[arg(long, value_name = "NAME")]
    adapter: Option<String>,
}

#[derive(Args)]
struct EvalArgs {
    /// The disparity to score (e.g. the refined one): OpenEXR, PFM or 16-bit PNG.
    #[arg(long, value_name = "P")]
    pred: PathBuf,
    /// Ground-truth disparity; NaN, infinite and ≤ 0 pixels are not evaluated.
    #[arg(long, value_name = "G")]
    gt: PathBuf,
    /// Also report the metrics inside this mask (pixels > 0), e.g. the occluded pixels.
    #[arg(long, value_name = "M")]
    mask: Option<PathBuf>,
    /// Also score this coarse disparity, side by side.
    #[arg(long, value_name = "C")]
    coarse: Option<PathBuf>,
    /// Focal length in pixels, for depth RMSE (depth = focal · baseline / disparity).
    #[arg(long, value_name = "F", requires = "baseline")]
    focal: Option<f64>,
    /// Baseline in millimetres, for depth RMSE.
    #[arg(long, value_name = "B", requires = "focal")]
    baseline: Option<f64>,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
    /// PNG maps store value × S (KITTI: 256); needed for PNG inputs.
    #[arg(long, value_name = "S")]
    png_scale: Option<f32>,
}

/// Why the command failed, and with which exit code.
struct Failure {
    code: u8,
    message: String,
}

/// A usage or input error: exit code 2.
fn input(message: impl Display) -> Failure {
    Failure {
        code: 2,
        message: message.to_string(),
    }
}

impl From<Error> for Failure {
    fn from(error: Error) -> Self {
        match error {
            Error::NoAdapter(_) => {
                let text = error.to_string();
                let message = if text.contains("apt-get") {
                    text
                } else {
                    format!("{text}; {INSTALL_HINT}")
                };
                Failure { code: 1, message }
            }
            Error::Gpu { .. } => Failure {
                code: 1,
                message: error.to_string(),
            },
            other => input(other),
        }
    }
}

/// Prefixes a library error with the file it concerns, unless it names one already.
fn about(path: &Path) -> impl FnOnce(Error) -> Failure + '_ {
    move |error| match error {
        Error::Io { .. } | Error::Format { .. } => error.into(),
        Error::NoAdapter(_) | Error::Gpu { .. } => error.into(),
        other => input(format!("{}: {other}", path.display())),
    }
}

fn main() -> ExitCode {
    // clap exits with code 2 on usage errors and 0 for --help/--version.
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Refine(args) if args.left_dir.is_some() => refine_sequence(&args),
        Command::Refine(args) => refine_frame(&args),
        Command::Devices(args) => devices(&args),
        Command::Eval(args) => eval(&args),
        Command::Bench(args) => bench(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(failure) => {
            eprintln!("error: {}", failure.message);
            ExitCode::from(failure.code)
        }
    }
}

// ---------------------------------------------------------------------------------------------
// refine

/// What one output file holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Product {
    RefinedDisparity,
    Occlusion,
    InverseDepth,
    Preview,
    PointCloud,
}

impl Product {
    fn describe(self) -> &'static str {
        match self {
            Self::RefinedDisparity => "refined disparity",
            Self::Occlusion => "occlusion probability",
            Self::InverseDepth => "refined inverse depth",
            Self::Preview => "preview",
            Self::PointCloud => "point cloud",
        }
    }
}

/// An output to write, checked before any work is done.
struct PlannedOutput {
    path: PathBuf,
    product: Product,
    /// `None` for the preview (always PNG) and the point cloud (always PLY).
    format: Option<OutputFormat>,
}

/// One frame read from disk and checked.
struct LoadedFrame {
    width: usize,
    height: usize,
    rgb: Vec<f32>,
    disparity: Vec<f32>,
    depth: Vec<f32>,
    depth_kind: DepthKind,
    /// Warnings about invalid pixels, one per map that has some.
    warnings: Vec<String>,
}

impl LoadedFrame {
    fn frame(&self) -> Frame<'_> {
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

fn depth_kind(arg: DepthKindArg) -> DepthKind {
    match arg {
        DepthKindArg::Depth => DepthKind::Depth,
        DepthKindArg::Inverse => DepthKind::InverseDepth,
    }
}

/// `<stem>.refined.exr` beside DISP.
fn default_output(disp: &Path) -> PathBuf {
    let stem = disp
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("disparity");
    disp.with_file_name(format!("{stem}.refined.exr"))
}

/// Checks every output path before any work: a known extension, an existing folder, not one of
/// the inputs, no two the same.
fn plan_outputs(args: &RefineArgs, inputs: &[&Path]) -> Result<Vec<PlannedOutput>, Failure> {
    use OutputFormat::{Exr, Pfm, Png8};
    let disp = args.disp.as_deref().expect("clap requires DISP with LEFT");
    let mut wanted = vec![(
        args.output.clone().unwrap_or_else(|| default_output(disp)),
        Product::RefinedDisparity,
        &[Exr, Pfm][..],
    )];
    if let Some(p) = &args.occlusion {
        wanted.push((p.clone(), Product::Occlusion, &[Exr, Pfm, Png8][..]));
    }
    if let Some(p) = &args.inverse_depth {
        wanted.push((p.clone(), Product::InverseDepth, &[Exr, Pfm][..]));
    }
    if let Some(p) = &args.preview {
        wanted.push((p.clone(), Product::Preview, &[Png8][..]));
    }
    let inputs: Vec<PathBuf> = inputs
        .iter()
        .filter_map(|p| p.canonicalize().ok())
        .collect();
    let mut planned: Vec<PlannedOutput> = Vec::new();
    if let Some(p) = &args.ply {
        if extension(p) != "ply" {
            return Err(input(format!(
                "{}: a point cloud is written as .ply",
                p.display()
            )));
        }
        wanted.push((p.clone(), Product::PointCloud, &[][..]));
    }
    for (path, product, allowed) in wanted {
        let format = if product == Product::PointCloud {
            None
        } else {
            Some(OutputFormat::from_path(&path, allowed).map_err(input)?)
        };
        check_output_folder(&path)?;
        if path.is_dir() {
            return Err(input(format!(
                "{}: is a folder, not a file",
                path.display()
            )));
        }
        if let Ok(existing) = path.canonicalize() {
            if inputs.contains(&existing) {
                return Err(input(format!(
                    "{}: is one of the inputs; refusing to overwrite it",
                    path.display()
                )));
            }
        }
        let absolute = std::path::absolute(&path).unwrap_or_else(|_| path.clone());
        if planned
            .iter()
            .any(|o| std::path::absolute(&o.path).unwrap_or_else(|_| o.path.clone()) == absolute)
        {
            return Err(input(format!(
                "{}: given for two outputs; each output needs its own file",
                path.display()
            )));
        }
        planned.push(PlannedOutput {
            path,
            product,
            format: format.filter(|_| product != Product::Preview),
        });
    }
    Ok(planned)
}

fn check_output_folder(path: &Path) -> Result<(), Failure> {
    let folder = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    if folder.is_dir() {
        Ok(())
    } else {
        Err(input(format!(
            "{}: the output folder {} does not exist",
            path.display(),
            folder.display()
        )))
    }
}

/// Reads LEFT, DISP and DEPTH, checks that their sizes agree and that each map has a valid
/// pixel, and notes how many pixels are invalid.
fn load_frame(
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

/// The checkpoint to run, with its warnings and the placeholder notice printed.
fn load_weights(path: Option<&Path>) -> Result<(Weights, String), Failure> {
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
    for warning in &weights.warnings {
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

fn open_device(adapter: Option<&str>) -> Result<GpuContext, Failure> {
    let selection = adapter.map(AdapterSelection::parse).unwrap_or_default();
    let context = create_device(&selection)?;
    eprintln!(
        "adapter: {} ({:?}, {:?}, {})",
        context.info.name, context.info.backend, context.info.device_type, context.info.driver
    );
    Ok(context)
}

fn encode_output(
    output: &PlannedOutput,
    refined: &Refined,
    frame: &LoadedFrame,
    placeholder: bool,
    reprojection: Option<&Reprojection>,
) -> Result<Vec<u8>, Failure> {
    let (w, h) = (refined.width, refined.height);
    let failed = |reason: String| input(format!("{}: {reason}", output.path.display()));
    match (output.product, output.format) {
        (Product::PointCloud, _) => {
            let reprojection = reprojection.expect("--ply is checked to come with a calibration");
            let mut bytes = Vec::new();
            write_ply(
                &mut bytes,
                w,
                h,
                &frame.rgb,
                &refined.refined_disparity,
                reprojection,
            )
            .map_err(|e| failed(e.to_string()))?;
            Ok(bytes)
        }
        (Product::Preview, _) => encode_preview(&PreviewInputs {
            width: w,
            height: h,
            rgb: &frame.rgb,
            coarse: &frame.disparity,
            refined: &refined.refined_disparity,
            occlusion: &refined.occlusion,
            note: placeholder.then_some("placeholder weights (untrained): not a real refinement"),
        })
        .map_err(failed),
        (product, Some(format)) => {
            let values = match product {
                Product::RefinedDisparity => &refined.refined_disparity,
                Product::Occlusion => &refined.occlusion,
                _ => &refined.refined_inverse_depth,
            };
            format.encode(w, h, values).map_err(failed)
        }
        (_, None) => unreachable!("only the preview has no map format"),
    }
}

/// How `--ply` reprojects, checked before any work.
enum PlyCalibration {
    Pinhole {
        focal_px: f64,
        baseline: f64,
        cx: Option<f64>,
        cy: Option<f64>,
    },
    Q(Reprojection),
}

impl PlyCalibration {
    fn for_frame(&self, width: usize, height: usize) -> Reprojection {
        match *self {
            PlyCalibration::Pinhole {
                focal_px,
                baseline,
                cx,
                cy,
            } => Reprojection::Pinhole {
                focal_px,
                baseline,
                cx: cx.unwrap_or((width as f64 - 1.0) / 2.0),
                cy: cy.unwrap_or((height as f64 - 1.0) / 2.0),
            },
            PlyCalibration::Q(q) => q,
        }
    }
}

fn point_cloud_calibration(args: &RefineArgs) -> Result<Option<PlyCalibration>, Failure> {
    let Some(ply) = &args.ply else {
        return Ok(None);
    };
    if let Some(path) = &args.q_matrix {
        let text =
            std::fs::read_to_string(path).map_err(|e| input(format!("{}: {e}", path.display())))?;
        let q = Reprojection::parse_q(&text).ok_or_else(|| {
            input(format!(
                "{}: expected 16 numbers (a 4×4 Q matrix, row-major)",
                path.display()
            ))
        })?;
        return Ok(Some(PlyCalibration::Q(q)));
    }
    match (args.focal, args.baseline) {
        (Some(f), Some(b)) if f > 0.0 && b > 0.0 && f.is_finite() && b.is_finite() => {
            Ok(Some(PlyCalibration::Pinhole {
                focal_px: f,
                baseline: b,
                cx: args.cx,
                cy: args.cy,
            }))
        }
        (Some(_), Some(_)) => Err(input("--focal and --baseline must be positive".to_string())),
        _ => Err(input(format!(
            "{}: a point cloud needs --focal and --baseline, or --q-matrix",
            ply.display()
        ))),
    }
}

fn refine_frame(args: &RefineArgs) -> Result<(), Failure> {
    let left = args
        .left
        .as_deref()
        .expect("clap requires LEFT without --left-dir");
    let disp = args.disp.as_deref().expect("clap requires DISP with LEFT");
    let depth = args
        .depth
        .as_deref()
        .expect("clap requires DEPTH with LEFT");
    check_png_scale(args.png_scale)?;
    let outputs = plan_outputs(args, &[left, disp, depth])?;
    let calibration = point_cloud_calibration(args)?;
    let frame = load_frame(
        left,
        disp,
        depth,
        args.png_scale,
        depth_kind(args.depth_kind),
    )?;
    for warning in &frame.warnings {
        eprintln!("warning: {warning}");
    }
    let (weights, _) = load_weights(args.weights.as_deref())?;
    let context = open_device(args.adapter.as_deref())?;
    let started = Instant::now();
    let mut refiner = Refiner::new(
        &context.device,
        &context.queue,
        &weights,
        RefinerOptions::default(),
    )?;
    let compiled = started.elapsed();
    let refined = refiner.refine(&frame.frame())?;
    let total = started.elapsed();

    // Every file is complete in its folder before the first one is renamed into place, so a
    // failure leaves neither partial files nor a half-updated set.
    let mut pending: Vec<PendingWrite> = Vec::new();
    for output in &outputs {
        let reprojection = calibration
            .as_ref()
            .map(|c| c.for_frame(frame.width, frame.height));
        let bytes = encode_output(
            output,
            &refined,
            &frame,
            weights.is_placeholder(),
            reprojection.as_ref(),
        )?;
        pending.push(stage(&output.path, &bytes)?);
    }
    for (write, output) in pending.into_iter().zip(&outputs) {
        write.commit()?;
        println!(
            "wrote {} ({})",
            output.path.display(),
            output.product.describe()
        );
    }
    eprintln!(
        "refined {}×{} in {:.2} s ({:.2} s of it setting up the refiner)",
        frame.width,
        frame.height,
        total.as_secs_f64(),
        compiled.as_secs_f64()
    );
    Ok(())
}

fn check_png_scale(scale: Option<f32>) -> Result<(), Failure> {
    match scale {
        Some(s) if !(s.is_finite() && s > 0.0) => {
            Err(input(format!("--png-scale {s}: must be a positive number")))
        }
        _ => Ok(()),
    }
}

const LEFT_EXTENSIONS: [&str; 5] = ["png", "jpg", "jpeg", "tif", "tiff"];
const MAP_EXTENSIONS: [&str; 3] = ["exr", "pfm", "png"];

/// The files of `dir` with one of `extensions`, by stem; two files with one stem are an error.
fn files_by_stem(dir: &Path, extensions: &[&str]) -> Result<BTreeMap<String, PathBuf>, Failure> {
    let entries = std::fs::read_dir(dir).map_err(|e| input(format!("{}: {e}", dir.display())))?;
    let mut found: BTreeMap<String, PathBuf> = BTreeMap::new();
    for entry in entries {
        let path = entry
            .map_err(|e| input(format!("{}: {e}", dir.display())))?
            .path();
        if !path.is_file() || !extensions.contains(&extension(&path).as_str()) {
            continue;
        }
        let Some(stem) = path.file_stem().and_then(|s| s.to_str()) else {
            continue;
        };
        // Our own outputs, should the output folder be an input folder.
        if stem.ends_with(".refined") {
            continue;
        }
        if let Some(other) = found.insert(stem.to_string(), path.clone()) {
            return Err(input(format!(
                "{}: two files have the stem {stem:?} ({} and {}); keep one",
                dir.display(),
                other.display(),
                path.display()
            )));
        }
    }
    Ok(found)
}

fn refine_sequence(args: &RefineArgs) -> Result<(), Failure> {
    let dir = |d: &Option<PathBuf>| d.clone().expect("clap requires all four folders");
    let (left_dir, disp_dir, depth_dir, out_dir) = (
        dir(&args.left_dir),
        dir(&args.disp_dir),
        dir(&args.depth_dir),
        dir(&args.out_dir),
    );
    check_png_scale(args.png_scale)?;
    let lefts = files_by_stem(&left_dir, &LEFT_EXTENSIONS)?;
    let disps = files_by_stem(&disp_dir, &MAP_EXTENSIONS)?;
    let depths = files_by_stem(&depth_dir, &MAP_EXTENSIONS)?;
    let mut frames = Vec::new();
    let mut unpaired = Vec::new();
    for (stem, disp) in &disps {
        match (lefts.get(stem), depths.get(stem)) {
            (Some(left), Some(depth)) => {
                frames.push((stem.clone(), left.clone(), disp.clone(), depth.clone()))
            }
            _ => unpaired.push(stem.as_str()),
        }
    }
    if !unpaired.is_empty() {
        let shown: Vec<&str> = unpaired.iter().take(5).copied().collect();
        eprintln!(
            "warning: {} disparity files have no left image or depth with the same stem and are \
             skipped: {}{}",
            unpaired.len(),
            shown.join(", "),
            if unpaired.len() > shown.len() {
                ", …"
            } else {
                ""
            }
        );
    }
    if frames.is_empty() {
        return Err(input(format!(
            "no frames: no stem has a left image in {}, a disparity in {} and a depth in {}",
            left_dir.display(),
            disp_dir.display(),
            depth_dir.display()
        )));
    }
    std::fs::create_dir_all(&out_dir).map_err(|e| {
        input(format!(
            "{}: cannot create the output folder: {e}",
            out_dir.display()
        ))
    })?;
    let output_of = |stem: &str| out_dir.join(format!("{stem}.refined.exr"));
    let total = frames.len();
    if args.resume {
        frames.retain(|(stem, ..)| !output_of(stem).exists());
    }
    let done_before = total - frames.len();
    if frames.is_empty() {
        eprintln!(
            "all {total} frames are already refined in {}",
            out_dir.display()
        );
        return Ok(());
    }

    let (weights, _) = load_weights(args.weights.as_deref())?;
    let context = open_device(args.adapter.as_deref())?;
    let mut refiner = Refiner::new(
        &context.device,
        &context.queue,
        &weights,
        RefinerOptions::default(),
    )?;
    let bar = indicatif::ProgressBar::new(frames.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{bar:32}] {pos}/{len} frames, {per_sec}, eta {eta} {msg}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    let started = Instant::now();
    let mut frames_with_invalid = 0;
    for (stem, left, disp, depth) in &frames {
        bar.set_message(stem.clone());
        let frame = load_frame(
            left,
            disp,
            depth,
            args.png_scale,
            depth_kind(args.depth_kind),
        )
        .inspect_err(|_| bar.abandon())?;
        if !frame.warnings.is_empty() {
            frames_with_invalid += 1;
        }
        let refined = refiner.refine(&frame.frame()).map_err(|e| {
            bar.abandon();
            let mut failure = about(disp)(e);
            if failure.code == 1 {
                failure.message = format!("frame {stem}: {}", failure.message);
            }
            failure
        })?;
        let bytes = OutputFormat::Exr
            .encode(refined.width, refined.height, &refined.refined_disparity)
            .map_err(input)?;
        write_atomic(&output_of(stem), &bytes).inspect_err(|_| bar.abandon())?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    let seconds = started.elapsed().as_secs_f64();
    if frames_with_invalid > 0 {
        eprintln!(
            "warning: {frames_with_invalid} of {} frames had invalid (NaN, infinite or ≤ 0) \
             disparity or depth pixels; they were treated as missing",
            frames.len()
        );
    }
    eprintln!(
        "refined {} frames in {seconds:.1} s ({:.2} frames/s) into {}{}",
        frames.len(),
        frames.len() as f64 / seconds.max(1e-9),
        out_dir.display(),
        if done_before > 0 {
            format!("; {done_before} were already done")
        } else {
            String::new()
        }
    );
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// devices

fn bytes(n: u64) -> String {
    const KIB: u64 = 1024;
    match n {
        n if n >= KIB * KIB * KIB && n % (KIB * KIB * KIB / 4) == 0 => {
            format!("{} GiB", n as f64 / (KIB * KIB * KIB) as f64)
        }
        n if n >= KIB * KIB => format!("{:.0} MiB", n as f64 / (KIB * KIB) as f64),
        n if n >= KIB => format!("{:.0} KiB", n as f64 / KIB as f64),
        n => format!("{n} B"),
    }
}

fn devices(args: &DevicesArgs) -> Result<(), Failure> {
    let adapters = list_adapters();
    let selection = args
        .adapter
        .as_deref()
        .map(AdapterSelection::parse)
        .unwrap_or_default();
    let picked = pick_adapter(&adapters, &selection);
    for (i, adapter) in adapters.iter().enumerate() {
        let info = adapter.get_info();
        let l = adapter.limits();
        let mark = if picked.as_ref().ok() == Some(&i) {
            "*"
        } else {
            " "
        };
        println!("{mark} [{i}] {}", info.name);
        println!(
            "      backend {:?}, type {:?}, driver {} {}",
            info.backend, info.device_type, info.driver, info.driver_info
        );
        println!(
            "      max storage binding {}, max buffer {}, {} storage buffers per stage",
            bytes(l.max_storage_buffer_binding_size),
            bytes(l.max_buffer_size),
            l.max_storage_buffers_per_shader_stage
        );
        println!(
            "      workgroup size ≤ {}×{}×{} ({} invocations), {} workgroups per dimension, {} workgroup memory",
            l.max_compute_workgroup_size_x,
            l.max_compute_workgroup_size_y,
            l.max_compute_workgroup_size_z,
            l.max_compute_invocations_per_workgroup,
            l.max_compute_workgroups_per_dimension,
            bytes(l.max_compute_workgroup_storage_size as u64)
        );
    }
    let index = picked?;
    let why = match (&args.adapter, std::env::var(ADAPTER_ENV)) {
        (Some(a), _) => format!("--adapter {a}"),
        (None, Ok(v)) if !v.trim().is_empty() => format!("{ADAPTER_ENV}={v}"),
        _ => "the best by type: discrete, integrated, virtual, other, CPU".into(),
    };
    println!(
        "would pick [{index}] {} ({why})",
        adapters[index].get_info().name
    );
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// eval

fn eval(args: &EvalArgs) -> Result<(), Failure> {
    check_png_scale(args.png_scale)?;
    let calibration = match (args.focal, args.baseline) {
        (Some(f), Some(b)) => {
            if !(f.is_finite() && f > 0.0 && b.is_finite() && b > 0.0) {
                return Err(input(format!(
                    "--focal {f} --baseline {b}: both must be positive numbers"
                )));
            }
            Some(Calibration {
                focal_px: f,
                baseline_mm: b,
            })
        }
        _ => None,
    };
    let options = MapOptions {
        png_scale: args.png_scale,
        limits: Limits::default(),
    };
    let gt = read_map(&args.gt, &options)?;
    let same_size = |path: &Path, w: usize, h: usize| {
        if (w, h) == (gt.width, gt.height) {
            Ok(())
        } else {
            Err(input(format!(
                "{}: size mismatch: it is {w}×{h} but the ground truth {} is {}×{}",
                path.display(),
                args.gt.display(),
                gt.width,
                gt.height
            )))
        }
    };
    let counts = InvalidCounts::of(&gt.values);
    if counts.invalid() == counts.total {
        return Err(input(format!(
            "{}: no valid ground-truth pixel: all {} are NaN, infinite or ≤ 0",
            args.gt.display(),
            counts.total
        )));
    }
    let mask = match &args.mask {
        Some(path) => {
            let (w, h, inside) = read_mask(path, &options.limits)?;
            same_size(path, w, h)?;
            Some(inside)
        }
        None => None,
    };
    let mut rows: Vec<(&str, &Path)> = vec![("pred", &args.pred)];
    if let Some(c) = &args.coarse {
        rows.push(("coarse", c));
    }
    let mut results: Vec<(&str, Metrics, Option<Metrics>)> = Vec::new();
    for (name, path) in rows {
        let map = read_map(path, &options)?;
        same_size(path, map.width, map.height)?;
        let all = evaluate(&map.values, &gt.values, None, calibration).map_err(about(path))?;
        let masked = match &mask {
            Some(m) => {
                Some(evaluate(&map.values, &gt.values, Some(m), calibration).map_err(about(path))?)
            }
            None => None,
        };
        results.push((name, all, masked));
    }

    if args.json {
        let metric = |m: &Metrics| {
            serde_json::json!({
                "evaluated": m.evaluated,
                "scored": m.scored(),
                "invalid_prediction": m.invalid_prediction,
                "density_percent": m.density_percent(),
                "epe_px": m.epe_px,
                "bad3_percent": m.bad3_percent,
                "depth_rmse_mm": m.depth_rmse_mm,
            })
        };
        let mut by_name = serde_json::Map::new();
        for (name, all, masked) in &results {
            let mut entry = serde_json::Map::new();
            entry.insert("all".into(), metric(all));
            if let Some(m) = masked {
                entry.insert("mask".into(), metric(m));
            }
            by_name.insert((*name).into(), entry.into());
        }
        let path = |p: &Option<PathBuf>| p.as_ref().map(|p| p.display().to_string());
        let report = serde_json::json!({
            "pred": args.pred.display().to_string(),
            "gt": args.gt.display().to_string(),
            "mask": path(&args.mask),
            "coarse": path(&args.coarse),
            "calibration": calibration.map(|c| serde_json::json!({
                "focal_px": c.focal_px,
                "baseline_mm": c.baseline_mm,
            })),
            "bad_threshold_px": BAD_THRESHOLD_PX,
            "results": by_name,
        });
        println!("{}", serde_json::to_string_pretty(&report).map_err(input)?);
        return Ok(());
    }

    let number = |v: Option<f64>, digits: usize| match v {
        Some(v) => format!("{v:.digits$}"),
        None => "-".into(),
    };
    println!(
        "{:<8} {:<6} {:>10} {:>8} {:>10} {:>9} {:>10}",
        "map", "region", "evaluated", "density", "EPE (px)", "Bad3 (%)", "RMSE (mm)"
    );
    for (name, all, masked) in &results {
        for (region, m) in [("all", Some(all)), ("mask", masked.as_ref())] {
            let Some(m) = m else { continue };
            println!(
                "{:<8} {:<6} {:>10} {:>8} {:>10} {:>9} {:>10}",
                name,
                region,
                m.evaluated,
                m.density_percent()
                    .map(|d| format!("{d:.1}%"))
                    .unwrap_or_else(|| "-".into()),
                number(m.epe_px, 3),
                number(m.bad3_percent, 2),
                number(m.depth_rmse_mm, 2),
            );
        }
    }
    if calibration.is_none() {
        println!("(depth RMSE needs --focal and --baseline)");
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// bench

fn bench(args: &BenchArgs) -> Result<(), Failure> {
    let (width, height) = args
        .size
        .split_once(['x', 'X', '×'])
        .and_then(|(w, h)| Some((w.parse::<usize>().ok()?, h.parse::<usize>().ok()?)))
        .filter(|&(w, h)| w > 0 && h > 0)
        .ok_or_else(|| input(format!("--size {}: expected WxH, e.g. 640x512", args.size)))?;
    if args.frames == 0 {
        return Err(input("--frames must be at least 1".to_string()));
    }
    let (weights, _) = load_weights(args.weights.as_deref())?;
    let context = open_device(args.adapter.as_deref())?;
    let conv_algorithm = match args.conv {
        ConvArg::Auto => ConvAlgorithm::Auto,
        ConvArg::Direct => ConvAlgorithm::Direct,
        ConvArg::Tiled => ConvAlgorithm::Tiled,
        ConvArg::Winograd => ConvAlgorithm::Winograd,
    };
    let options = BenchOptions {
        width,
        height,
        frames: args.frames,
        refiner: RefinerOptions {
            conv_algorithm,
            scale: args.scale,
            ..Default::default()
        },
        per_layer: !args.no_layers,
        split_kernels: args.split_kernels,
        ..Default::default()
    };
    let peak = fma_peak_gflops(&context.device, &context.queue)?;
    let report = dgor_gpu::bench::run(&context.device, &context.queue, &weights, &options)?;
    println!("{report}");
    println!("FMA peak of this adapter (shaders/fma_peak.wgsl): {peak:.1} GFLOP/s");
    Ok(())
}
