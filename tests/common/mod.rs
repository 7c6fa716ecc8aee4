//! Shared helpers for the golden-fixture tests (CPU reference and GPU engine).
//!
//! The fixtures are produced by `python -m dgornet.fixtures` (docs/MODEL.md §8):
//! `tests/fixtures/weights.safetensors` and one `case_<name>.safetensors` per frame, all
//! tensors F32, metadata `depth_kind` = `depth` | `inverse`.
//!
//! Every test crate that uses this module compiles all of it, so unused helpers are allowed.
#![allow(dead_code)]

pub mod random_frame;

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

use dgor_gpu::{DepthKind, Frame};
use safetensors::tensor::Dtype;
use safetensors::SafeTensors;

/// The intermediates of docs/MODEL.md §8 that a case file stores besides its inputs, in the
/// order the network produces them.
pub const INTERMEDIATES: [&str; 20] = [
    "mu_s",
    "mu_d",
    "image_normalized",
    "position_map",
    "s",
    "d",
    "mask_logit",
    "mask",
    "stereo_weight",
    "drm_pre",
    "drm_low",
    "drm_post",
    "drm_up",
    "scale",
    "shift",
    "refined_inverse_depth_normalized",
    "refined_disparity_normalized",
    "refined_disparity",
    "occlusion",
    "refined_inverse_depth",
];

/// The environment variable that points the test binaries at a copy of `tests/fixtures`
/// (scripts/device-check.sh runs them on a machine without this source tree).
pub const FIXTURES_DIR_ENV: &str = "DGOR_FIXTURES_DIR";

/// `tests/fixtures` of this crate, or `$DGOR_FIXTURES_DIR` where it is set.
pub fn fixtures_dir() -> PathBuf {
    match std::env::var_os(FIXTURES_DIR_ENV) {
        Some(dir) if !dir.is_empty() => PathBuf::from(dir),
        _ => Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests")
            .join("fixtures"),
    }
}

/// `tests/fixtures/weights.safetensors`; panics (never skips) when it is missing.
pub fn weights_path() -> PathBuf {
    let path = fixtures_dir().join("weights.safetensors");
    assert!(
        path.is_file(),
        "{} is missing: generate the fixtures with `python -m dgornet.fixtures --out tests/fixtures`",
        path.display()
    );
    path
}

/// The tensors of `weights.safetensors` read as a format-version-2 checkpoint with
/// `dgornet.depth_alignment = "robust-affine"` (MODEL.md §2 step 3b): the metadata is
/// rewritten in memory, as `python -m dgornet.fixtures` does when it computes the
/// `aligned_*` cases.
pub fn aligned_weights() -> dgor_gpu::Weights {
    rewritten_weights(&[
        ("dgornet.version", "2"),
        ("dgornet.depth_alignment", "robust-affine"),
    ])
}

/// The tensors of `weights.safetensors` read as a format-version-3 checkpoint that aligns the
/// depth and the fill (MODEL.md §2 step 3b, §4.4), for the `filled_*` cases.
pub fn filled_weights() -> dgor_gpu::Weights {
    rewritten_weights(&[
        ("dgornet.version", "3"),
        ("dgornet.depth_alignment", "robust-affine"),
        ("dgornet.fill_alignment", "trusted-dense"),
    ])
}

/// `weights.safetensors` with `metadata` set in its header, in memory.
fn rewritten_weights(keys: &[(&str, &str)]) -> dgor_gpu::Weights {
    let path = weights_path();
    let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let (_, header) = SafeTensors::read_metadata(&bytes).expect("fixture header");
    let mut metadata = header.metadata().clone().unwrap_or_default();
    for (key, value) in keys {
        metadata.insert((*key).into(), (*value).into());
    }
    let tensors = SafeTensors::deserialize(&bytes).expect("fixture tensors");
    let list = tensors.tensors();
    let rewritten =
        safetensors::serialize(list.iter().map(|(n, v)| (n.as_str(), v)), Some(metadata))
            .expect("serialize");
    dgor_gpu::Weights::from_bytes(&rewritten).expect("rewritten fixture weights load")
}

/// The three fixture sets: (name, weights, its cases, the extra tensors its cases store). The
/// cases of the depth-aligning weights are `aligned_*.safetensors` and store the fit; those of
/// the fill-aligning ones `filled_*.safetensors`, with both fits.
pub fn fixture_sets(
    min_cases: usize,
) -> Vec<(
    &'static str,
    dgor_gpu::Weights,
    Vec<PathBuf>,
    &'static [&'static str],
)> {
    let path = weights_path();
    let plain = dgor_gpu::Weights::from_file(&path)
        .unwrap_or_else(|e| panic!("loading {}: {e}", path.display()));
    vec![
        ("weights.safetensors", plain, case_paths(min_cases), &[]),
        (
            "weights.safetensors as version 2, depth alignment on",
            aligned_weights(),
            prefixed_case_paths("aligned_", min_cases),
            &["depth_alignment"],
        ),
        (
            "weights.safetensors as version 3, depth and fill alignment on",
            filled_weights(),
            prefixed_case_paths("filled_", min_cases),
            &["depth_alignment", "fill_alignment"],
        ),
    ]
}

/// Every `tests/fixtures/case_*.safetensors`, sorted; panics when there are fewer than
/// `min_cases` (the golden tests never skip silently).
pub fn case_paths(min_cases: usize) -> Vec<PathBuf> {
    prefixed_case_paths("case_", min_cases)
}

/// Every `tests/fixtures/<prefix>*.safetensors`, sorted; panics when there are fewer than
/// `min_cases`.
pub fn prefixed_case_paths(prefix: &str, min_cases: usize) -> Vec<PathBuf> {
    let dir = fixtures_dir();
    let mut paths: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("cannot list {}: {e}", dir.display()))
        .map(|entry| entry.expect("readable directory entry").path())
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with(prefix) && n.ends_with(".safetensors"))
        })
        .collect();
    paths.sort();
    assert!(
        paths.len() >= min_cases,
        "expected at least {min_cases} {prefix}*.safetensors in {}, found {}",
        dir.display(),
        paths.len()
    );
    paths
}

/// One tensor of a case file, converted to f32, row-major.
#[derive(Clone, Debug)]
pub struct Array {
    /// The stored shape.
    pub shape: Vec<usize>,
    /// `shape.iter().product()` values.
    pub data: Vec<f32>,
}

/// One golden case: its tensors by name and its metadata.
#[derive(Clone, Debug)]
pub struct Case {
    /// `13x7` for `case_13x7.safetensors`.
    pub name: String,
    /// The file.
    pub path: PathBuf,
    /// Every tensor in the file.
    pub tensors: BTreeMap<String, Array>,
    /// The file's metadata.
    pub metadata: BTreeMap<String, String>,
}

impl Case {
    /// Reads a case file; every tensor must be F32.
    pub fn load(path: &Path) -> Self {
        let bytes =
            std::fs::read(path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
        let (_, header) = SafeTensors::read_metadata(&bytes)
            .unwrap_or_else(|e| panic!("{}: bad safetensors header: {e}", path.display()));
        let metadata = header
            .metadata()
            .as_ref()
            .map(|m| m.iter().map(|(k, v)| (k.clone(), v.clone())).collect())
            .unwrap_or_default();
        let st = SafeTensors::deserialize(&bytes)
            .unwrap_or_else(|e| panic!("{}: bad safetensors file: {e}", path.display()));
        let mut tensors = BTreeMap::new();
        for (name, view) in st.tensors() {
            assert_eq!(
                view.dtype(),
                Dtype::F32,
                "{}: tensor `{name}` must be F32",
                path.display()
            );
            let data = view
                .data()
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect();
            tensors.insert(
                name,
                Array {
                    shape: view.shape().to_vec(),
                    data,
                },
            );
        }
        let name = path
            .file_stem()
            .and_then(|s| s.to_str())
            .map(|s| s.strip_prefix("case_").unwrap_or(s))
            .unwrap_or("?")
            .to_string();
        Self {
            name,
            path: path.to_path_buf(),
            tensors,
            metadata,
        }
    }

    /// A tensor by name; panics naming the file when it is absent.
    pub fn get(&self, name: &str) -> &Array {
        self.tensors
            .get(name)
            .unwrap_or_else(|| panic!("{}: missing tensor `{name}`", self.path.display()))
    }

    /// `(height, width)` from the `disparity` tensor `[H, W]`.
    pub fn size(&self) -> (usize, usize) {
        let shape = &self.get("disparity").shape;
        assert_eq!(
            shape.len(),
            2,
            "{}: disparity must be [H, W]",
            self.path.display()
        );
        (shape[0], shape[1])
    }

    /// The metadata `depth_kind`: `depth` → [`DepthKind::Depth`], `inverse` →
    /// [`DepthKind::InverseDepth`].
    pub fn depth_kind(&self) -> DepthKind {
        match self.metadata.get("depth_kind").map(String::as_str) {
            Some("depth") => DepthKind::Depth,
            Some("inverse") => DepthKind::InverseDepth,
            other => panic!(
                "{}: metadata depth_kind must be \"depth\" or \"inverse\", got {other:?}",
                self.path.display()
            ),
        }
    }

    /// The input frame built from `rgb [H, W, 3]`, `disparity [H, W]`, `depth [H, W]`.
    pub fn frame(&self) -> Frame<'_> {
        let (h, w) = self.size();
        let rgb = self.get("rgb");
        let depth = self.get("depth");
        assert_eq!(rgb.shape, [h, w, 3], "{}: rgb shape", self.path.display());
        assert_eq!(depth.shape, [h, w], "{}: depth shape", self.path.display());
        Frame {
            width: w,
            height: h,
            rgb: &rgb.data,
            disparity: &self.get("disparity").data,
            depth: &depth.data,
            depth_kind: self.depth_kind(),
        }
    }
}

/// The result of comparing one tensor.
#[derive(Clone, Debug)]
pub struct Comparison {
    /// The tensor's name.
    pub name: String,
    /// Max |ours − golden| over all elements (NaN anywhere makes it infinite).
    pub max_abs_error: f64,
    /// Flat index of the worst element.
    pub worst_index: usize,
    /// Our value there.
    pub ours: f32,
    /// The golden value there.
    pub golden: f32,
}

/// The three outputs of `out` against `case`'s golden tensors at the engine's tolerances (≤ 1e-3
/// px on refined disparity and refined inverse depth, ≤ 1e-4 on occlusion): a report line that
/// starts with `what`, and one entry in `failures` per output over its tolerance.
#[allow(dead_code)]
pub fn check_golden_outputs(
    case: &Case,
    out: &dgor_gpu::Refined,
    what: &str,
    failures: &mut Vec<String>,
) -> String {
    let mut line = format!("{what} golden {}:", case.name);
    for (name, ours, tol) in [
        ("refined_disparity", &out.refined_disparity, 1e-3),
        ("occlusion", &out.occlusion, 1e-4),
        ("refined_inverse_depth", &out.refined_inverse_depth, 1e-3),
    ] {
        let c = compare(case, name, None, ours).expect("comparable");
        line += &format!(" {name} {:.2e}", c.max_abs_error);
        if c.max_abs_error > tol {
            failures.push(format!("{what} {}: {c:?} > {tol:e}", case.name));
        }
    }
    line
}

/// Compares `ours` against the golden tensor, checking element counts and, when `shape` is
/// given, the golden shape too. Non-finite values count as an infinite error.
pub fn compare(
    case: &Case,
    name: &str,
    shape: Option<&[usize]>,
    ours: &[f32],
) -> Result<Comparison, String> {
    let golden = case.get(name);
    if let Some(shape) = shape {
        if golden.shape != shape {
            return Err(format!(
                "{name}: golden shape {:?}, ours {:?}",
                golden.shape, shape
            ));
        }
    }
    if golden.data.len() != ours.len() {
        return Err(format!(
            "{name}: golden has {} values, ours {}",
            golden.data.len(),
            ours.len()
        ));
    }
    let mut worst = Comparison {
        name: name.to_string(),
        max_abs_error: 0.0,
        worst_index: 0,
        ours: ours.first().copied().unwrap_or(0.0),
        golden: golden.data.first().copied().unwrap_or(0.0),
    };
    for (i, (&a, &b)) in ours.iter().zip(&golden.data).enumerate() {
        let e = if a.is_finite() && b.is_finite() {
            (a as f64 - b as f64).abs()
        } else {
            f64::INFINITY
        };
        if e > worst.max_abs_error {
            worst = Comparison {
                name: name.to_string(),
                max_abs_error: e,
                worst_index: i,
                ours: a,
                golden: b,
            };
        }
    }
    Ok(worst)
}

/// Writes a line straight to the process's stderr, bypassing libtest's output capture, so
/// that it shows with a plain `cargo test` even when the test passes.
pub fn report(line: &str) {
    let mut err = std::io::stderr().lock();
    let _ = writeln!(err, "{line}");
}

/// The test device, created once per test binary: lavapipe in CI, any Vulkan adapter locally.
///
/// Without an adapter the GPU tests skip with a message, unless `DGOR_REQUIRE_GPU=1` (CI), in
/// which case they fail.
#[allow(dead_code)]
pub fn gpu() -> Option<&'static dgor_gpu::gpu::GpuContext> {
    static CONTEXT: std::sync::OnceLock<Option<dgor_gpu::gpu::GpuContext>> =
        std::sync::OnceLock::new();
    CONTEXT
        .get_or_init(|| {
            match dgor_gpu::gpu::create_device(&dgor_gpu::gpu::AdapterSelection::Auto) {
                Ok(ctx) => {
                    report(&format!(
                        "GPU tests on adapter: {} ({:?}, {})",
                        ctx.info.name, ctx.info.device_type, ctx.info.driver_info
                    ));
                    Some(ctx)
                }
                Err(e) => {
                    if std::env::var("DGOR_REQUIRE_GPU").is_ok_and(|v| v == "1") {
                        panic!("DGOR_REQUIRE_GPU=1 but no GPU: {e}");
                    }
                    report(&format!("SKIPPING GPU test: {e}"));
                    None
                }
            }
        })
        .as_ref()
}
