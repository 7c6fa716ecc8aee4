//! The command line's arguments, parsed once, up front; bad values fail before any work.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};
#[cfg(feature = "profiling")]
use dgor_gpu::{ConvAlgorithm, Resolution, StorageWords};
use dgor_gpu::{DepthKind, Precision};

#[derive(Parser)]
#[command(
    name = "dgor-gpu",
    version,
    about = "DGORNet occlusion-aware disparity refinement on the GPU (wgpu/Vulkan)"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand)]
pub enum Command {
    /// Refine one frame (LEFT DISP DEPTH) or a sequence (--left-dir, --disp-dir, --depth-dir,
    /// --out-dir).
    Refine(Box<RefineArgs>),
    /// List the Vulkan adapters, their limits, and which one would be picked.
    Devices(DevicesArgs),
    /// Score a disparity against ground truth: EPE, Bad3 and, with calibration, depth RMSE.
    Eval(EvalArgs),
    /// Time the refinement: ms per frame, CPU encode time, GFLOP/s per layer.
    #[cfg(feature = "profiling")]
    Bench(BenchArgs),
}

#[cfg(feature = "profiling")]
#[derive(Args)]
pub struct BenchArgs {
    /// Frame size.
    #[arg(long, value_name = "WxH", default_value = "640x512")]
    pub size: String,
    /// Timed frames (the median is reported).
    #[arg(long, default_value_t = 5)]
    pub frames: usize,
    /// Convolution kernels.
    #[arg(long, value_enum, default_value_t = ConvAlgorithm::Auto)]
    pub conv: ConvAlgorithm,
    /// How the tiled and Winograd kernels move their vec4s: auto (64-bit words on CPU adapters
    /// with SHADER_INT64), f32 or u64. The results are the same bits.
    #[arg(long, value_enum, default_value_t = StorageWords::Auto)]
    pub storage_words: StorageWords,
    /// The OPM's activations and weights: f32 (the contract) or f16 (docs/MODEL.md §8; falls
    /// back to f32, saying why, where the device cannot run it).
    #[arg(long, value_enum, default_value_t = Precision::F32)]
    pub precision: Precision,
    /// The cooperative-matrix tile edge (8 or 16) for `--conv cooperative` [default: the
    /// largest the adapter runs, as `dgor-gpu devices` shows].
    #[arg(long, value_name = "E")]
    pub cooperative_tile: Option<u32>,
    /// The network's resolution: full (1) or half (2; an approximation, ARCHITECTURE.md).
    #[arg(long = "resolution", visible_alias = "scale", value_enum, default_value_t = Resolution::Full)]
    pub resolution: Resolution,
    /// Skip the per-layer timing.
    #[arg(long)]
    pub no_layers: bool,
    /// One row per kernel of each layer (a Winograd layer's three passes apart).
    #[arg(long)]
    pub split_kernels: bool,
    /// A checkpoint instead of the embedded weights.
    #[arg(long, value_name = "FILE")]
    pub weights: Option<PathBuf>,
    /// Adapter to use (name substring or index).
    #[arg(long, value_name = "NAME")]
    pub adapter: Option<String>,
    /// Print the report as JSON (every frame's time, each layer's kernel and time).
    #[arg(long)]
    pub json: bool,
    /// Run the DRM even where the weights' DRM head is constant (the shipped weights'), which
    /// is otherwise skipped with the same bits out: to time what skipping it saves.
    #[arg(long)]
    pub run_constant_drm: bool,
}

#[derive(Args)]
#[command(
    after_help = "Outputs are written to a temporary file in the destination folder and \
renamed into place when complete: a failed run leaves no partial file and an existing file \
untouched; a successful run replaces it. Writing over an input is refused.\n\n\
Exit codes: 0 success, 2 usage or input error, 1 device error."
)]
pub struct RefineArgs {
    /// Left image: PNG, JPEG or TIFF; 8 or 16 bit; grey, RGB or RGBA.
    #[arg(
        value_name = "LEFT",
        required_unless_present = "left_dir",
        requires_all = ["disp", "depth"]
    )]
    pub left: Option<PathBuf>,
    /// Coarse disparity in pixels: OpenEXR, PFM, TIFF (float, or 8/16-bit with --png-scale),
    /// numpy .npy (float32/float64), or 8/16-bit grey PNG with --png-scale.
    #[arg(value_name = "DISP")]
    pub disp: Option<PathBuf>,
    /// Monocular depth (or inverse depth, see --depth-kind): OpenEXR, PFM, TIFF, .npy or grey
    /// PNG.
    #[arg(value_name = "DEPTH")]
    pub depth: Option<PathBuf>,
    /// Refined disparity: .exr (float32, channel Y) or .pfm [default: <DISP stem>.refined.exr
    /// beside DISP].
    #[arg(short = 'o', long = "output", value_name = "OUT")]
    pub output: Option<PathBuf>,
    /// Also write the "stereo not trusted" map 1 − W (1 − M, and 1 where the stereo is missing;
    /// high at occlusions and wherever the network distrusts the stereo, not a calibrated
    /// occlusion probability): .exr, .pfm or 8-bit .png.
    #[arg(long, value_name = "OUT")]
    pub occlusion: Option<PathBuf>,
    /// Also write the refined inverse depth (in disparity units): .exr or .pfm.
    #[arg(long = "inverse-depth", value_name = "OUT")]
    pub inverse_depth: Option<PathBuf>,
    /// Also write a preview PNG: left | coarse | refined | occlusion.
    #[arg(long, value_name = "OUT.png")]
    pub preview: Option<PathBuf>,
    /// Also write a coloured point cloud (binary PLY) of the refined disparity; needs
    /// --focal and --baseline, or --q-matrix.
    #[arg(long, value_name = "OUT.ply")]
    pub ply: Option<PathBuf>,
    /// Point cloud: focal length in pixels.
    #[arg(
        long,
        value_name = "F",
        requires = "baseline",
        conflicts_with = "q_matrix"
    )]
    pub focal: Option<f64>,
    /// Point cloud: stereo baseline (its unit, e.g. mm, is the cloud's unit).
    #[arg(long, value_name = "B", requires = "focal")]
    pub baseline: Option<f64>,
    /// Point cloud: principal point column [default: the image centre].
    #[arg(long, value_name = "CX", requires = "focal")]
    pub cx: Option<f64>,
    /// Point cloud: principal point row [default: the image centre].
    #[arg(long, value_name = "CY", requires = "focal")]
    pub cy: Option<f64>,
    /// Point cloud: OpenCV's 4×4 Q matrix: a cv2.FileStorage .yml/.xml file (the node Q, or the
    /// only 4×4 matrix) or 16 numbers, row-major.
    #[arg(long, value_name = "FILE")]
    pub q_matrix: Option<PathBuf>,
    /// A DGORNet checkpoint (safetensors) instead of the embedded weights.
    #[arg(long, value_name = "FILE")]
    pub weights: Option<PathBuf>,
    /// Adapter to use: a name substring or an index from `dgor-gpu devices` [default: the
    /// DGOR_ADAPTER variable, else the best by type].
    #[arg(long, value_name = "NAME")]
    pub adapter: Option<String>,
    /// What DEPTH holds.
    #[arg(long, value_enum, default_value_t = DepthKind::Depth)]
    pub depth_kind: DepthKind,
    /// PNG and integer TIFF maps store value × S (KITTI disparity: 256); needed for such a DISP.
    #[arg(long, value_name = "S")]
    pub png_scale: Option<f32>,
    /// The OPM's activations and weights: f32 (the contract) or f16 (within docs/MODEL.md §8's
    /// f16 tolerance; where the device cannot run it, f32 runs and a warning says why).
    #[arg(long, value_enum, default_value_t = Precision::F32)]
    pub precision: Precision,
    /// Sequence mode: folder of left images, paired with the other folders by file stem.
    #[arg(
        long,
        value_name = "DIR",
        requires_all = ["disp_dir", "depth_dir", "out_dir"],
        conflicts_with_all = ["left", "output", "occlusion", "inverse_depth", "preview", "ply"]
    )]
    pub left_dir: Option<PathBuf>,
    /// Sequence mode: folder of coarse disparities.
    #[arg(long, value_name = "DIR", requires = "left_dir")]
    pub disp_dir: Option<PathBuf>,
    /// Sequence mode: folder of monocular depths.
    #[arg(long, value_name = "DIR", requires = "left_dir")]
    pub depth_dir: Option<PathBuf>,
    /// Sequence mode: where `<stem>.refined.exr` files go (created if missing).
    #[arg(long, value_name = "DIR", requires = "left_dir")]
    pub out_dir: Option<PathBuf>,
    /// Sequence mode: skip frames whose output already exists.
    #[arg(long = "continue", requires = "left_dir")]
    pub resume: bool,
}

#[derive(Args)]
pub struct DevicesArgs {
    /// Show which adapter this selection (name substring or index) would pick.
    #[arg(long, value_name = "NAME")]
    pub adapter: Option<String>,
    /// Print JSON instead of text: one object per adapter, and the pick.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args)]
pub struct EvalArgs {
    /// The disparity to score (e.g. the refined one): OpenEXR, PFM, TIFF, .npy or grey PNG.
    #[arg(long, value_name = "P")]
    pub pred: PathBuf,
    /// Ground-truth disparity; NaN, infinite and ≤ 0 pixels are not evaluated.
    #[arg(long, value_name = "G")]
    pub gt: PathBuf,
    /// Also report the metrics inside this mask (pixels > 0), e.g. the occluded pixels.
    #[arg(long, value_name = "M")]
    pub mask: Option<PathBuf>,
    /// A stereo left-right-consistency mask (PNG, OpenEXR, PFM, TIFF or .npy; non-zero = consistent): also
    /// report the metrics over the consistent and over the inconsistent pixels.
    #[arg(long, value_name = "FILE")]
    pub lrc_mask: Option<PathBuf>,
    /// Also score this coarse disparity, side by side.
    #[arg(long, value_name = "C")]
    pub coarse: Option<PathBuf>,
    /// Focal length in pixels, for depth RMSE (depth = focal · baseline / disparity).
    #[arg(long, value_name = "F", requires = "baseline")]
    pub focal: Option<f64>,
    /// Baseline in millimetres, for depth RMSE.
    #[arg(long, value_name = "B", requires = "focal")]
    pub baseline: Option<f64>,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// PNG and integer TIFF maps store value × S (KITTI: 256); needed for such inputs.
    #[arg(long, value_name = "S")]
    pub png_scale: Option<f32>,
}
