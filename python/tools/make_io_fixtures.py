"""Writes the small files in tests/data/io/ with writers other than dgor-gpu's own: the OpenEXR
Python bindings, OpenCV and plain numpy. The CLI tests read them back and compare with PATTERN.

Usage, from the repository root (needs numpy, OpenEXR and opencv-python-headless):
    python python/tools/make_io_fixtures.py [--out tests/data/io]

The files are committed; rerun this only to change them (and say so in tests/data/io/README.md).
"""

from __future__ import annotations

import argparse
import struct
import zlib
from pathlib import Path

import cv2
import numpy as np
import OpenEXR

H, W = 6, 8
# 1 + 0.25·k for k = 0…47: exact in f16, f32 and 8.8 fixed point (×256 fits u16).
PATTERN = (1.0 + 0.25 * np.arange(H * W, dtype=np.float64)).reshape(H, W)


def exr(path: Path, channels: dict[str, np.ndarray], compression) -> None:
    header = {"compression": compression, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, channels) as f:
        f.write(str(path))


def pfm_numpy(path: Path, a: np.ndarray, big_endian: bool, colour: bool) -> None:
    """A PFM the way many research scripts write it: header, then rows bottom to top."""
    data = np.stack([a, a + 100.0, a + 200.0], axis=-1) if colour else a
    dtype = ">f4" if big_endian else "<f4"
    scale = 1.0 if big_endian else -1.0
    with open(path, "wb") as f:
        f.write(f"{'PF' if colour else 'Pf'}\n{W} {H}\n{scale}\n".encode())
        f.write(np.flipud(data).astype(dtype).tobytes())


def png_chunk(kind: bytes, payload: bytes) -> bytes:
    return (struct.pack(">I", len(payload)) + kind + payload
            + struct.pack(">I", zlib.crc32(kind + payload) & 0xFFFFFFFF))


def png_with_size(path: Path, width: int, height: int) -> None:
    """A PNG whose header claims `width×height` (16-bit grey) but holds one tiny IDAT."""
    ihdr = struct.pack(">IIBBBBB", width, height, 16, 0, 0, 0, 0)
    data = (b"\x89PNG\r\n\x1a\n" + png_chunk(b"IHDR", ihdr)
            + png_chunk(b"IDAT", zlib.compress(b"\0" * 64)) + png_chunk(b"IEND", b""))
    path.write_bytes(data)


def exr_with_data_window(src: Path, dst: Path, x_max: int, y_max: int) -> None:
    """Copy of an EXR with its dataWindow attribute patched (the header lies about the size)."""
    data = bytearray(src.read_bytes())
    key = b"dataWindow\0box2i\0"
    at = data.index(key) + len(key) + 4  # skip the attribute's byte count
    data[at:at + 16] = struct.pack("<iiii", 0, 0, x_max, y_max)
    dst.write_bytes(bytes(data))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", default="tests/data/io")
    out = Path(parser.parse_args().out)
    out.mkdir(parents=True, exist_ok=True)
    f32 = PATTERN.astype(np.float32)
    f16 = PATTERN.astype(np.float16)

    compressions = {"none": OpenEXR.NO_COMPRESSION, "zip": OpenEXR.ZIP_COMPRESSION,
                    "piz": OpenEXR.PIZ_COMPRESSION}
    for name, c in compressions.items():
        exr(out / f"float_{name}_Y.exr", {"Y": f32}, c)
        # R, G, B: the reader must pick R.
        exr(out / f"half_{name}_R.exr", {"R": f16, "G": (f16 * 2), "B": (f16 * 3)}, c)
    exr(out / "half_zip_Y.exr", {"Y": f16}, OpenEXR.ZIP_COMPRESSION)
    exr(out / "float_piz_R.exr", {"R": f32, "G": f32 * 2}, OpenEXR.PIZ_COMPRESSION)
    exr(out / "single_channel_named_foo.exr", {"foo": f32}, OpenEXR.ZIP_COMPRESSION)
    exr(out / "channels_G_B_only.exr", {"G": f32, "B": f32}, OpenEXR.ZIP_COMPRESSION)
    exr_with_data_window(out / "float_none_Y.exr", out / "huge_data_window.exr", 199_999, 199_999)

    # OpenCV's own PFM writer, and numpy ones in both byte orders and with three channels.
    cv2.imwrite(str(out / "pattern_opencv.pfm"), f32)
    pfm_numpy(out / "pattern_numpy_be.pfm", PATTERN, big_endian=True, colour=False)
    pfm_numpy(out / "pattern_numpy_rgb.pfm", PATTERN, big_endian=False, colour=True)

    # KITTI convention: disparity × 256 in a 16-bit grey PNG (OpenCV writer).
    cv2.imwrite(str(out / "pattern_x256.png"), np.round(PATTERN * 256).astype(np.uint16))
    png_with_size(out / "huge_header.png", 300_000, 300_000)
    png_with_size(out / "zero_width.png", 0, 6)

    # Left images in the layouts the reader accepts (OpenCV stores BGR).
    yy, xx = np.mgrid[0:H, 0:W]
    rgb8 = np.stack([xx * 30, yy * 40, np.full_like(xx, 200)], axis=-1).astype(np.uint8)
    cv2.imwrite(str(out / "left_rgb8.png"), rgb8[..., ::-1])
    cv2.imwrite(str(out / "left_rgba8.png"),
                np.concatenate([rgb8[..., ::-1], np.full((H, W, 1), 77, np.uint8)], axis=-1))
    cv2.imwrite(str(out / "left_grey16.png"), (xx * 8000 + yy * 100).astype(np.uint16))
    cv2.imwrite(str(out / "left_rgb16.tif"), (rgb8[..., ::-1].astype(np.uint16) * 257))
    cv2.imwrite(str(out / "left.jpg"), rgb8[..., ::-1], [cv2.IMWRITE_JPEG_QUALITY, 95])
    for p in sorted(out.iterdir()):
        print(f"{p}  {p.stat().st_size} bytes")


if __name__ == "__main__":
    main()
