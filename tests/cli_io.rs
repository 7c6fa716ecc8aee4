//! The CLI reads files written by other tools: OpenEXR from the Python OpenEXR bindings (float
//! and half; ZIP, PIZ and no compression; channels Y and R), PFM from OpenCV and numpy, 16-bit
//! PNG from OpenCV, and left images in PNG, JPEG and TIFF. No GPU needed: maps are read through
//! `dgor-gpu eval`, which scores them against the same pattern.
//!
//! The files are in tests/data/io/, made by python/tools/make_io_fixtures.py; every map holds
//! `1 + 0.25·k` for pixel `k` (row-major, 8×6), exact in f16, f32 and ×256 in u16.
//!
//! The field's other formats are in tests/data/formats/, made by
//! python/tools/make_format_fixtures.py: float TIFF from tifffile and OpenCV, `.npy` from numpy
//! (both byte orders, both memory orders, f32/f64), and the Q matrix from cv2.FileStorage (YAML
//! and XML). Those maps are 5×3 and hold `1 + 0.25·(5·row + col)`.

mod cli_common;

use cli_common::{assert_fails, data, dgor, formats, run};
use dgor_gpu::io::{read_left, read_map, read_q_matrix, Limits, MapFormat, MapOptions};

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

/// The pattern of tests/data/formats: `1 + 0.25·(5·row + col)` on 5×3.
fn formats_pattern() -> Vec<f32> {
    (0..15).map(|k| 1.0 + 0.25 * k as f32).collect()
}

#[test]
fn tiff_maps_from_tifffile_and_opencv_hold_the_pattern() {
    let mut options = MapOptions::default();
    for (file, scale) in [
        ("tiff_f32_tifffile.tif", None),
        ("tiff_f32_be_tifffile.tif", None),
        ("tiff_f32_zlib_tifffile.tif", None),
        ("tiff_f32_tiled_tifffile.tif", None),
        ("tiff_f32_opencv.tif", None),
        ("tiff_f32_lzw_opencv.tif", None),
        ("tiff_f64_tifffile.tif", None),
        ("tiff_f16_tifffile.tif", None),
        ("tiff_u16_x256_tifffile.tif", Some(256.0)),
        ("tiff_u8_x4_tifffile.tif", Some(4.0)),
    ] {
        options.png_scale = scale;
        let map = read_map(&formats(file), &options).unwrap_or_else(|e| panic!("{file}: {e}"));
        assert_eq!(
            (map.width, map.height, map.format),
            (5, 3, MapFormat::Tiff),
            "{file}"
        );
        // Every pattern value is exact in each sample type, so the values are equal.
        assert_eq!(map.values, formats_pattern(), "{file}");
    }
}

#[test]
fn npy_maps_from_numpy_hold_the_pattern() {
    let mut files: Vec<String> = Vec::new();
    for dtype in ["f4", "f8"] {
        for order in ["le", "be"] {
            for layout in ["c", "f"] {
                files.push(format!("npy_{dtype}_{order}_{layout}.npy"));
            }
        }
    }
    files.extend(["npy_f4_hw1.npy", "npy_f4_v2.npy", "npy_f4_v3.npy"].map(String::from));
    for file in &files {
        let map = read_map(&formats(file), &MapOptions::default())
            .unwrap_or_else(|e| panic!("{file}: {e}"));
        assert_eq!(
            (map.width, map.height, map.format),
            (5, 3, MapFormat::Npy),
            "{file}"
        );
        assert_eq!(map.values, formats_pattern(), "{file}");
    }
}

/// The CLI reads them too: each scored against the `.npy` pattern has an EPE of exactly 0.
#[test]
fn eval_reads_tiff_and_npy_maps() {
    for (file, scale) in [
        ("tiff_f32_opencv.tif", None),
        ("tiff_u16_x256_tifffile.tif", Some("256")),
        ("npy_f8_be_f.npy", None),
    ] {
        let mut cmd = dgor();
        cmd.args(["eval", "--json", "--pred"])
            .arg(formats(file))
            .arg("--gt")
            .arg(formats("npy_f4_le_c.npy"));
        if let Some(s) = scale {
            cmd.args(["--png-scale", s]);
        }
        let (code, stdout, stderr) = run(&mut cmd);
        assert_eq!(code, 0, "{file}: eval failed: {stderr}");
        let report: serde_json::Value = serde_json::from_str(&stdout).unwrap();
        let all = &report["results"]["pred"]["all"];
        assert_eq!(all["evaluated"], 15, "{file}: {all}");
        assert_eq!(all["epe_px"].as_f64(), Some(0.0), "{file}: {all}");
    }
}

/// Files a map reader must refuse: one `error:` line naming the file and what it holds.
#[test]
fn unsupported_tiff_and_npy_maps_are_refused_by_content() {
    for (file, reason) in [
        (
            "tiff_rgb_f32_tifffile.tif",
            "must have one channel; this one is RGB",
        ),
        ("tiff_i16_tifffile.tif", "16-bit signed integers"),
        ("tiff_u16_x256_tifffile.tif", "needs a scale"),
        (
            "tiff_huge_header.tif",
            "300000×300000, larger than the limit",
        ),
        ("npy_i4.npy", "this one is '<i4' (int32)"),
        ("npy_stack.npy", "shaped (2, 3, 5)"),
        (
            "npy_huge_header.npy",
            "300000×300000, larger than the limit",
        ),
    ] {
        let path = formats(file);
        assert_fails(
            dgor()
                .args(["eval", "--pred"])
                .arg(&path)
                .arg("--gt")
                .arg(formats("npy_f4_le_c.npy")),
            2,
            &[&path.display().to_string(), reason],
        );
    }
}

#[test]
fn q_matrices_from_cv2_file_storage_equal_the_bare_numbers() {
    let expected = read_q_matrix(&formats("q_bare.txt")).unwrap();
    assert_eq!(
        expected[3][2],
        1.0 / 4.4,
        "q_bare.txt holds f = 500, B = 4.4"
    );
    for file in ["q_opencv.yml", "q_opencv.xml"] {
        let q = read_q_matrix(&formats(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
        assert_eq!(q, expected, "{file}");
    }
    // No node named Q: the only 4×4 matrix, stored as float32.
    let as_f32 = |q: [[f64; 4]; 4]| q.map(|row| row.map(|v| v as f32));
    for file in ["q_unnamed_f32.yml", "q_unnamed_f32.xml"] {
        let q = read_q_matrix(&formats(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
        assert_eq!(as_f32(q), as_f32(expected), "{file}");
    }
    let err = read_q_matrix(&formats("q_ambiguous.yml"))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("q_ambiguous.yml") && err.contains("2 4×4 matrices") && err.contains("A, B"),
        "{err}"
    );
}
