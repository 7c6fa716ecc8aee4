//! `dgor-gpu refine LEFT DISP DEPTH`: one frame, every output checked before any work and
//! written atomically as a set.

use std::path::{Path, PathBuf};
use std::time::Instant;

use dgor_gpu::io::{
    encode_preview, extension, read_q_matrix, stage, OutputFormat, PendingWrite, PreviewInputs,
};
use dgor_gpu::pointcloud::{write_ply, Reprojection};
use dgor_gpu::{Refined, Refiner, RefinerOptions};

use crate::args::RefineArgs;
use crate::common::{
    check_png_scale, input, load_frame, load_weights, open_device, Failure, LoadedFrame,
};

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
        let q = read_q_matrix(path)?;
        return Ok(Some(PlyCalibration::Q(Reprojection::Q(q))));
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

pub fn refine_frame(args: &RefineArgs) -> Result<(), Failure> {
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
    let frame = load_frame(left, disp, depth, args.png_scale, args.depth_kind)?;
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
        RefinerOptions {
            precision: args.precision,
            cooperative_tile: context.cooperative_tile,
            ..Default::default()
        },
    )?;
    if let Some(why) = refiner.precision_fallback() {
        eprintln!("warning: --precision f16 runs as f32 here: {why}");
    }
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
