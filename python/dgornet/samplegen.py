"""The README sample's generator: one synthetic 320×256 stereo-laparoscopy-like frame, a bumpy
tissue surface with a surgical tool in front of it seen by a stereo camera (focal 300 px,
baseline 5 mm), with the inputs a user would bring:

- the left image (shaded tissue with vessels, a metal shaft), 8-bit RGB;
- a coarse disparity as a stereo matcher leaves it: noisy, with the left border and half of
  the occluded band invalid (0), the other half fattened from the tool, and NaN at specular
  highlights;
- a monocular depth up to scale and shift, smooth at edges;
- the true disparity and the occluded pixels.

It is a different renderer than `synthdata` (the training generator), so it measures the domain
gap. `make_frame(SAMPLE_SEED)` is `samples/` (python/tools/make_samples.py writes it);
`make_frame(seed, vary=True)` also moves the tool and the tissue (the `samples` evaluation set
of `dgornet.evalsets`).
"""

from __future__ import annotations

import cv2
import numpy as np

SAMPLE_SEED = 20261212

H, W = 256, 320
FOCAL_PX, BASELINE_MM = 300.0, 5.0


def smooth_noise(rng: np.random.Generator, sigma: float) -> np.ndarray:
    n = cv2.GaussianBlur(rng.standard_normal((H, W)), (0, 0), sigma)
    return n / (np.abs(n).max() + 1e-12)


def tool_pose(vary: np.random.Generator | None):
    """(tissue depth offset, tilt, tool start, tool end, radius, tool depth at start, tool depth
    slope): the README sample's, or drawn from `vary`."""
    if vary is None:
        p0, p1 = np.array([W + 30.0, H * 0.98]), np.array([W * 0.42, H * 0.40])
        return 95.0, 0.06, p0, p1, 20.0, 42.0, 14.0
    side = vary.integers(3)
    if side == 0:    # from the bottom right, as the sample
        p0 = np.array([W + 30.0, H * vary.uniform(0.6, 1.0)])
    elif side == 1:  # from the bottom
        p0 = np.array([W * vary.uniform(0.2, 0.8), H + 30.0])
    else:            # from the right
        p0 = np.array([W + 30.0, H * vary.uniform(0.1, 0.6)])
    p1 = np.array([W * vary.uniform(0.25, 0.6), H * vary.uniform(0.25, 0.6)])
    return (vary.uniform(80.0, 115.0), vary.uniform(-0.1, 0.1), p0, p1, vary.uniform(12.0, 26.0),
            vary.uniform(36.0, 55.0), vary.uniform(5.0, 20.0))


def scene(rng: np.random.Generator, vary: np.random.Generator | None = None):
    z0, tilt, p0, p1, radius, z_start, z_slope = tool_pose(vary)
    yy, xx = np.mgrid[0:H, 0:W].astype(np.float64)
    z_tissue = (z0 - tilt * (yy - H / 2) + 8.0 * np.sin(xx / 45 + 0.7) * np.cos(yy / 38)
                + 4.0 * smooth_noise(rng, 12))
    # The tool: a cylinder whose axis runs from beyond the border towards the middle.
    axis = (p1 - p0) / np.linalg.norm(p1 - p0)
    rel = np.stack([xx - p0[0], yy - p0[1]], axis=-1)
    along = np.clip(rel @ axis, 0, np.linalg.norm(p1 - p0))
    closest = p0 + along[..., None] * axis
    dist = np.linalg.norm(np.stack([xx, yy], axis=-1) - closest, axis=-1)
    t = along / np.linalg.norm(p1 - p0)
    z_axis = z_start + z_slope * t  # nearer at the entry, farther at the tip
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


def make_frame(seed: int = SAMPLE_SEED, vary: bool = False) -> dict:
    """left uint8 [H,W,3], coarse float64 (0 / NaN = no match), mono float32, gt float64,
    hidden bool (occluded), tool bool."""
    rng = np.random.default_rng(seed)
    pose_rng = np.random.default_rng([seed, 1]) if vary else None
    z, tool, across = scene(rng, pose_rng)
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

    return dict(left=left, coarse=coarse, mono=mono, gt=gt, hidden=hidden, tool=tool)
