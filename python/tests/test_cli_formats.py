"""The CLI reads the field's formats as their real writers produce them: a frame whose maps are
written fresh by tifffile, cv2.imwrite and numpy (both byte orders, both memory orders, float32
and float64) refines to exactly the same disparity as the same frame given as OpenEXR, and a Q
matrix saved by cv2.FileStorage (YAML and XML) gives exactly the same point cloud as the same Q
as 16 bare numbers.

Runs the built binary (target/release/dgor-gpu, or $DGOR_GPU_BIN; `cargo test --release` or
`cargo build --release` builds it) on a Vulkan adapter (lavapipe on a plain CPU). Without the
binary or an adapter the tests skip, unless DGOR_REQUIRE_GPU=1 (CI), which makes them fail.
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import cv2
import numpy as np
import OpenEXR
import pytest
import tifffile

ROOT = Path(__file__).resolve().parents[2]
H, W = 16, 24


def _binary() -> Path:
    if os.environ.get("DGOR_GPU_BIN"):
        return Path(os.environ["DGOR_GPU_BIN"])
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    if not target.is_absolute():
        target = ROOT / target
    return target / "release" / "dgor-gpu"


def _unavailable(reason: str):
    if os.environ.get("DGOR_REQUIRE_GPU") == "1":
        pytest.fail(f"DGOR_REQUIRE_GPU=1 but {reason}")
    pytest.skip(reason)


@pytest.fixture(scope="module")
def dgor() -> Path:
    binary = _binary()
    if not binary.is_file():
        _unavailable(f"{binary} is not built (run `cargo build --release`)")
    devices = subprocess.run([str(binary), "devices"], capture_output=True, text=True)
    if devices.returncode != 0:
        _unavailable(f"`dgor-gpu devices` finds no adapter: {devices.stderr.strip()}")
    return binary


def _run(binary: Path, *args) -> subprocess.CompletedProcess:
    return subprocess.run([str(binary), *map(str, args)], capture_output=True, text=True,
                          stdin=subprocess.DEVNULL, timeout=300)


def _frame() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A left image (8-bit BGR), a coarse disparity (10…20 px, a hole of NaN) and a depth."""
    y, x = np.mgrid[0:H, 0:W].astype(np.float32)
    left = np.stack([x * 9, y * 13, (x + y) * 5], axis=-1).astype(np.uint8)
    disparity = (10 + 10 * x / W + 2 * np.sin(y / 3)).astype(np.float32)
    disparity[5:9, 7:11] = np.nan
    depth = (50 + 40 * x / W + 3 * np.cos(y / 4)).astype(np.float32)
    return left, disparity, depth


def _write_exr(path: Path, a: np.ndarray) -> None:
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, {"Y": a}) as f:
        f.write(str(path))


def _read_exr(path: Path) -> np.ndarray:
    with OpenEXR.File(str(path)) as f:
        return np.array(f.channels()["Y"].pixels)


def _npy(path: Path, a: np.ndarray, dtype: str, fortran: bool) -> Path:
    a = a.astype(np.dtype(dtype))
    np.save(path, np.asfortranarray(a) if fortran else np.ascontiguousarray(a))
    return path


def _q() -> np.ndarray:
    """Q from cv2.stereoRectify: f = 30 px, principal point (11.5, 7.5), baseline 4.4 mm."""
    k = np.array([[30.0, 0.0, 11.5], [0.0, 30.0, 7.5], [0.0, 0.0, 1.0]])
    d = np.zeros((1, 5))
    t = np.array([[-4.4], [0.0], [0.0]])
    return cv2.stereoRectify(k, d, k, d, (W, H), np.eye(3), t, flags=cv2.CALIB_ZERO_DISPARITY,
                             alpha=0)[4]


def _file_storage(path: Path, q: np.ndarray) -> Path:
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    fs.write("K1", np.eye(3))
    fs.write("Q", q)
    fs.release()
    return path


def test_tiff_npy_and_file_storage_equal_exr_and_bare_numbers(dgor: Path, tmp_path: Path):
    left, disparity, depth = _frame()
    cv2.imwrite(str(tmp_path / "left.png"), left)
    _write_exr(tmp_path / "disp.exr", disparity)
    _write_exr(tmp_path / "depth.exr", depth)
    q = _q()
    np.savetxt(tmp_path / "q.txt", q, fmt="%.17g")

    tifffile.imwrite(tmp_path / "disp_tifffile.tif", disparity)
    tifffile.imwrite(tmp_path / "depth_tifffile_be.tif", depth, byteorder=">")
    cv2.imwrite(str(tmp_path / "disp_opencv.tif"), disparity)
    cases = {  # name: (disparity, depth, Q file)
        "exr": (tmp_path / "disp.exr", tmp_path / "depth.exr", tmp_path / "q.txt"),
        "tifffile+npy_f8_be_F": (
            tmp_path / "disp_tifffile.tif",
            _npy(tmp_path / "depth_f8_be_F.npy", depth, ">f8", fortran=True),
            _file_storage(tmp_path / "q.yml", q)),
        "opencv_tif+npy_f4_le_C": (
            tmp_path / "disp_opencv.tif",
            _npy(tmp_path / "depth_f4_le_C.npy", depth, "<f4", fortran=False),
            _file_storage(tmp_path / "q.xml", q)),
        "npy_f4_be_F+tifffile_be": (
            _npy(tmp_path / "disp_f4_be_F.npy", disparity, ">f4", fortran=True),
            tmp_path / "depth_tifffile_be.tif",
            tmp_path / "q.yml"),
        "npy_f8_le_C+npy_f4_be_C": (
            _npy(tmp_path / "disp_f8_le_C.npy", disparity, "<f8", fortran=False),
            _npy(tmp_path / "depth_f4_be_C.npy", depth, ">f4", fortran=False),
            tmp_path / "q.xml"),
    }
    results = {}
    for name, (disp, dep, q_file) in cases.items():
        out, ply = tmp_path / f"{name}.refined.exr", tmp_path / f"{name}.ply"
        proc = _run(dgor, "refine", tmp_path / "left.png", disp, dep, "-o", out,
                    "--ply", ply, "--q-matrix", q_file)
        assert proc.returncode == 0, f"{name}: exit {proc.returncode}\n{proc.stderr}"
        # The hole is reported the same way whatever the format.
        assert "16 of 384 disparity pixels are invalid" in proc.stderr, f"{name}: {proc.stderr}"
        assert "XDG_RUNTIME_DIR" not in proc.stderr, proc.stderr
        results[name] = (_read_exr(out), ply.read_bytes())

    expected, cloud = results.pop("exr")
    assert expected.shape == (H, W) and np.isfinite(expected).all()
    assert len(cloud) > 200
    for name, (refined, ply) in results.items():
        diff = np.abs(refined.astype(np.float64) - expected).max()
        assert np.array_equal(refined, expected), f"{name}: max |refined − EXR's| = {diff}"
        assert ply == cloud, f"{name}: the point cloud differs from the bare Q's"


def test_unsupported_maps_are_refused_naming_the_file(dgor: Path, tmp_path: Path):
    left, disparity, depth = _frame()
    cv2.imwrite(str(tmp_path / "left.png"), left)
    _write_exr(tmp_path / "depth.exr", depth)
    rgb = tmp_path / "xyz.tif"
    tifffile.imwrite(rgb, np.stack([disparity] * 3, axis=-1), photometric="rgb")
    ints = tmp_path / "codes.npy"
    np.save(ints, np.nan_to_num(disparity).astype(np.int32))
    for path, reason in ((rgb, "must have one channel"), (ints, "'<i4' (int32)")):
        proc = _run(dgor, "refine", tmp_path / "left.png", path, tmp_path / "depth.exr",
                    "-o", tmp_path / "out.exr")
        errors = [line for line in proc.stderr.splitlines() if line.startswith("error:")]
        assert proc.returncode == 2, proc.stderr
        assert len(errors) == 1 and str(path) in errors[0] and reason in errors[0], proc.stderr
        assert "panicked" not in proc.stderr
    assert not (tmp_path / "out.exr").exists()
