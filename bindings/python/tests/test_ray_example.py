"""examples/python/ray_sequences.py on a local Ray instance (2 CPUs, 2 worker actors): its
outputs equal the CLI's sequence mode bit for bit, and a rerun refines only what is missing."""

import subprocess
import sys

import numpy as np
import pytest

import dgor_gpu

pytest.importorskip("ray")
cv2 = pytest.importorskip("cv2")

FRAMES = 4


@pytest.fixture(scope="module")
def sequence(repo, sample, tmp_path_factory):
    """Four frames cut from the README sample at different offsets, as a matcher would write
    them: 8-bit PNG left images, EXR disparity and depth."""
    root = tmp_path_factory.mktemp("sequence")
    left, disparity, depth = sample
    for folder in ("left", "disp", "depth"):
        (root / folder).mkdir()
    for i in range(FRAMES):
        crop = (slice(4 * i, 4 * i + 160), slice(12 * i, 12 * i + 224))
        rgb8 = np.round(left[crop] * 255).astype(np.uint8)
        cv2.imwrite(str(root / "left" / f"frame{i:03d}.png"), rgb8[:, :, ::-1])
        dgor_gpu.write_map(root / "disp" / f"frame{i:03d}.exr", disparity[crop])
        dgor_gpu.write_map(root / "depth" / f"frame{i:03d}.exr", depth[crop])
    return root


def run_example(repo, sequence, out_dir):
    script = repo / "examples" / "python" / "ray_sequences.py"
    return subprocess.run(
        [sys.executable, script, "--left-dir", sequence / "left", "--disp-dir", sequence / "disp",
         "--depth-dir", sequence / "depth", "--out-dir", out_dir, "--workers", "2",
         "--num-cpus", "2"],
        capture_output=True, text=True, timeout=600,
    )


def test_ray_outputs_equal_the_cli_and_reruns_skip_finished_frames(
        refiner, cli, repo, sequence, tmp_path):
    cli_out, ray_out = tmp_path / "cli", tmp_path / "ray"
    subprocess.run(
        [cli, "refine", "--left-dir", sequence / "left", "--disp-dir", sequence / "disp",
         "--depth-dir", sequence / "depth", "--out-dir", cli_out],
        check=True, capture_output=True,
    )
    run = run_example(repo, sequence, ray_out)
    assert run.returncode == 0, run.stderr[-3000:]
    assert f"refined {FRAMES} frames" in run.stderr, run.stderr[-3000:]
    names = sorted(p.name for p in ray_out.iterdir())
    assert names == [f"frame{i:03d}.refined.exr" for i in range(FRAMES)]  # no temporary left
    for name in names:
        ours = dgor_gpu.read_map(ray_out / name)
        theirs = dgor_gpu.read_map(cli_out / name)
        assert np.array_equal(ours.view(np.uint32), theirs.view(np.uint32)), name

    # A rerun after losing one output refines that frame alone and leaves the others untouched.
    kept = {n: (ray_out / n).stat().st_mtime_ns for n in names[1:]}
    (ray_out / names[0]).unlink()
    again = run_example(repo, sequence, ray_out)
    assert again.returncode == 0, again.stderr[-3000:]
    assert f"refined 1 frames" in again.stderr and f"{FRAMES - 1} were already done" in again.stderr
    assert {n: (ray_out / n).stat().st_mtime_ns for n in names[1:]} == kept
    restored = dgor_gpu.read_map(ray_out / names[0])
    assert np.array_equal(restored, dgor_gpu.read_map(cli_out / names[0]))

    # Nothing left to do: no Ray start at all.
    done = run_example(repo, sequence, ray_out)
    assert done.returncode == 0 and "already refined" in done.stderr


def test_bad_folders_are_one_clear_error(repo, tmp_path):
    run = run_example(repo, tmp_path / "nowhere", tmp_path / "out")
    assert run.returncode != 0
    assert "not a folder" in run.stderr and "Traceback" not in run.stderr
