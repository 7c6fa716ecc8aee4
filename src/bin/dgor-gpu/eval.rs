//! `dgor-gpu eval`: EPE, Bad3 and depth RMSE of a disparity (and a coarse one beside it) against
//! ground truth, over the whole frame, inside a mask, and over the left-right-consistent and
//! inconsistent stereo pixels; as a table or as JSON.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use dgor_gpu::io::map::InvalidCounts;
use dgor_gpu::io::{read_map, read_mask, read_nonzero_mask, Limits, Map, MapOptions};
use dgor_gpu::metrics::{evaluate, Calibration, Metrics, BAD_THRESHOLD_PX};
use serde::Serialize;

use crate::args::EvalArgs;
use crate::common::{about, check_png_scale, input, Failure};

/// One flag per pixel: is it in the region.
type Mask = Vec<bool>;

/// A set of pixels the metrics are computed over.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Region {
    /// Every pixel with valid ground truth.
    All,
    /// Inside `--mask`.
    Mask,
    /// Where `--lrc-mask` is non-zero.
    LrcConsistent,
    /// Where `--lrc-mask` is zero.
    LrcInconsistent,
}

impl Region {
    /// The key in the JSON report.
    fn key(self) -> &'static str {
        match self {
            Self::All => "all",
            Self::Mask => "mask",
            Self::LrcConsistent => "lrc_consistent",
            Self::LrcInconsistent => "lrc_inconsistent",
        }
    }

    /// The name in the table's region column (at most 6 characters).
    fn column(self) -> &'static str {
        match self {
            Self::All => "all",
            Self::Mask => "mask",
            Self::LrcConsistent => "lrc",
            Self::LrcInconsistent => "no-lrc",
        }
    }
}

/// One region's metrics as reported: the library's [`Metrics`] plus the derived counts.
#[derive(Serialize)]
struct RegionReport {
    #[serde(flatten)]
    metrics: Metrics,
    scored: usize,
    density_percent: Option<f64>,
}

impl From<Metrics> for RegionReport {
    fn from(metrics: Metrics) -> Self {
        Self {
            metrics,
            scored: metrics.scored(),
            density_percent: metrics.density_percent(),
        }
    }
}

/// The `--json` output.
#[derive(Serialize)]
struct EvalReport {
    pred: String,
    gt: String,
    mask: Option<String>,
    lrc_mask: Option<String>,
    coarse: Option<String>,
    calibration: Option<Calibration>,
    bad_threshold_px: f64,
    /// Map name (`pred`, `coarse`) → region key → metrics.
    results: BTreeMap<&'static str, BTreeMap<&'static str, RegionReport>>,
}

/// The metrics of one scored map, region by region in the order of [`regions`].
struct Scored {
    name: &'static str,
    regions: Vec<(Region, Metrics)>,
}

pub fn eval(args: &EvalArgs) -> Result<(), Failure> {
    check_png_scale(args.png_scale)?;
    let calibration = calibration(args)?;
    let options = MapOptions {
        png_scale: args.png_scale,
        limits: Limits::default(),
    };
    let gt = read_map(&args.gt, &options)?;
    let counts = InvalidCounts::of(&gt.values);
    if counts.invalid() == counts.total {
        return Err(input(format!(
            "{}: no valid ground-truth pixel: all {} are NaN, infinite or ≤ 0",
            args.gt.display(),
            counts.total
        )));
    }
    let regions = regions(args, &gt, &options.limits)?;
    let mut maps: Vec<(&'static str, &Path)> = vec![("pred", &args.pred)];
    if let Some(coarse) = &args.coarse {
        maps.push(("coarse", coarse));
    }
    let mut results = Vec::new();
    for (name, path) in maps {
        let map = read_map(path, &options)?;
        same_size(args, &gt, path, map.width, map.height)?;
        let mut scored = Scored {
            name,
            regions: Vec::new(),
        };
        for (region, mask) in &regions {
            let metrics = evaluate(&map.values, &gt.values, mask.as_deref(), calibration)
                .map_err(about(path))?;
            scored.regions.push((*region, metrics));
        }
        results.push(scored);
    }
    if args.json {
        print_json(args, calibration, results)
    } else {
        print_table(&results, calibration.is_some());
        Ok(())
    }
}

/// `--focal` and `--baseline`, checked.
fn calibration(args: &EvalArgs) -> Result<Option<Calibration>, Failure> {
    match (args.focal, args.baseline) {
        (Some(focal), Some(baseline)) => {
            if !(focal.is_finite() && focal > 0.0 && baseline.is_finite() && baseline > 0.0) {
                return Err(input(format!(
                    "--focal {focal} --baseline {baseline}: both must be positive numbers"
                )));
            }
            Ok(Some(Calibration {
                focal_px: focal,
                baseline_mm: baseline,
            }))
        }
        _ => Ok(None),
    }
}

fn same_size(
    args: &EvalArgs,
    gt: &Map,
    path: &Path,
    width: usize,
    height: usize,
) -> Result<(), Failure> {
    if (width, height) == (gt.width, gt.height) {
        return Ok(());
    }
    Err(input(format!(
        "{}: size mismatch: it is {width}×{height} but the ground truth {} is {}×{}",
        path.display(),
        args.gt.display(),
        gt.width,
        gt.height
    )))
}

/// The regions to score, each with its pixel mask (`None`: every pixel).
fn regions(
    args: &EvalArgs,
    gt: &Map,
    limits: &Limits,
) -> Result<Vec<(Region, Option<Mask>)>, Failure> {
    let mut regions = vec![(Region::All, None)];
    if let Some(path) = &args.mask {
        let (width, height, inside) = read_mask(path, limits)?;
        same_size(args, gt, path, width, height)?;
        regions.push((Region::Mask, Some(inside)));
    }
    if let Some(path) = &args.lrc_mask {
        let (width, height, consistent) = read_nonzero_mask(path, limits)?;
        same_size(args, gt, path, width, height)?;
        let inconsistent = consistent.iter().map(|c| !c).collect();
        regions.push((Region::LrcConsistent, Some(consistent)));
        regions.push((Region::LrcInconsistent, Some(inconsistent)));
    }
    Ok(regions)
}

fn print_json(
    args: &EvalArgs,
    calibration: Option<Calibration>,
    results: Vec<Scored>,
) -> Result<(), Failure> {
    let shown = |path: &Option<PathBuf>| path.as_ref().map(|p| p.display().to_string());
    let report = EvalReport {
        pred: args.pred.display().to_string(),
        gt: args.gt.display().to_string(),
        mask: shown(&args.mask),
        lrc_mask: shown(&args.lrc_mask),
        coarse: shown(&args.coarse),
        calibration,
        bad_threshold_px: BAD_THRESHOLD_PX,
        results: results
            .into_iter()
            .map(|scored| {
                let regions = scored
                    .regions
                    .into_iter()
                    .map(|(region, metrics)| (region.key(), metrics.into()))
                    .collect();
                (scored.name, regions)
            })
            .collect(),
    };
    println!("{}", serde_json::to_string_pretty(&report).map_err(input)?);
    Ok(())
}

fn print_table(results: &[Scored], calibrated: bool) {
    let number = |value: Option<f64>, digits: usize| match value {
        Some(v) => format!("{v:.digits$}"),
        None => "-".into(),
    };
    println!(
        "{:<8} {:<6} {:>10} {:>8} {:>10} {:>9} {:>10}",
        "map", "region", "evaluated", "density", "EPE (px)", "Bad3 (%)", "RMSE (mm)"
    );
    for scored in results {
        for (region, m) in &scored.regions {
            println!(
                "{:<8} {:<6} {:>10} {:>8} {:>10} {:>9} {:>10}",
                scored.name,
                region.column(),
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
    if !calibrated {
        println!("(depth RMSE needs --focal and --baseline)");
    }
}
