//! The CLI reads files written by other tools: OpenEXR from the Python OpenEXR bindings (float
//! and half; ZIP, PIZ and no compression; channels Y and R), PFM from OpenCV and numpy, 16-bit
//! PNG from OpenCV, and left images in PNG, JPEG and TIFF. No GPU needed: maps are read through
//! `dgor-gpu eval`, which scores them against the same pattern.
//!
//! The files are in tests/data/io/, made by python/tools/make_io_fixtures.py; every map holds
//! `1 + 0.25·k` for pixel `k` (row-major, 8×6), exact in f16, f32 and ×256 in u16.

mod cli_common;

use cli_common::{data, dgor, run};
use dgor_gpu::io::{read_left, read_map, Limits, MapOptions};

const W: usize = 8;
const H: usize = 6;

fn pattern() -> Vec<f32> {
    (0..W * H).map(|k| 1.0 + 0.25 * k as f32).collect()
}

/// `eval --json` of `file` against the pattern, as parsed JSON.
fn eval_against_pattern(file: &str) -> serde_json::Value {
    let (code, stdout, stderr) = run(dgor()
        .args(["eval", "--json", "--png-scale", "256"])
        .arg("--pred")
        .arg(data(file))
        .arg("--gt")
        .arg(data("pattern_numpy_be.pfm")));
    assert_eq!(code, 0, "{file}: eval failed: {stderr}");
    serde_json::from_str(&stdout).unwrap_or_else(|e| panic!("{file}: bad JSON ({e}): {stdout}"))
}

#[test]
fn exr_pfm_and_png_from_other_writers_hold_the_pattern() {
    let files = [
        "float_none_Y.exr",
        "float_zip_Y.exr",
        "float_piz_Y.exr",
        "float_piz_R.exr",
        "half_none_R.exr",
        "half_zip_R.exr",
        "half_piz_R.exr",
        "half_zip_Y.exr",
        "single_channel_named_foo.exr",
        "pattern_opencv.pfm",
        "pattern_numpy_rgb.pfm",
        "pattern_x256.png",
    ];
    for file in files {
        let report = eval_against_pattern(file);
        let all = &report["results"]["pred"]["all"];
        assert_eq!(all["evaluated"], 48, "{file}: {all}");
        assert_eq!(all["scored"], 48, "{file}: {all}");
        let epe = all["epe_px"].as_f64().unwrap();
        // Every pattern value is exact in each format, so the error is exactly zero.
        assert_eq!(
            epe, 0.0,
            "{file}: EPE {epe} against the pattern, expected 0"
        );
    }
}

#[test]
fn exact_values_and_channel_choice_through_the_library() {
    let options = MapOptions {
        png_scale: Some(256.0),
        limits: Limits::default(),
    };
    for (file, channel) in [
        ("float_zip_Y.exr", Some("Y")),
        ("half_piz_R.exr", Some("R")),
        ("single_channel_named_foo.exr", Some("foo")),
        ("pattern_opencv.pfm", None),
        ("pattern_x256.png", None),
    ] {
        let map = read_map(&data(file), &options).unwrap();
        assert_eq!((map.width, map.height), (W, H), "{file}");
        assert_eq!(map.channel.as_deref(), channel, "{file}");
        assert_eq!(
            map.values,
            pattern(),
            "{file}: values differ from the pattern"
        );
    }
}

/// The left images hold red = 30x, green = 40y, blue = 200 (8-bit codes), or for the grey one
/// 8000x + 100y (16-bit).
#[test]
fn left_images_in_every_layout_decode_to_rgb_in_0_1() {
    let limits = Limits::default();
    let rgb8 = |x: usize, y: usize| [30.0 * x as f32, 40.0 * y as f32, 200.0].map(|c| c / 255.0);
    for (file, tolerance) in [
        ("left_rgb8.png", 1e-6),
        ("left_rgba8.png", 1e-6),
        ("left_rgb16.tif", 1e-6),
        // JPEG is lossy: OpenCV's 4:2:0 chroma subsampling on an 8×6 colour ramp costs up to
        // ~21 codes.
        ("left.jpg", 32.0 / 255.0),
    ] {
        let image = read_left(&data(file), &limits).unwrap();
        assert_eq!((image.width, image.height), (W, H), "{file}");
        let mut worst = 0.0f32;
        for y in 0..H {
            for x in 0..W {
                let got = &image.rgb[(y * W + x) * 3..][..3];
                for (g, want) in got.iter().zip(rgb8(x, y)) {
                    worst = worst.max((g - want).abs());
                }
            }
        }
        assert!(worst <= tolerance, "{file}: max|err| {worst} > {tolerance}");
    }
    let grey = read_left(&data("left_grey16.png"), &limits).unwrap();
    for y in 0..H {
        for x in 0..W {
            let want = (8000 * x + 100 * y) as f32 / 65535.0;
            let got = &grey.rgb[(y * W + x) * 3..][..3];
            assert!(
                got.iter().all(|g| (g - want).abs() < 1e-6),
                "grey16 at ({x},{y}): {got:?}, want {want} in all three channels"
            );
        }
    }
}

#[test]
fn eval_reports_a_table_with_mask_coarse_and_depth_rmse() {
    // Pred = pattern, coarse = pattern ×2 (half_*_R's G channel is not read: R is).
    let (code, stdout, stderr) = run(dgor()
        .arg("eval")
        .arg("--pred")
        .arg(data("float_zip_Y.exr"))
        .arg("--gt")
        .arg(data("pattern_opencv.pfm"))
        .arg("--coarse")
        .arg(data("half_zip_R.exr"))
        .arg("--mask")
        .arg(data("left_grey16.png"))
        .args(["--focal", "100", "--baseline", "4"]));
    assert_eq!(code, 0, "{stderr}");
    for needle in [
        "EPE (px)",
        "Bad3 (%)",
        "RMSE (mm)",
        "pred",
        "coarse",
        "mask",
    ] {
        assert!(stdout.contains(needle), "table lacks {needle:?}:\n{stdout}");
    }
    // The grey image is 0 only at (0, 0), so the mask holds 47 pixels.
    assert!(
        stdout.contains(" 47 "),
        "mask row should count 47 pixels:\n{stdout}"
    );
}
