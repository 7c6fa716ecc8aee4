"""Writes samples/: one synthetic 320×256 stereo-laparoscopy-like frame for the README's run
command. A bumpy tissue surface with a surgical tool in front of it, seen by a stereo camera
(focal 300 px, baseline 5 mm), gives:

    left.png      the left image, 8-bit RGB (shaded tissue with vessels, a metal shaft)
    disp.exr      a coarse disparity as a stereo matcher leaves it: noisy, with the left border
                  and half of the occluded band invalid (0), the other half fattened from the tool,
                  and NaN at specular highlights (float32, channel Y, ZIP)
    depth.exr     a monocular depth up to scale and shift, smooth at edges (half, channel Y, ZIP)
    gt.exr        the true disparity (float32, channel Y, ZIP), for `dgor-gpu eval`
    occluded.png  the pixels the right camera cannot see (255), for `eval --mask`

Usage, from the repository root (needs numpy, OpenEXR and opencv-python-headless):
    python python/tools/make_samples.py [--out samples]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np
import OpenEXR

H, W = 256, 320
FOCAL_PX, BASELINE_MM = 300.0, 5.0


def smooth_noise(rng: np.random.Generator, sigma: float) -> np.ndarray:
    n = cv2.GaussianBlur(rng.standard_normal((H, W)), (0, 0), sigma)
    return n / (np.abs(n).max() + 1e-12)


def scene(rng: np.random.Generator):
    yy, xx = np.mgrid[0:H, 0:W].astype(np.float64)
    z_tissue = (95.0 - 0.06 * (yy - H / 2) + 8.0 * np.sin(xx / 45 + 0.7) * np.cos(yy / 38)
                + 4.0 * smooth_noise(rng, 12))
    # The tool: a cylinder whose axis runs from beyond the bottom-right corner to the middle.
    p0, p1 = np.array([W + 30.0, H * 0.98]), np.array([W * 0.42, H * 0.40])
    axis = (p1 - p0) / np.linalg.norm(p1 - p0)
    rel = np.stack([xx - p0[0], yy - p0[1]], axis=-1)
    along = np.clip(rel @ axis, 0, np.linalg.norm(p1 - p0))
    closest = p0 + along[..., None] * axis
    dist = np.linalg.norm(np.stack([xx, yy], axis=-1) - closest, axis=-1)
    radius = 20.0
    t = along / np.linalg.norm(p1 - p0)
    z_axis = 42.0 + 14.0 * t  # nearer at the entry, farther at the tip
    tool = (dist < radius) & (rel @ axis <= np.linalg.norm(p1 - p0) + 1e-9)
    bulge = np.sqrt(np.clip(radius ** 2 - dist ** 2, 0, None)) * z_axis / FOCAL_PX
    z_tool = z_axis - bulge
    z = np.where(tool, z_tool, z_tissue)
    across = np.where(tool, dist / radius, 0.0)
    return z, tool, across


def occlusion(disparity: np.ndarray) -> np.ndarray:
    """Left-view pixels with no match in the right view: off the frame, or hidden behind a
    nearer pixel further right that lands on or left of the same right-view column."""
    xs = np.arange(W)[None, :]
    target = xs - disparity
    hidden = np.zeros_like(disparity, dtype=bool)
    for y in range(H):
        running = np.inf
        for x in range(W - 1, -1, -1):
            if running < target[y, x] - 0.5:
                hidden[y, x] = True
            running = min(running, target[y, x])
    return hidden | (target < 0)


def render(rng: np.random.Generator, z: np.ndarray, tool: np.ndarray, across: np.ndarray):
    gy, gx = np.gradient(z)
    normal = np.stack([-gx * FOCAL_PX / z, -gy * FOCAL_PX / z, np.ones_like(z)], axis=-1)
    # The tool's surface normal turns away from the camera towards its silhouette.
    normal[tool, 2] = np.sqrt(np.clip(1 - across[tool] ** 2, 0.05, 1))
    normal /= np.linalg.norm(normal, axis=-1, keepdims=True)
    lambert = np.clip(normal[..., 2], 0, 1)
    falloff = np.clip((80.0 / z) ** 1.5, 0, 1.5)
    texture = 0.85 + 0.15 * smooth_noise(rng, 3) + 0.08 * smooth_noise(rng, 1)
    warp = smooth_noise(rng, 12) * 60
    yy, xx = np.mgrid[0:H, 0:W]
    vessels = (np.abs(np.sin((xx + warp) / 31.0 + (yy - warp) / 47.0)) < 0.05) | (
        np.abs(np.sin((yy + 1.3 * warp) / 41.0)) < 0.035)
    albedo = np.empty((H, W, 3))
    albedo[:] = [0.78, 0.33, 0.30]
    albedo *= texture[..., None]
    albedo[vessels] *= [0.55, 0.35, 0.40]
    albedo[tool] = [0.36, 0.37, 0.40]
    shininess = np.where(tool, 40.0, 200.0)
    specular = np.where(tool, 0.35, 0.5) * lambert ** shininess
    rgb = albedo * (lambert * falloff)[..., None] + specular[..., None]
    rgb = np.clip(rgb, 0, 1) ** (1 / 2.2)
    return (rgb * 255 + 0.5).astype(np.uint8), specular > 0.3


def exr(path: Path, values: np.ndarray) -> None:
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, {"Y": values}) as f:
        f.write(str(path))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", default="samples")
    out = Path(parser.parse_args().out)
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(20261212)

    z, tool, across = scene(rng)
    gt = FOCAL_PX * BASELINE_MM / z
    hidden = occlusion(gt)
    left, highlights = render(rng, z, tool, across)

    coarse = gt + 0.35 * rng.standard_normal((H, W)) + 0.6 * smooth_noise(rng, 6)
    # A matcher fattens the foreground into the occluded band or gives up there.
    fattened = cv2.dilate(np.where(tool, gt, 0).astype(np.float32), np.ones((1, 15), np.uint8))
    give_up = rng.random((H, W)) < 0.5
    coarse = np.where(hidden & give_up, 0.0, np.where(hidden & (fattened > 0), fattened, coarse))
    coarse[np.arange(W)[None, :].repeat(H, 0) < gt] = 0.0  # no match left of the frame
    coarse[highlights] = np.nan

    # Monocular depth up to scale and shift, with its own low-frequency error and soft edges.
    mono = cv2.GaussianBlur((0.8 * z / 100.0 + 0.3).astype(np.float32), (0, 0), 2.0)
    mono *= (1.0 + 0.04 * smooth_noise(rng, 30)).astype(np.float32)

    cv2.imwrite(str(out / "left.png"), left[..., ::-1])
    exr(out / "disp.exr", coarse.astype(np.float32))
    exr(out / "depth.exr", mono.astype(np.float16))
    exr(out / "gt.exr", gt.astype(np.float32))
    cv2.imwrite(str(out / "occluded.png"), (hidden * 255).astype(np.uint8))
    invalid = ~np.isfinite(coarse) | (coarse <= 0)
    print(f"disparity {np.nanmin(gt):.1f}–{np.nanmax(gt):.1f} px; occluded {hidden.mean():.1%}; "
          f"invalid coarse {invalid.mean():.1%}")
    for p in sorted(out.iterdir()):
        print(f"{p}  {p.stat().st_size} bytes")


if __name__ == "__main__":
    main()
