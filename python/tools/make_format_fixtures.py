"""Writes the small files in tests/data/formats/ with the writers the field uses: tifffile and
OpenCV for float TIFF maps, numpy for `.npy` maps, cv2.FileStorage for the Q matrix in YAML and
XML. The Rust tests (tests/cli_io.rs) read them back and compare with PATTERN and Q.

Usage, from the repository root (needs numpy, tifffile and opencv-python-headless):
    python python/tools/make_format_fixtures.py [--out tests/data/formats]

The files are committed; rerun this only to change them (and say so in
tests/data/formats/README.md).
"""

from __future__ import annotations

import argparse
import struct
from pathlib import Path

import cv2
import numpy as np
import tifffile

H, W = 3, 5
# 1 + 0.25·(W·row + col): exact in f16, f32 and f64, and as integer codes × 256 (u16) or × 4 (u8).
PATTERN = 1.0 + 0.25 * (W * np.arange(H)[:, None] + np.arange(W)[None, :])


def stereo_q() -> np.ndarray:
    """Q from cv2.stereoRectify for a rectified pair: f = 500 px, principal point (319.5, 239.5),
    baseline 4.4 mm along x, no distortion, 640×480."""
    k = np.array([[500.0, 0.0, 319.5], [0.0, 500.0, 239.5], [0.0, 0.0, 1.0]])
    d = np.zeros((1, 5))
    r = np.eye(3)
    t = np.array([[-4.4], [0.0], [0.0]])
    _, _, _, _, q, _, _ = cv2.stereoRectify(k, d, k, d, (640, 480), r, t,
                                            flags=cv2.CALIB_ZERO_DISPARITY, alpha=0)
    return q


def file_storage(path: Path, nodes: dict[str, object]) -> None:
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    for name, value in nodes.items():
        fs.write(name, value)
    fs.release()


def tiff_with_size(path: Path, width: int, height: int) -> None:
    """A little-endian float32 TIFF whose IFD claims `width×height` but holds 4 bytes of data."""
    tags = [  # (tag, type, count, value); type 3 = SHORT, 4 = LONG
        (256, 4, 1, width), (257, 4, 1, height), (258, 3, 1, 32), (259, 3, 1, 1),
        (262, 3, 1, 1), (273, 4, 1, 8 + 2 + 12 * 10 + 4), (277, 3, 1, 1),
        (278, 4, 1, height), (279, 4, 1, 4), (339, 3, 1, 3),
    ]
    ifd = struct.pack("<H", len(tags))
    for tag, kind, count, value in tags:
        packed = struct.pack("<HI", value, 0)[:4] if kind == 3 else struct.pack("<I", value)
        ifd += struct.pack("<HHI", tag, kind, count) + packed
    path.write_bytes(b"II*\0" + struct.pack("<I", 8) + ifd + struct.pack("<I", 0)
                     + b"\0\0\x80\x3f")


def npy_with_shape(path: Path, shape: tuple[int, ...]) -> None:
    """A `.npy` whose header claims `shape` (float32) but holds 4 bytes of data."""
    with open(path, "wb") as f:
        np.lib.format.write_array_header_1_0(
            f, {"descr": "<f4", "fortran_order": False, "shape": shape})
        f.write(np.float32(1.0).tobytes())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", default="tests/data/formats")
    out = Path(parser.parse_args().out)
    out.mkdir(parents=True, exist_ok=True)
    f32 = PATTERN.astype(np.float32)

    # TIFF maps: tifffile (as our trainer and most Python code write them) and OpenCV.
    tifffile.imwrite(out / "tiff_f32_tifffile.tif", f32)
    tifffile.imwrite(out / "tiff_f32_be_tifffile.tif", f32, byteorder=">")
    tifffile.imwrite(out / "tiff_f32_zlib_tifffile.tif", f32, compression="zlib")
    tifffile.imwrite(out / "tiff_f32_tiled_tifffile.tif", f32, tile=(16, 16))
    tifffile.imwrite(out / "tiff_f64_tifffile.tif", PATTERN.astype(np.float64))
    tifffile.imwrite(out / "tiff_f16_tifffile.tif", PATTERN.astype(np.float16))
    tifffile.imwrite(out / "tiff_u16_x256_tifffile.tif", (PATTERN * 256).astype(np.uint16))
    tifffile.imwrite(out / "tiff_u8_x4_tifffile.tif", (PATTERN * 4).astype(np.uint8))
    cv2.imwrite(str(out / "tiff_f32_opencv.tif"), f32)
    # LZW; OpenCV adds the floating-point predictor (3) to float data.
    cv2.imwrite(str(out / "tiff_f32_lzw_opencv.tif"), f32, [cv2.IMWRITE_TIFF_COMPRESSION, 5])
    # Refused: three float channels (SCARED's X, Y, Z depth) and signed integers.
    tifffile.imwrite(out / "tiff_rgb_f32_tifffile.tif", np.stack([f32, f32, f32], axis=-1),
                     photometric="rgb")
    tifffile.imwrite(out / "tiff_i16_tifffile.tif", (PATTERN * 4).astype(np.int16))
    tiff_with_size(out / "tiff_huge_header.tif", 300000, 300000)

    # .npy maps: both byte orders, both memory orders, float32 and float64, versions 1–3.
    for dtype, tag in ((np.float32, "f4"), (np.float64, "f8")):
        for order_name, order in (("le", "<"), ("be", ">")):
            a = PATTERN.astype(np.dtype(dtype).newbyteorder(order))
            np.save(out / f"npy_{tag}_{order_name}_c.npy", np.ascontiguousarray(a))
            np.save(out / f"npy_{tag}_{order_name}_f.npy", np.asfortranarray(a))
    np.save(out / "npy_f4_hw1.npy", f32[:, :, None])
    for version in ((2, 0), (3, 0)):
        with open(out / f"npy_f4_v{version[0]}.npy", "wb") as f:
            np.lib.format.write_array(f, f32, version=version)
    # Refused: an integer dtype, a 3-D stack, a header claiming 300000×300000.
    np.save(out / "npy_i4.npy", (PATTERN * 4).astype(np.int32))
    np.save(out / "npy_stack.npy", np.stack([f32, f32]))
    npy_with_shape(out / "npy_huge_header.npy", (300000, 300000))

    # The Q matrix, as cv2.FileStorage writes it beside the rest of a stereo calibration.
    q = stereo_q()
    k = np.array([[500.0, 0.0, 319.5], [0.0, 500.0, 239.5], [0.0, 0.0, 1.0]])
    calibration = {"K1": k, "D1": np.zeros((1, 5)), "K2": k, "D2": np.zeros((1, 5)),
                   "R": np.eye(3), "T": np.array([[-4.4], [0.0], [0.0]]),
                   "image_width": 640, "image_height": 480, "camera": "synthetic pair",
                   "Q": q}
    file_storage(out / "q_opencv.yml", calibration)
    file_storage(out / "q_opencv.xml", calibration)
    # No node named Q: the only 4×4 matrix is taken. Stored as float32 (dt: f).
    file_storage(out / "q_unnamed_f32.yml", {"K1": k, "disparity_to_depth": q.astype(np.float32)})
    file_storage(out / "q_unnamed_f32.xml", {"K1": k, "disparity_to_depth": q.astype(np.float32)})
    # Two 4×4 matrices and no Q: refused (which one is Q?).
    file_storage(out / "q_ambiguous.yml", {"A": q, "B": np.eye(4)})
    # The same Q as 16 bare numbers, exactly (17 significant digits): the expected values.
    np.savetxt(out / "q_bare.txt", q, fmt="%.17g")


if __name__ == "__main__":
    main()
