//! `dgor-gpu refine` end to end on the GPU (lavapipe in CI): every output written and equal to
//! the CPU reference, the input formats other tools write, sequences with `--continue`, and the
//! README's sample command. Frames are tiny so that the few GPU runs stay fast.
//!
//! Tolerances, as in tests/gpu_vs_cpu.rs: ≤ 1e-3 px on refined disparity and inverse depth;
//! occlusion in an 8-bit PNG within one code of the rounded reference.

mod cli_common;

use std::path::Path;

use cli_common::{data, dgor, formats, gpu_available, listing, root, run, write_frame};
use dgor_gpu::default_weights::default_weights;
use dgor_gpu::io::{read_left, read_map, Limits, MapOptions};
use dgor_gpu::{cpu, DepthKind, Frame, Refined};

fn map(path: &Path, png_scale: Option<f32>) -> Vec<f32> {
    read_map(
        path,
        &MapOptions {
            png_scale,
            limits: Limits::default(),
        },
    )
    .unwrap_or_else(|e| panic!("{e}"))
    .values
}

/// The CPU reference on the inputs as the CLI reads them.
fn reference(left: &Path, disp: &[f32], depth: &[f32], depth_kind: DepthKind) -> Refined {
    let image = read_left(left, &Limits::default()).unwrap();
    let frame = Frame {
        width: image.width,
        height: image.height,
        rgb: &image.rgb,
        disparity: disp,
        depth,
        depth_kind,
    };
    cpu::refine(&default_weights().unwrap(), &frame).unwrap()
}

fn max_abs_error(ours: &[f32], reference: &[f32]) -> f64 {
    assert_eq!(ours.len(), reference.len());
    ours.iter()
        .zip(reference)
        .map(|(a, b)| {
            if a.is_finite() && b.is_finite() {
                (*a as f64 - *b as f64).abs()
            } else {
                f64::INFINITY
            }
        })
        .fold(0.0, f64::max)
}

#[test]
fn refine_writes_every_output_equal_to_the_cpu_reference() {
    if !gpu_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (64, 48);
    // 3 NaN, 2 infinite, 4 ≤ 0: a warning with the counts, not an error.
    let frame = write_frame(dir.path(), w, h, |d| {
        for (i, v) in [
            f32::NAN,
            f32::NAN,
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            0.0,
            -1.0,
            -0.5,
            -20.0,
        ]
        .into_iter()
        .enumerate()
        {
            d[i * 97] = v;
        }
    });
    let out = dir.path().join("out");
    std::fs::create_dir(&out).unwrap();
    let (code, stdout, stderr) = run(dgor()
        .arg("refine")
        .arg(&frame.left)
        .arg(&frame.disp)
        .arg(&frame.depth)
        .arg("-o")
        .arg(out.join("refined.pfm"))
        .arg("--occlusion")
        .arg(out.join("occlusion.png"))
        .arg("--inverse-depth")
        .arg(out.join("inverse.exr"))
        .arg("--preview")
        .arg(out.join("preview.png")));
    assert_eq!(code, 0, "stdout:\n{stdout}\nstderr:\n{stderr}");
    assert!(
        stderr.contains("9 of 3072 disparity pixels are invalid (3 NaN, 2 infinite, 4 ≤ 0)"),
        "stderr lacks the invalid-pixel warning:\n{stderr}"
    );
    // The embedded default weights are trained, so no placeholder notice.
    assert!(!stderr.contains("PLACEHOLDER"), "{stderr}");
    assert_eq!(
        listing(&out),
        ["inverse.exr", "occlusion.png", "preview.png", "refined.pfm"],
        "exactly the four outputs, no temporary files"
    );

    let expected = reference(
        &frame.left,
        &frame.disparity,
        &frame.depth_values,
        DepthKind::Depth,
    );
    let refined = map(&out.join("refined.pfm"), None);
    let e = max_abs_error(&refined, &expected.refined_disparity);
    assert!(e <= 1e-3, "refined disparity max|err| {e:e} > 1e-3 px");
    let inverse = map(&out.join("inverse.exr"), None);
    let e = max_abs_error(&inverse, &expected.refined_inverse_depth);
    assert!(e <= 1e-3, "refined inverse depth max|err| {e:e} > 1e-3 px");
    let occlusion = image::open(out.join("occlusion.png")).unwrap();
    assert_eq!(occlusion.color(), image::ColorType::L8);
    let codes = occlusion.to_luma8().into_raw();
    let worst = codes
        .iter()
        .zip(&expected.occlusion)
        .map(|(&c, &o)| (c as f32 - o * 255.0).abs())
        .fold(0.0f32, f32::max);
    assert!(worst <= 1.0, "occlusion PNG differs by {worst} codes > 1");
    let preview = image::open(out.join("preview.png")).unwrap();
    // Four 160-pixel panels (the 64-pixel frame is scaled up) and five 12-pixel margins.
    assert_eq!(preview.width(), 4 * 160 + 5 * 12);
}

#[test]
fn refine_reads_kitti_png_tiff_and_half_exr_and_writes_beside_disp() {
    if !gpu_available() {
        return;
    }
    // Copies, so the default output lands in a temporary folder, not tests/data.
    let dir = tempfile::tempdir().unwrap();
    let copy = |name: &str| {
        let to = dir.path().join(name);
        std::fs::copy(data(name), &to).unwrap();
        to
    };
    let (left, disp, depth) = (
        copy("left_rgb16.tif"),
        copy("pattern_x256.png"),
        copy("half_zip_R.exr"),
    );
    let (code, stdout, stderr) = run(dgor()
        .arg("refine")
        .arg(&left)
        .arg(&disp)
        .arg(&depth)
        .args(["--png-scale", "256", "--depth-kind", "inverse"]));
    assert_eq!(code, 0, "stdout:\n{stdout}\nstderr:\n{stderr}");
    let out = dir.path().join("pattern_x256.refined.exr");
    assert!(stdout.contains("pattern_x256.refined.exr"), "{stdout}");
    let refined = map(&out, None);
    let expected = reference(
        &left,
        &map(&disp, Some(256.0)),
        &map(&depth, None),
        DepthKind::InverseDepth,
    );
    let e = max_abs_error(&refined, &expected.refined_disparity);
    assert!(e <= 1e-3, "refined disparity max|err| {e:e} > 1e-3 px");
}

/// A single-channel float32 TIFF.
fn float_tiff(width: u32, height: u32, values: &[f32]) -> Vec<u8> {
    let mut out = std::io::Cursor::new(Vec::new());
    tiff::encoder::TiffEncoder::new(&mut out)
        .unwrap()
        .write_image::<tiff::encoder::colortype::Gray32Float>(width, height, values)
        .unwrap();
    out.into_inner()
}

/// A little-endian float32 `.npy` (format 1.0) shaped (height, width).
fn float_npy(width: usize, height: usize, values: &[f32]) -> Vec<u8> {
    let mut header =
        format!("{{'descr': '<f4', 'fortran_order': False, 'shape': ({height}, {width}), }}");
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend((header.len() as u16).to_le_bytes());
    out.extend(header.as_bytes());
    out.extend(values.iter().flat_map(|v| v.to_le_bytes()));
    out
}

#[test]
fn sequences_pair_by_stem_and_continue_skips_finished_frames() {
    if !gpu_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let [l, d, z, o] = ["left", "disp", "depth", "out"].map(|n| dir.path().join(n));
    for folder in [&l, &d, &z] {
        std::fs::create_dir(folder).unwrap();
    }
    let scratch = tempfile::tempdir().unwrap();
    let frame = write_frame(scratch.path(), 16, 12, |_| {});
    for stem in ["a", "b"] {
        std::fs::copy(&frame.left, l.join(format!("{stem}.png"))).unwrap();
    }
    // Frame b holds the same maps as a, as a float TIFF and a .npy.
    std::fs::copy(&frame.disp, d.join("a.exr")).unwrap();
    std::fs::copy(&frame.depth, z.join("a.pfm")).unwrap();
    std::fs::write(d.join("b.tiff"), float_tiff(16, 12, &frame.disparity)).unwrap();
    std::fs::write(z.join("b.npy"), float_npy(16, 12, &frame.depth_values)).unwrap();
    // A disparity without partners is skipped with a warning.
    std::fs::copy(&frame.disp, d.join("lonely.exr")).unwrap();
    let sequence = |resume: bool| {
        let mut cmd = dgor();
        cmd.arg("refine")
            .arg("--left-dir")
            .arg(&l)
            .arg("--disp-dir")
            .arg(&d)
            .arg("--depth-dir")
            .arg(&z)
            .arg("--out-dir")
            .arg(&o);
        if resume {
            cmd.arg("--continue");
        }
        run(&mut cmd)
    };

    let (code, _, stderr) = sequence(false);
    assert_eq!(code, 0, "{stderr}");
    assert!(
        stderr.contains("1 disparity files have no left image"),
        "{stderr}"
    );
    assert!(stderr.contains("lonely"), "{stderr}");
    assert!(stderr.contains("refined 2 frames"), "{stderr}");
    assert_eq!(listing(&o), ["a.refined.exr", "b.refined.exr"]);

    let (code, _, stderr) = sequence(true);
    assert_eq!(code, 0, "{stderr}");
    assert!(
        stderr.contains("all 2 frames are already refined"),
        "{stderr}"
    );

    let a_before = std::fs::read(o.join("a.refined.exr")).unwrap();
    std::fs::remove_file(o.join("b.refined.exr")).unwrap();
    std::fs::write(o.join("a.refined.exr"), b"kept as is").unwrap();
    let (code, _, stderr) = sequence(true);
    assert_eq!(code, 0, "{stderr}");
    assert!(stderr.contains("refined 1 frames"), "{stderr}");
    assert!(stderr.contains("1 were already done"), "{stderr}");
    assert_eq!(
        std::fs::read(o.join("a.refined.exr")).unwrap(),
        b"kept as is"
    );
    // Both frames are the same (b's in TIFF and .npy), so b's fresh output equals a's first one.
    assert_eq!(std::fs::read(o.join("b.refined.exr")).unwrap(), a_before);
}

/// The README's sample command (scripts/run-sample.sh) reads the committed samples and plans its
/// outputs; it is stopped at the adapter (DGOR_ADAPTER names none) because a 320×256 refine takes
/// ~30 s on lavapipe. The GPU part is what the tests above check on small frames.
#[test]
fn readme_sample_command_accepts_the_committed_samples() {
    std::fs::create_dir_all(root().join("target/sample")).unwrap();
    let (code, stdout, stderr) = run(dgor()
        .current_dir(root())
        .args([
            "refine",
            "samples/left.png",
            "samples/disp.exr",
            "samples/depth.exr",
            "-o",
            "target/sample/refined.exr",
            "--occlusion",
            "target/sample/occlusion.png",
            "--preview",
            "target/sample/preview.png",
        ])
        .env("DGOR_ADAPTER", "nonexistent-name"));
    assert_eq!(code, 1, "stdout:\n{stdout}\nstderr:\n{stderr}");
    assert!(
        stderr.contains(
            "error: no usable Vulkan adapter: no adapter name contains \"nonexistent-name\""
        ),
        "the run should get as far as the adapter:\n{stderr}"
    );
    assert!(!stderr.contains("PLACEHOLDER"), "{stderr}");
    assert!(
        stderr.contains("samples/disp.exr:"),
        "the sample has invalid pixels:\n{stderr}"
    );
    // The sample's ground truth and mask are there for `eval`.
    let (code, stdout, stderr) = run(dgor().current_dir(root()).args([
        "eval",
        "--pred",
        "samples/gt.exr",
        "--gt",
        "samples/gt.exr",
        "--coarse",
        "samples/disp.exr",
        "--mask",
        "samples/occluded.png",
        "--focal",
        "300",
        "--baseline",
        "5",
    ]));
    assert_eq!(code, 0, "{stderr}");
    assert!(
        stdout.contains("pred     all         81920   100.0%      0.000      0.00       0.00"),
        "{stdout}"
    );
}

/// Placeholder checkpoints are announced on every run (here stopped at the adapter, since the
/// notice comes as soon as the weights load).
#[test]
fn placeholder_weights_are_announced() {
    let dir = tempfile::tempdir().unwrap();
    let (code, stdout, stderr) = run(dgor()
        .current_dir(root())
        .args([
            "refine",
            "samples/left.png",
            "samples/disp.exr",
            "samples/depth.exr",
            "-o",
        ])
        .arg(dir.path().join("placeholder.exr"))
        .args(["--weights", "weights/dgornet-placeholder.safetensors"])
        .env("DGOR_ADAPTER", "nonexistent-name"));
    assert_eq!(code, 1, "stdout:\n{stdout}\nstderr:\n{stderr}");
    assert!(stderr.contains("PLACEHOLDER"), "{stderr}");
}

/// `--ply` writes a binary PLY with one vertex per pixel of finite refined disparity.
#[test]
fn refine_writes_a_point_cloud() {
    if !gpu_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let frame = write_frame(dir.path(), 24, 16, |_| {});
    let ply = dir.path().join("cloud.ply");
    let (code, stdout, stderr) = run(dgor()
        .arg("refine")
        .arg(&frame.left)
        .arg(&frame.disp)
        .arg(&frame.depth)
        .arg("-o")
        .arg(dir.path().join("refined.exr"))
        .arg("--ply")
        .arg(&ply)
        .args(["--focal", "300", "--baseline", "4.4"]));
    assert_eq!(code, 0, "stdout:\n{stdout}\nstderr:\n{stderr}");
    let bytes = std::fs::read(&ply).unwrap();
    let end = bytes
        .windows(11)
        .position(|w| w == b"end_header\n")
        .expect("PLY header")
        + 11;
    let header = std::str::from_utf8(&bytes[..end]).unwrap();
    let count: usize = header
        .lines()
        .find_map(|l| l.strip_prefix("element vertex "))
        .unwrap()
        .parse()
        .unwrap();
    assert!(count > 0 && count <= 24 * 16, "{count} vertices");
    assert_eq!(
        bytes.len() - end,
        count * 15,
        "15 bytes per vertex (3 f32 + 3 u8)"
    );
}

/// `--q-matrix` reads cv2.FileStorage YAML and XML: the point cloud equals the one from the
/// same Q given as 16 bare numbers, byte for byte.
#[test]
fn point_cloud_from_an_opencv_q_matrix() {
    if !gpu_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let frame = write_frame(dir.path(), 24, 16, |_| {});
    let cloud = |q: &str| {
        let ply = dir.path().join(format!("{q}.ply"));
        let (code, stdout, stderr) = run(dgor()
            .arg("refine")
            .arg(&frame.left)
            .arg(&frame.disp)
            .arg(&frame.depth)
            .arg("-o")
            .arg(dir.path().join(format!("{q}.exr")))
            .arg("--ply")
            .arg(&ply)
            .arg("--q-matrix")
            .arg(formats(q)));
        assert_eq!(code, 0, "{q}: stdout:\n{stdout}\nstderr:\n{stderr}");
        std::fs::read(&ply).unwrap()
    };
    let bare = cloud("q_bare.txt");
    assert!(bare.len() > 200, "a cloud of {} bytes", bare.len());
    for q in ["q_opencv.yml", "q_opencv.xml"] {
        assert!(
            cloud(q) == bare,
            "{q}: the point cloud differs from q_bare.txt's"
        );
    }
}

/// `--ply` without a calibration is a usage error caught before any work.
#[test]
fn point_cloud_needs_a_calibration() {
    let dir = tempfile::tempdir().unwrap();
    let frame = write_frame(dir.path(), 8, 8, |_| {});
    let ply = dir.path().join("cloud.ply");
    let (code, _, stderr) = run(dgor()
        .arg("refine")
        .arg(&frame.left)
        .arg(&frame.disp)
        .arg(&frame.depth)
        .arg("-o")
        .arg(dir.path().join("refined.exr"))
        .arg("--ply")
        .arg(&ply));
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("needs --focal and --baseline, or --q-matrix"),
        "{stderr}"
    );
    assert!(!ply.exists() && !dir.path().join("refined.exr").exists());
}

/// Headless runs do not print the Vulkan loader's "XDG_RUNTIME_DIR is invalid or not set": the
/// CLI points the variable at a private 0700 folder under the temp dir when it is unset or not a
/// folder of ours. Whether or not an adapter exists, stderr must not mention it.
#[test]
fn headless_runs_do_not_print_the_xdg_runtime_dir_warning() {
    let temp = tempfile::tempdir().unwrap();
    let not_a_folder = temp.path().join("file");
    std::fs::write(&not_a_folder, b"").unwrap();
    for value in [None, Some(temp.path().join("missing")), Some(not_a_folder)] {
        let mut cmd = dgor();
        cmd.arg("devices").env("TMPDIR", temp.path());
        match &value {
            None => cmd.env_remove("XDG_RUNTIME_DIR"),
            Some(v) => cmd.env("XDG_RUNTIME_DIR", v),
        };
        let (_, _, stderr) = run(&mut cmd);
        assert!(
            !stderr.contains("XDG_RUNTIME_DIR"),
            "XDG_RUNTIME_DIR={value:?}: stderr mentions it:\n{stderr}"
        );
    }
    let private: Vec<_> = std::fs::read_dir(temp.path())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            p.file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with("dgor-gpu-runtime-")
        })
        .collect();
    assert_eq!(private.len(), 1, "one private folder, reused: {private:?}");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(&private[0]).unwrap().permissions().mode();
        assert_eq!(
            mode & 0o777,
            0o700,
            "{}: mode {mode:o}",
            private[0].display()
        );
    }
}

/// `dgor-gpu bench` times a small frame; a malformed size is a usage error.
#[test]
fn bench_reports_ms_per_frame() {
    let (code, _, stderr) = run(dgor().args(["bench", "--size", "sixteen", "--frames", "1"]));
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("expected WxH"), "{stderr}");
    if !gpu_available() {
        return;
    }
    let (code, stdout, stderr) =
        run(dgor().args(["bench", "--size", "16x8", "--frames", "1", "--no-layers"]));
    assert_eq!(code, 0, "stdout:\n{stdout}\nstderr:\n{stderr}");
    assert!(
        stdout.contains("median") && stdout.contains("CPU encode"),
        "{stdout}"
    );
    assert!(stdout.contains("FMA peak"), "{stdout}");
}

/// `bench --json` and `devices --json` print what the device check (scripts/device_check.py)
/// reads: the frame times, the kernel of every layer, the subgroup facts; each adapter's
/// subgroup sizes, features and cooperative-matrix shapes.
#[test]
fn bench_and_devices_print_json() {
    if !gpu_available() {
        return;
    }
    let (code, stdout, stderr) = run(dgor().args(["devices", "--json"]));
    assert_eq!(code, 0, "stdout:\n{stdout}\nstderr:\n{stderr}");
    let adapters: serde_json::Value = serde_json::from_str(&stdout).expect("devices --json");
    let adapters = adapters.as_array().expect("a list of adapters");
    assert_eq!(
        adapters.iter().filter(|a| a["picked"] == true).count(),
        1,
        "{stdout}"
    );
    for a in adapters {
        assert!(
            a["name"].is_string() && a["subgroup_min_size"].is_u64(),
            "{a}"
        );
        assert!(
            a["features"].is_array() && a["cooperative_matrix_shapes"].is_array(),
            "{a}"
        );
        // Each shape with its types and scope; whether the CLI's device requests them, and why not.
        let shapes = a["cooperative_matrices"]
            .as_array()
            .expect("cooperative_matrices");
        assert_eq!(
            shapes.len(),
            a["cooperative_matrix_shapes"].as_array().unwrap().len(),
            "{a}"
        );
        for shape in shapes {
            assert!(shape["m"].is_u64() && shape["a"].is_string(), "{a}");
            assert_eq!(shape["scope"], "subgroup", "{a}");
        }
        assert!(a["shader_f16"].is_boolean(), "{a}");
        assert_eq!(
            a["cooperative_matrix_requested"].as_bool(),
            Some(a["cooperative_matrix_unavailable"].is_null()),
            "{a}"
        );
    }
    let (code, stdout, stderr) =
        run(dgor().args(["bench", "--size", "16x8", "--frames", "2", "--json"]));
    assert_eq!(code, 0, "stdout:\n{stdout}\nstderr:\n{stderr}");
    let report: serde_json::Value = serde_json::from_str(&stdout).expect("bench --json");
    assert_eq!(
        (report["width"].as_u64(), report["height"].as_u64()),
        (Some(16), Some(8))
    );
    assert_eq!(
        report["frame_ms"].as_array().map(Vec::len),
        Some(2),
        "{report}"
    );
    assert!(
        report["median_ms"].as_f64().is_some_and(|ms| ms > 0.0),
        "{report}"
    );
    assert!(
        report["subgroups"]["subgroup_kernels"].is_string(),
        "{report}"
    );
    let layers = report["layers"].as_array().expect("layers");
    assert!(
        !layers.is_empty() && layers.iter().all(|l| l["kernel"].is_string()),
        "{report}"
    );
}
