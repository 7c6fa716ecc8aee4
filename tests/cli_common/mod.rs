//! Shared helpers of the CLI tests (tests/cli_*.rs): running the binary, writing small input
//! frames, and checking failures.
//!
//! Every test crate that uses this module compiles all of it, so unused helpers are allowed.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Output;

use dgor_gpu::io::openexr::encode_exr;
use dgor_gpu::io::pfm::encode_pfm;

/// `tests/data/io` of this crate: files written by other tools (python/tools/make_io_fixtures.py).
pub fn data(name: &str) -> PathBuf {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/io")
        .join(name);
    assert!(
        path.is_file(),
        "{} is missing: run python/tools/make_io_fixtures.py",
        path.display()
    );
    path
}

/// `tests/data/formats` of this crate: TIFF, `.npy` and OpenCV calibration files from the real
/// writers (python/tools/make_format_fixtures.py).
pub fn formats(name: &str) -> PathBuf {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/formats")
        .join(name);
    assert!(
        path.is_file(),
        "{} is missing: run python/tools/make_format_fixtures.py",
        path.display()
    );
    path
}

/// The repository root.
pub fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The `dgor-gpu` binary as a command, with stdin closed.
pub fn dgor() -> assert_cmd::Command {
    let mut cmd = assert_cmd::Command::new(env!("CARGO_BIN_EXE_dgor-gpu"));
    // lavapipe's loader warns without it; harmless, but it clutters stderr.
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        cmd.env("XDG_RUNTIME_DIR", std::env::temp_dir());
    }
    cmd.write_stdin(Vec::new());
    cmd
}

/// Runs a command and returns (exit code, stdout, stderr).
pub fn run(cmd: &mut assert_cmd::Command) -> (i32, String, String) {
    let Output {
        status,
        stdout,
        stderr,
    } = cmd.output().expect("the binary starts");
    (
        status.code().unwrap_or(-1),
        String::from_utf8_lossy(&stdout).into_owned(),
        String::from_utf8_lossy(&stderr).into_owned(),
    )
}

/// Asserts a failure: the exit code, exactly one `error:` line containing every needle, no
/// panic.
pub fn assert_fails(cmd: &mut assert_cmd::Command, code: i32, needles: &[&str]) -> String {
    let (got, stdout, stderr) = run(cmd);
    let report = format!("exit {got}\n--- stdout\n{stdout}--- stderr\n{stderr}");
    assert_eq!(got, code, "expected exit code {code}\n{report}");
    assert!(
        !stderr.contains("panicked"),
        "the binary panicked\n{report}"
    );
    let errors: Vec<&str> = stderr.lines().filter(|l| l.starts_with("error:")).collect();
    assert_eq!(errors.len(), 1, "expected one `error:` line\n{report}");
    for needle in needles {
        assert!(
            errors[0].contains(needle),
            "the error line lacks {needle:?}\n{report}"
        );
    }
    stderr
}

/// Files in `dir`, sorted by name.
pub fn listing(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// A small synthetic frame on disk: `left.png` (8-bit RGB), `disp.exr`, `depth.pfm`.
pub struct TestFrame {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// The left image.
    pub left: PathBuf,
    /// The coarse disparity.
    pub disp: PathBuf,
    /// The monocular depth.
    pub depth: PathBuf,
    /// The disparity values written.
    pub disparity: Vec<f32>,
    /// The depth values written.
    pub depth_values: Vec<f32>,
}

/// The disparity of the test frame: 10…20 px, smooth.
pub fn disparity_values(width: usize, height: usize) -> Vec<f32> {
    (0..width * height)
        .map(|i| {
            let (x, y) = ((i % width) as f32, (i / width) as f32);
            10.0 + 10.0 * (x / width as f32) + 2.0 * (y / 7.0).sin()
        })
        .collect()
}

/// Writes the test frame into `dir` with `edit` applied to the disparity first.
pub fn write_frame(
    dir: &Path,
    width: usize,
    height: usize,
    edit: impl FnOnce(&mut Vec<f32>),
) -> TestFrame {
    let left = dir.join("left.png");
    let image = image::RgbImage::from_fn(width as u32, height as u32, |x, y| {
        image::Rgb([(x * 4) as u8, (y * 5) as u8, ((x + y) * 2) as u8])
    });
    image.save(&left).unwrap();
    let mut disparity = disparity_values(width, height);
    edit(&mut disparity);
    let disp = dir.join("disp.exr");
    std::fs::write(&disp, encode_exr(width, height, &disparity).unwrap()).unwrap();
    let depth_values: Vec<f32> = (0..width * height)
        .map(|i| 50.0 + 40.0 * ((i % width) as f32 / width as f32))
        .collect();
    let depth = dir.join("depth.pfm");
    std::fs::write(&depth, encode_pfm(width, height, &depth_values)).unwrap();
    TestFrame {
        width,
        height,
        left,
        disp,
        depth,
        disparity,
        depth_values,
    }
}

/// True when the binary sees an adapter. Without one the GPU tests skip with a message, unless
/// `DGOR_REQUIRE_GPU=1` (CI), in which case they fail.
pub fn gpu_available() -> bool {
    static AVAILABLE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *AVAILABLE.get_or_init(|| {
        let (code, _, stderr) = run(dgor().arg("devices").env_remove("DGOR_ADAPTER"));
        if code == 0 {
            return true;
        }
        if std::env::var("DGOR_REQUIRE_GPU").is_ok_and(|v| v == "1") {
            panic!("DGOR_REQUIRE_GPU=1 but `dgor-gpu devices` failed: {stderr}");
        }
        eprintln!("SKIPPING GPU CLI test: {stderr}");
        false
    })
}
