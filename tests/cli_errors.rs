//! One test per bad input: each asserts the exit code (2 for usage and input errors, 1 for
//! device errors), one `error:` line naming the file and the problem, and that no output file
//! exists afterwards (or that an existing one is untouched). None of these reach the GPU.

mod cli_common;

use std::path::{Path, PathBuf};

use cli_common::{assert_fails, data, dgor, formats, listing, write_frame, TestFrame};
use dgor_gpu::io::openexr::encode_exr;
use dgor_gpu::io::pfm::encode_pfm;

const W: usize = 16;
const H: usize = 12;

struct Case {
    dir: tempfile::TempDir,
    frame: TestFrame,
    out: PathBuf,
}

fn case() -> Case {
    case_with(|_| {})
}

fn case_with(edit: impl FnOnce(&mut Vec<f32>)) -> Case {
    let dir = tempfile::tempdir().unwrap();
    let frame = write_frame(dir.path(), W, H, edit);
    let out = dir.path().join("out.exr");
    Case { dir, frame, out }
}

impl Case {
    /// `refine LEFT DISP DEPTH -o out.exr` with the given replacements.
    fn refine(&self, left: &Path, disp: &Path, depth: &Path) -> assert_cmd::Command {
        self.refine_to(left, disp, depth, &self.out)
    }

    /// `refine LEFT DISP DEPTH -o OUT`.
    fn refine_to(&self, left: &Path, disp: &Path, depth: &Path, out: &Path) -> assert_cmd::Command {
        let mut cmd = dgor();
        cmd.arg("refine")
            .arg(left)
            .arg(disp)
            .arg(depth)
            .arg("-o")
            .arg(out);
        cmd
    }

    fn file(&self, name: &str, bytes: &[u8]) -> PathBuf {
        let path = self.dir.path().join(name);
        std::fs::write(&path, bytes).unwrap();
        path
    }

    /// No output, and nothing but the inputs (no temporary file) in the folder.
    fn assert_no_output(&self) {
        assert!(
            !self.out.exists(),
            "{} exists after a failed run",
            self.out.display()
        );
        let stray: Vec<String> = listing(self.dir.path())
            .into_iter()
            .filter(|n| n.starts_with(".dgor-") || n.starts_with("out"))
            .collect();
        assert!(stray.is_empty(), "left behind: {stray:?}");
    }
}

fn shown(path: &Path) -> String {
    path.display().to_string()
}

#[test]
fn missing_input_file() {
    let c = case();
    let missing = c.dir.path().join("nope.png");
    assert_fails(
        &mut c.refine(&missing, &c.frame.disp, &c.frame.depth),
        2,
        &[&shown(&missing), "No such file"],
    );
    c.assert_no_output();
}

#[test]
fn unreadable_input_a_folder() {
    // Root reads any file whatever its mode, so a folder stands in for an unreadable file.
    let c = case();
    let folder = c.dir.path().join("disp_folder.exr");
    std::fs::create_dir(&folder).unwrap();
    assert_fails(
        &mut c.refine(&c.frame.left, &folder, &c.frame.depth),
        2,
        &[&shown(&folder), "directory"],
    );
    c.assert_no_output();
}

#[test]
fn empty_file() {
    let c = case();
    let empty = c.file("empty.exr", b"");
    assert_fails(
        &mut c.refine(&c.frame.left, &empty, &c.frame.depth),
        2,
        &[&shown(&empty), "file is empty"],
    );
    c.assert_no_output();
}

#[test]
fn not_an_image_left() {
    let c = case();
    let text = c.file("notes.png", b"these are not pixels");
    assert_fails(
        &mut c.refine(&text, &c.frame.disp, &c.frame.depth),
        2,
        &[&shown(&text), "not a PNG, JPEG or TIFF image"],
    );
    c.assert_no_output();
}

#[test]
fn corrupt_png_left() {
    let c = case();
    let mut bytes = std::fs::read(&c.frame.left).unwrap();
    // Keep the signature and IHDR, scramble the compressed pixels.
    let at = bytes.len() / 2;
    for b in &mut bytes[at..at + 20] {
        *b ^= 0x5a;
    }
    let corrupt = c.file("corrupt.png", &bytes);
    assert_fails(
        &mut c.refine(&corrupt, &c.frame.disp, &c.frame.depth),
        2,
        &[&shown(&corrupt), "PNG"],
    );
    c.assert_no_output();
}

#[test]
fn corrupt_exr_disparity() {
    let c = case();
    let mut bytes = std::fs::read(&c.frame.disp).unwrap();
    let n = bytes.len();
    for b in &mut bytes[n - 40..] {
        *b = 0xff;
    }
    let corrupt = c.file("corrupt.exr", &bytes);
    assert_fails(
        &mut c.refine(&c.frame.left, &corrupt, &c.frame.depth),
        2,
        &[&shown(&corrupt), "OpenEXR"],
    );
    c.assert_no_output();
}

#[test]
fn truncated_exr_disparity() {
    let c = case();
    let bytes = std::fs::read(&c.frame.disp).unwrap();
    let truncated = c.file("truncated.exr", &bytes[..bytes.len() * 2 / 3]);
    assert_fails(
        &mut c.refine(&c.frame.left, &truncated, &c.frame.depth),
        2,
        &[&shown(&truncated), "OpenEXR"],
    );
    c.assert_no_output();
}

#[test]
fn truncated_pfm_depth() {
    let c = case();
    let bytes = std::fs::read(&c.frame.depth).unwrap();
    let truncated = c.file("truncated.pfm", &bytes[..bytes.len() - 7]);
    assert_fails(
        &mut c.refine(&c.frame.left, &c.frame.disp, &truncated),
        2,
        &[&shown(&truncated), "truncated PFM file"],
    );
    c.assert_no_output();
}

#[test]
fn truncated_png_left() {
    let c = case();
    let bytes = std::fs::read(&c.frame.left).unwrap();
    let truncated = c.file("truncated.png", &bytes[..bytes.len() - 30]);
    assert_fails(
        &mut c.refine(&truncated, &c.frame.disp, &c.frame.depth),
        2,
        &[&shown(&truncated), "PNG"],
    );
    c.assert_no_output();
}

#[test]
fn sizes_differ() {
    let c = case();
    let small = c.file(
        "small.exr",
        &encode_exr(W / 2, H, &vec![5.0; W / 2 * H]).unwrap(),
    );
    assert_fails(
        &mut c.refine(&c.frame.left, &small, &c.frame.depth),
        2,
        &[&shown(&small), "size mismatch", "8×12", "16×12"],
    );
    c.assert_no_output();
}

#[test]
fn exr_without_a_recognisable_channel() {
    let c = case();
    let file = data("channels_G_B_only.exr");
    assert_fails(
        &mut c.refine(&c.frame.left, &file, &c.frame.depth),
        2,
        &[
            &shown(&file),
            "no channel named Y, R, Z, disparity or depth",
            "it has: B, G",
        ],
    );
    c.assert_no_output();
}

#[test]
fn all_invalid_disparity() {
    let c = case_with(|d| {
        for (i, v) in d.iter_mut().enumerate() {
            *v = [f32::NAN, f32::INFINITY, -1.0, 0.0][i % 4];
        }
    });
    assert_fails(
        &mut c.refine(&c.frame.left, &c.frame.disp, &c.frame.depth),
        2,
        &[
            &shown(&c.frame.disp),
            "no valid disparity pixel",
            "48 NaN, 48 infinite, 96 ≤ 0",
        ],
    );
    c.assert_no_output();
}

#[test]
fn all_invalid_depth() {
    let c = case();
    let depth = c.file("depth_zero.pfm", &encode_pfm(W, H, &vec![0.0; W * H]));
    assert_fails(
        &mut c.refine(&c.frame.left, &c.frame.disp, &depth),
        2,
        &[&shown(&depth), "no valid depth pixel"],
    );
    c.assert_no_output();
}

#[test]
fn zero_sized_images() {
    let c = case();
    let pfm = c.file("zero.pfm", b"Pf\n0 12\n-1\n");
    assert_fails(
        &mut c.refine(&c.frame.left, &pfm, &c.frame.depth),
        2,
        &[&shown(&pfm), "0×12", "at least 1"],
    );
    let png = data("zero_width.png");
    assert_fails(
        &mut c.refine(&png, &c.frame.disp, &c.frame.depth),
        2,
        &[&shown(&png), "PNG"],
    );
    c.assert_no_output();
}

#[test]
fn absurdly_large_images_are_refused_from_the_header() {
    let c = case();
    let png = data("huge_header.png");
    assert_fails(
        &mut c.refine(&png, &c.frame.disp, &c.frame.depth),
        2,
        &[&shown(&png), "300000×300000", "larger than the limit"],
    );
    let exr = data("huge_data_window.exr");
    assert_fails(
        &mut c.refine(&c.frame.left, &exr, &c.frame.depth),
        2,
        &[&shown(&exr), "200000×200000", "larger than the limit"],
    );
    let pfm = c.file("huge.pfm", b"Pf\n1000000 1000000\n-1\n\0\0\0\0");
    assert_fails(
        &mut c.refine(&c.frame.left, &pfm, &c.frame.depth),
        2,
        &[&shown(&pfm), "1000000×1000000", "larger than the limit"],
    );
    c.assert_no_output();
}

#[test]
fn png_disparity_needs_a_scale() {
    let c = case();
    let png = data("pattern_x256.png");
    assert_fails(
        &mut c.refine(&c.frame.left, &png, &c.frame.depth),
        2,
        &[&shown(&png), "needs a scale"],
    );
    c.assert_no_output();
}

#[test]
fn weights_that_fail_validation() {
    let c = case();
    let garbage = c.file(
        "garbage.safetensors",
        b"\x10\0\0\0\0\0\0\0{not json at all}",
    );
    assert_fails(
        c.refine(&c.frame.left, &c.frame.disp, &c.frame.depth)
            .arg("--weights")
            .arg(&garbage),
        2,
        &[&shown(&garbage), "not a valid safetensors checkpoint"],
    );
    // A real checkpoint cut short.
    let weights =
        std::fs::read(cli_common::root().join("weights/dgornet-placeholder.safetensors")).unwrap();
    let cut = c.file("cut.safetensors", &weights[..weights.len() / 2]);
    assert_fails(
        c.refine(&c.frame.left, &c.frame.disp, &c.frame.depth)
            .arg("--weights")
            .arg(&cut),
        2,
        &[&shown(&cut)],
    );
    let missing = c.dir.path().join("missing.safetensors");
    assert_fails(
        c.refine(&c.frame.left, &c.frame.disp, &c.frame.depth)
            .arg("--weights")
            .arg(&missing),
        2,
        &[&shown(&missing), "No such file"],
    );
    c.assert_no_output();
}

#[test]
fn no_adapter_says_how_to_install_one() {
    let c = case();
    assert_fails(
        c.refine(&c.frame.left, &c.frame.disp, &c.frame.depth)
            .env("DGOR_ADAPTER", "nonexistent-name"),
        1,
        &[
            "nonexistent-name",
            "apt-get install mesa-vulkan-drivers libvulkan1",
        ],
    );
    c.assert_no_output();
    assert_fails(
        dgor()
            .arg("devices")
            .env("DGOR_ADAPTER", "nonexistent-name"),
        1,
        &["apt-get install mesa-vulkan-drivers libvulkan1"],
    );
}

#[test]
fn an_existing_output_is_untouched_when_the_run_fails() {
    let c = case();
    std::fs::write(&c.out, b"previous result").unwrap();
    let small = c.file("small.pfm", &encode_pfm(3, 3, &[1.0; 9]));
    assert_fails(
        &mut c.refine(&c.frame.left, &small, &c.frame.depth),
        2,
        &["size mismatch"],
    );
    assert_fails(
        c.refine(&c.frame.left, &c.frame.disp, &c.frame.depth)
            .env("DGOR_ADAPTER", "nonexistent-name"),
        1,
        &["nonexistent-name"],
    );
    assert_eq!(std::fs::read(&c.out).unwrap(), b"previous result");
    let stray: Vec<String> = listing(c.dir.path())
        .into_iter()
        .filter(|n| n.starts_with(".dgor-"))
        .collect();
    assert!(stray.is_empty(), "temporary files left behind: {stray:?}");
}

#[test]
fn bad_output_paths_are_refused_before_any_work() {
    let c = case();
    let tif = c.dir.path().join("out.tif");
    assert_fails(
        &mut c.refine_to(&c.frame.left, &c.frame.disp, &c.frame.depth, &tif),
        2,
        &[
            &shown(&tif),
            "unsupported output extension \".tif\"",
            ".exr or .pfm",
        ],
    );
    assert_fails(
        c.refine(&c.frame.left, &c.frame.disp, &c.frame.depth)
            .arg("--preview")
            .arg(c.dir.path().join("p.jpg")),
        2,
        &["use .png"],
    );
    let nowhere = c.dir.path().join("no/such/folder/out.exr");
    assert_fails(
        &mut c.refine_to(&c.frame.left, &c.frame.disp, &c.frame.depth, &nowhere),
        2,
        &[&shown(&nowhere), "output folder", "does not exist"],
    );
    // Writing over an input is refused, and the input survives.
    let disp_bytes = std::fs::read(&c.frame.disp).unwrap();
    assert_fails(
        &mut c.refine_to(&c.frame.left, &c.frame.disp, &c.frame.depth, &c.frame.disp),
        2,
        &[&shown(&c.frame.disp), "is one of the inputs"],
    );
    assert_eq!(std::fs::read(&c.frame.disp).unwrap(), disp_bytes);
    assert_fails(
        c.refine(&c.frame.left, &c.frame.disp, &c.frame.depth)
            .arg("--inverse-depth")
            .arg(&c.out),
        2,
        &["given for two outputs"],
    );
    c.assert_no_output();
}

/// A Q matrix that cannot be used is refused, naming the file and why, before any work.
#[test]
fn bad_q_matrix_files_are_refused_before_any_work() {
    let c = case();
    let ply = c.dir.path().join("cloud.ply");
    let short = c.file("q.txt", b"1 0 0 -319.5 0 1 0");
    let no_q = c.file(
        "no_q.yml",
        b"%YAML:1.0\n---\nK1: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]\n",
    );
    for (file, reason) in [
        (short, "expected 16 numbers"),
        (
            no_q,
            "no matrix named Q and no 4×4 matrix in this OpenCV YAML file (it has: K1 3×3)",
        ),
        (formats("q_ambiguous.yml"), "2 4×4 matrices"),
        (c.dir.path().join("missing.yml"), "No such file"),
    ] {
        assert_fails(
            c.refine(&c.frame.left, &c.frame.disp, &c.frame.depth)
                .arg("--ply")
                .arg(&ply)
                .arg("--q-matrix")
                .arg(&file),
            2,
            &[&shown(&file), reason],
        );
    }
    assert!(!ply.exists());
    c.assert_no_output();
}

#[test]
fn usage_errors_exit_with_2() {
    let c = case();
    for args in [
        vec!["refine"],
        vec!["refine", "only-left.png"],
        vec!["bogus-command"],
        vec!["eval", "--pred", "a.exr"],
        vec!["eval", "--pred", "a.exr", "--gt", "b.exr", "--focal", "100"],
    ] {
        let (code, _, stderr) = cli_common::run(dgor().args(&args));
        assert_eq!(code, 2, "{args:?}: {stderr}");
        assert!(stderr.starts_with("error:"), "{args:?}: {stderr}");
    }
    assert_fails(
        c.refine(&c.frame.left, &c.frame.disp, &c.frame.depth)
            .arg("--png-scale=-3"),
        2,
        &["--png-scale -3"],
    );
    let (code, _, stderr) = cli_common::run(
        c.refine(&c.frame.left, &c.frame.disp, &c.frame.depth)
            .args(["--depth-kind", "sideways"]),
    );
    assert_eq!(code, 2, "{stderr}");
    c.assert_no_output();
}

#[test]
fn eval_input_errors() {
    let c = case();
    let gt = data("pattern_opencv.pfm");
    assert_fails(
        dgor()
            .arg("eval")
            .arg("--pred")
            .arg(&c.frame.disp)
            .arg("--gt")
            .arg(&gt),
        2,
        &[&shown(&c.frame.disp), "size mismatch"],
    );
    let all_nan = c.file("nan.pfm", &encode_pfm(2, 2, &[f32::NAN; 4]));
    assert_fails(
        dgor()
            .arg("eval")
            .arg("--pred")
            .arg(&all_nan)
            .arg("--gt")
            .arg(&all_nan),
        2,
        &[&shown(&all_nan), "no valid ground-truth pixel"],
    );
    assert_fails(
        dgor()
            .arg("eval")
            .arg("--pred")
            .arg(&gt)
            .arg("--gt")
            .arg(&gt)
            .args(["--focal", "0", "--baseline", "4"]),
        2,
        &["must be positive"],
    );
}

#[test]
fn sequence_without_frames() {
    let dir = tempfile::tempdir().unwrap();
    for d in ["l", "d", "z"] {
        std::fs::create_dir(dir.path().join(d)).unwrap();
    }
    let out = dir.path().join("out");
    assert_fails(
        dgor()
            .arg("refine")
            .arg("--left-dir")
            .arg(dir.path().join("l"))
            .arg("--disp-dir")
            .arg(dir.path().join("d"))
            .arg("--depth-dir")
            .arg(dir.path().join("z"))
            .arg("--out-dir")
            .arg(&out),
        2,
        &["no frames"],
    );
    assert!(!out.exists());
    let missing = dir.path().join("missing");
    assert_fails(
        dgor()
            .arg("refine")
            .arg("--left-dir")
            .arg(&missing)
            .arg("--disp-dir")
            .arg(dir.path().join("d"))
            .arg("--depth-dir")
            .arg(dir.path().join("z"))
            .arg("--out-dir")
            .arg(&out),
        2,
        &[&shown(&missing)],
    );
}
