//! `dgor-gpu refine --left-dir L --disp-dir D --depth-dir Z --out-dir O`: a sequence of frames
//! paired by file stem, one Refiner for all of them, with a progress bar.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use dgor_gpu::io::{extension, write_atomic, OutputFormat};
use dgor_gpu::{Refiner, RefinerOptions};

use crate::args::RefineArgs;
use crate::common::{
    about, check_png_scale, input, load_frame, load_weights, open_device, Failure, EXIT_DEVICE,
};

const LEFT_EXTENSIONS: [&str; 5] = ["png", "jpg", "jpeg", "tif", "tiff"];
const MAP_EXTENSIONS: [&str; 6] = ["exr", "pfm", "tif", "tiff", "npy", "png"];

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

/// One frame of the sequence: its stem and its three input files.
struct SequenceFrame {
    stem: String,
    left: PathBuf,
    disp: PathBuf,
    depth: PathBuf,
}

pub fn refine_sequence(args: &RefineArgs) -> Result<(), Failure> {
    let dir = |d: &Option<PathBuf>| d.clone().expect("clap requires all four folders");
    let out_dir = dir(&args.out_dir);
    check_png_scale(args.png_scale)?;
    let mut frames = pair_frames(
        &dir(&args.left_dir),
        &dir(&args.disp_dir),
        &dir(&args.depth_dir),
    )?;
    std::fs::create_dir_all(&out_dir).map_err(|e| {
        input(format!(
            "{}: cannot create the output folder: {e}",
            out_dir.display()
        ))
    })?;
    let total = frames.len();
    if args.resume {
        frames.retain(|f| !output_of(&out_dir, &f.stem).exists());
    }
    let done_before = total - frames.len();
    if frames.is_empty() {
        eprintln!(
            "all {total} frames are already refined in {}",
            out_dir.display()
        );
        return Ok(());
    }
    let started = Instant::now();
    let frames_with_invalid = refine_all(args, &frames, &out_dir)?;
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

/// `<stem>.refined.exr` in the output folder.
fn output_of(out_dir: &Path, stem: &str) -> PathBuf {
    out_dir.join(format!("{stem}.refined.exr"))
}

/// The frames whose stem has a file in all three folders; warns about disparities without a
/// partner, and fails when no stem has all three.
fn pair_frames(
    left_dir: &Path,
    disp_dir: &Path,
    depth_dir: &Path,
) -> Result<Vec<SequenceFrame>, Failure> {
    let lefts = files_by_stem(left_dir, &LEFT_EXTENSIONS)?;
    let disps = files_by_stem(disp_dir, &MAP_EXTENSIONS)?;
    let depths = files_by_stem(depth_dir, &MAP_EXTENSIONS)?;
    let mut frames = Vec::new();
    let mut unpaired = Vec::new();
    for (stem, disp) in &disps {
        match (lefts.get(stem), depths.get(stem)) {
            (Some(left), Some(depth)) => frames.push(SequenceFrame {
                stem: stem.clone(),
                left: left.clone(),
                disp: disp.clone(),
                depth: depth.clone(),
            }),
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
    Ok(frames)
}

/// Refines every frame with one Refiner behind a progress bar; returns how many frames had
/// invalid pixels.
fn refine_all(
    args: &RefineArgs,
    frames: &[SequenceFrame],
    out_dir: &Path,
) -> Result<usize, Failure> {
    let (weights, _) = load_weights(args.weights.as_deref())?;
    let context = open_device(args.adapter.as_deref())?;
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
    let bar = indicatif::ProgressBar::new(frames.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{bar:32}] {pos}/{len} frames, {per_sec}, eta {eta} {msg}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    let mut frames_with_invalid = 0;
    for f in frames {
        bar.set_message(f.stem.clone());
        let frame = load_frame(&f.left, &f.disp, &f.depth, args.png_scale, args.depth_kind)
            .inspect_err(|_| bar.abandon())?;
        if !frame.warnings.is_empty() {
            frames_with_invalid += 1;
        }
        let refined = refiner.refine(&frame.frame()).map_err(|e| {
            bar.abandon();
            let mut failure = about(&f.disp)(e);
            if failure.code == EXIT_DEVICE {
                failure.message = format!("frame {}: {}", f.stem, failure.message);
            }
            failure
        })?;
        let bytes = OutputFormat::Exr
            .encode(refined.width, refined.height, &refined.refined_disparity)
            .map_err(input)?;
        write_atomic(&output_of(out_dir, &f.stem), &bytes).inspect_err(|_| bar.abandon())?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    Ok(frames_with_invalid)
}
