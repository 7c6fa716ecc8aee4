//! examples/c built the way a C or C++ project builds it — `cmake` builds and installs
//! bindings/c, the example finds it with `find_package(dgor_gpu)` — run on the shipped sample:
//! its refined disparity, occlusion and inverse depth equal the CLI's bit for bit, and its
//! failures exit with the CLI's codes, as C (shared library) and as C++ (static library).
//!
//! The sample is refined once by the CLI and once by the C program: on lavapipe a 320×256
//! frame costs 30 s or more per process (the wide kernels compile on first use), so the C++
//! build, the same source against the static library, runs the failure cases only.
//!
//! Needs cmake and a C compiler (scripts/setup-c.sh installs cmake). The runs that refine skip
//! without a Vulkan adapter unless `DGOR_REQUIRE_GPU=1` (CI), where they fail.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use dgor_gpu::io::{read_left, read_map, Limits, MapOptions};

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .expect("the workspace root exists")
}

/// The target directory and profile this test was built into (`<target>/<profile>/deps/…`).
fn target_and_profile() -> (PathBuf, String) {
    let exe = std::env::current_exe().expect("the test's path");
    let profile_dir = exe
        .parent()
        .and_then(Path::parent)
        .expect("<target>/<profile>/deps/<test>");
    let profile = profile_dir
        .file_name()
        .unwrap()
        .to_str()
        .unwrap()
        .to_owned();
    (profile_dir.parent().unwrap().to_path_buf(), profile)
}

/// Runs a command to completion and returns its output, without cargo's test-time
/// `LD_LIBRARY_PATH`, so programs find libraries only through their own rpath.
fn run(command: &mut Command) -> Output {
    command.env_remove("LD_LIBRARY_PATH");
    command
        .output()
        .unwrap_or_else(|e| panic!("cannot run {command:?}: {e}"))
}

/// Runs a build step; a failure shows its whole output.
fn step(what: &str, command: &mut Command) {
    let started = std::time::Instant::now();
    let output = run(command);
    eprintln!("{what}: {:.1} s", started.elapsed().as_secs_f64());
    assert!(
        output.status.success(),
        "{what} failed ({}):\n{command:?}\n--- stdout\n{}\n--- stderr\n{}",
        output.status,
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
}

fn write_raw(path: &Path, values: &[f32]) {
    let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    std::fs::write(path, bytes).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
}

fn read_raw(path: &Path) -> Vec<f32> {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(bytes.len() % 4, 0, "{}: not whole floats", path.display());
    bytes
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect()
}

/// Compares two maps bit for bit and reports how far apart they are when they differ.
fn assert_bit_identical(what: &str, got: &[f32], expected: &[f32]) {
    assert_eq!(got.len(), expected.len(), "{what}: value count");
    let differing: Vec<usize> = (0..got.len())
        .filter(|&i| got[i].to_bits() != expected[i].to_bits())
        .collect();
    if !differing.is_empty() {
        let max = differing
            .iter()
            .map(|&i| (got[i] - expected[i]).abs())
            .fold(0.0f32, f32::max);
        panic!(
            "{what}: {} of {} values differ from the CLI's (max |difference| {max:e}; first at \
             index {}: {} vs {})",
            differing.len(),
            got.len(),
            differing[0],
            got[differing[0]],
            expected[differing[0]]
        );
    }
}

/// True when a Vulkan adapter exists; without one, false (skip) unless `DGOR_REQUIRE_GPU=1`.
fn gpu_available() -> bool {
    match dgor_gpu::create_device(&dgor_gpu::AdapterSelection::Auto) {
        Ok(context) => {
            eprintln!("C example on adapter: {}", context.info.name);
            true
        }
        Err(e) if std::env::var("DGOR_REQUIRE_GPU").is_ok_and(|v| v == "1") => {
            panic!("DGOR_REQUIRE_GPU=1 but no GPU: {e}")
        }
        Err(e) => {
            eprintln!("SKIPPING the C example's GPU runs: {e}");
            false
        }
    }
}

/// The example's failures before any GPU work: status 2 and a line that says why.
fn check_error_exits(refine: &Path, raw: &[PathBuf; 3], dir: &Path) {
    let out = dir.join("unused.f32");
    let raw: Vec<&Path> = raw.iter().map(PathBuf::as_path).collect();
    let cases: Vec<(&str, Vec<&std::ffi::OsStr>, &str)> = vec![
        ("no arguments", vec![], "expected at least 6 arguments"),
        (
            "a bad width",
            vec![
                "32x".as_ref(),
                "256".as_ref(),
                raw[0].as_os_str(),
                raw[1].as_os_str(),
                raw[2].as_os_str(),
                out.as_os_str(),
            ],
            "WIDTH 32x: expected a whole number",
        ),
        (
            "a file of the wrong size",
            vec![
                "321".as_ref(),
                "256".as_ref(),
                raw[0].as_os_str(),
                raw[1].as_os_str(),
                raw[2].as_os_str(),
                out.as_os_str(),
            ],
            "bytes, expected",
        ),
        (
            "a missing input",
            vec![
                "320".as_ref(),
                "256".as_ref(),
                "/nonexistent/rgb.f32".as_ref(),
                raw[1].as_os_str(),
                raw[2].as_os_str(),
                out.as_os_str(),
            ],
            "/nonexistent/rgb.f32: No such file",
        ),
        (
            "a bad precision",
            vec![
                "--precision".as_ref(),
                "f8".as_ref(),
                "320".as_ref(),
                "256".as_ref(),
                raw[0].as_os_str(),
                raw[1].as_os_str(),
                raw[2].as_os_str(),
                out.as_os_str(),
            ],
            "--precision f8: expected f32 or f16",
        ),
        (
            "missing weights",
            vec![
                "--weights".as_ref(),
                "/nonexistent/w.safetensors".as_ref(),
                "320".as_ref(),
                "256".as_ref(),
                raw[0].as_os_str(),
                raw[1].as_os_str(),
                raw[2].as_os_str(),
                out.as_os_str(),
            ],
            "dgor_refiner_new_with_precision: loading the weights: /nonexistent/w.safetensors",
        ),
    ];
    for (name, args, expected) in cases {
        let output = run(Command::new(refine).args(&args));
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(
            output.status.code(),
            Some(2),
            "{name}: exit code; stderr: {stderr}"
        );
        assert!(
            stderr.contains(expected),
            "{name}: stderr {stderr:?} should contain {expected:?}"
        );
    }
    assert!(!out.exists(), "a failed run writes no output");
}

/// The newest modification time under `path` (a file or a folder, recursively).
fn newest(path: &Path) -> std::time::SystemTime {
    let meta = std::fs::metadata(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut time = meta.modified().unwrap();
    if meta.is_dir() {
        for entry in std::fs::read_dir(path).unwrap() {
            time = time.max(newest(&entry.unwrap().path()));
        }
    }
    time
}

/// Refuses a missing CLI, or one older than the engine's sources (it would compare against
/// another engine than the one in the C library).
fn check_cli_is_current(cli: &Path, root: &Path, profile: &str) {
    let release = if profile == "release" {
        " --release"
    } else {
        ""
    };
    let hint = format!(
        "build it first with `cargo test{release} -p dgor-gpu -p dgor-gpu-c` (what \
         scripts/test.sh runs), `cargo build{release}`, or point DGOR_CLI at a current binary"
    );
    let built = std::fs::metadata(cli)
        .and_then(|m| m.modified())
        .unwrap_or_else(|e| panic!("the CLI {}: {e}; {hint}", cli.display()));
    let sources = ["src", "shaders", "weights", "Cargo.toml"]
        .iter()
        .map(|p| newest(&root.join(p)))
        .max()
        .unwrap();
    assert!(
        built >= sources,
        "the CLI {} is older than the engine's sources; {hint}",
        cli.display()
    );
}

#[test]
fn c_example_equals_the_cli_on_the_sample() {
    let root = workspace();
    let (target, profile) = target_and_profile();
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    if run(Command::new("cmake").arg("--version")).status.code() != Some(0) {
        panic!("cmake is not installed: run scripts/setup-c.sh (or apt-get install cmake)");
    }
    let dir = tempfile::tempdir().unwrap();
    let dir = dir.path();
    let (lib_build, prefix, example_build) = (
        dir.join("lib-build"),
        dir.join("prefix"),
        dir.join("example-build"),
    );

    // The README's commands: build and install the library, then the example against it.
    step(
        "configuring bindings/c",
        Command::new("cmake")
            .arg("-S")
            .arg(root.join("bindings/c"))
            .arg("-B")
            .arg(&lib_build)
            .arg(format!("-DCARGO_EXECUTABLE={cargo}"))
            .arg(format!("-DDGOR_GPU_CARGO_TARGET_DIR={}", target.display())),
    );
    step(
        "building bindings/c",
        Command::new("cmake").arg("--build").arg(&lib_build),
    );
    step(
        "installing bindings/c",
        Command::new("cmake")
            .arg("--install")
            .arg(&lib_build)
            .arg("--prefix")
            .arg(&prefix),
    );
    step(
        "configuring examples/c",
        Command::new("cmake")
            .arg("-S")
            .arg(root.join("examples/c"))
            .arg("-B")
            .arg(&example_build)
            .arg(format!("-DCMAKE_PREFIX_PATH={}", prefix.display())),
    );
    step(
        "building examples/c",
        Command::new("cmake").arg("--build").arg(&example_build),
    );
    let programs = [
        ("C, shared library", example_build.join("refine")),
        ("C++, static library", example_build.join("refine_cxx")),
    ];
    for (what, program) in &programs {
        assert!(
            program.exists(),
            "{what}: {} was not built",
            program.display()
        );
    }

    // The sample as raw floats, read by the CLI's own readers.
    let samples = root.join("samples");
    let (left, disp, depth) = (
        samples.join("left.png"),
        samples.join("disp.exr"),
        samples.join("depth.exr"),
    );
    let limits = Limits::default();
    let image = read_left(&left, &limits).unwrap();
    let map_options = MapOptions {
        png_scale: None,
        limits,
    };
    let disparity = read_map(&disp, &map_options).unwrap();
    // As the CLI reads DEPTH: a PNG depth needs no scale (the network normalises it).
    let depth_options = MapOptions {
        png_scale: Some(1.0),
        limits,
    };
    let depth_map = read_map(&depth, &depth_options).unwrap();
    let raw = [
        dir.join("rgb.f32"),
        dir.join("disp.f32"),
        dir.join("depth.f32"),
    ];
    write_raw(&raw[0], &image.rgb);
    write_raw(&raw[1], &disparity.values);
    write_raw(&raw[2], &depth_map.values);
    let (width, height) = (image.width.to_string(), image.height.to_string());

    for (_, program) in &programs {
        check_error_exits(program, &raw, dir);
    }
    if !gpu_available() {
        return;
    }

    // The CLI's outputs. Building it here would build the engine with yet another feature set
    // (minutes), so the test takes the one `cargo test -p dgor-gpu -p dgor-gpu-c` built.
    let cli = std::env::var_os("DGOR_CLI")
        .map(PathBuf::from)
        .unwrap_or_else(|| target.join(&profile).join("dgor-gpu"));
    check_cli_is_current(&cli, &root, &profile);
    let cli_outputs = [
        dir.join("cli-disp.exr"),
        dir.join("cli-occlusion.exr"),
        dir.join("cli-inverse-depth.exr"),
    ];
    step(
        "the CLI on the sample",
        Command::new(&cli)
            .arg("refine")
            .args([&left, &disp, &depth])
            .arg("-o")
            .arg(&cli_outputs[0])
            .arg("--occlusion")
            .arg(&cli_outputs[1])
            .arg("--inverse-depth")
            .arg(&cli_outputs[2]),
    );
    let expected: Vec<Vec<f32>> = cli_outputs
        .iter()
        .map(|p| read_map(p, &map_options).unwrap().values)
        .collect();

    let (what, program) = &programs[0];
    let outputs = [
        dir.join("c-disp.f32"),
        dir.join("c-occlusion.f32"),
        dir.join("c-inverse-depth.f32"),
    ];
    step(
        &format!("the example ({what}) on the sample"),
        Command::new(program)
            .args([&width, &height])
            .args(&raw)
            .args(&outputs),
    );
    for (name, (output, expected)) in ["refined disparity", "occlusion", "inverse depth"]
        .iter()
        .zip(outputs.iter().zip(&expected))
    {
        assert_bit_identical(&format!("{what}: {name}"), &read_raw(output), expected);
    }
}
