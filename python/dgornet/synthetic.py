"""Deterministic synthetic frames (image, coarse disparity, monocular depth) for fixtures and
BatchNorm calibration. Values are rounded to float32, the precision the fixtures store, so
whatever is computed from them can be reproduced from the stored inputs.
"""

from __future__ import annotations

import numpy as np

CORRUPTIONS = ("nan", "+inf", "-inf", "zero", "negative")


def smooth_field(rng: np.random.Generator, h: int, w: int, waves: int = 4) -> np.ndarray:
    """A sum of random low-frequency plane waves plus a little noise, rescaled to [0, 1]."""
    yy, xx = np.meshgrid(np.arange(h) / max(h, 8), np.arange(w) / max(w, 8), indexing="ij")
    f = np.zeros((h, w))
    for _ in range(waves):
        ky, kx = rng.uniform(-2.5, 2.5, size=2) * np.pi
        f += rng.uniform(0.5, 1.0) * np.sin(ky * yy + kx * xx + rng.uniform(0, 2 * np.pi))
    f += 0.1 * rng.standard_normal((h, w))
    lo, hi = f.min(), f.max()
    return (f - lo) / (hi - lo) if hi > lo else np.full((h, w), 0.5)


def corrupt(rng: np.random.Generator, a: np.ndarray, fraction: float = 0.04) -> np.ndarray:
    """Overwrite a few pixels with each invalid kind: NaN, +Inf, −Inf, 0 and a negative."""
    a = a.copy()
    flat = a.reshape(-1)
    per_kind = max(1, int(round(fraction * flat.size)))
    idx = rng.permutation(flat.size)[: per_kind * len(CORRUPTIONS)]
    values = {"nan": np.nan, "+inf": np.inf, "-inf": -np.inf, "zero": 0.0}
    for k, kind in enumerate(CORRUPTIONS):
        chosen = idx[k * per_kind:(k + 1) * per_kind]
        flat[chosen] = values[kind] if kind in values else -rng.uniform(1.0, 50.0, chosen.size)
    return a


def frame(rng: np.random.Generator, h: int, w: int, depth_kind: str = "depth",
          with_invalid: bool = True) -> dict[str, np.ndarray]:
    """`rgb [H,W,3]` in [0,1], `disparity [H,W]` ≈ 5..60 px, `depth [H,W]` ≈ 40..150 (or its
    inverse up to an arbitrary scale when depth_kind is "inverse"), all float32."""
    rgb = np.stack([smooth_field(rng, h, w) for _ in range(3)], axis=-1)
    disparity = 5.0 + 55.0 * smooth_field(rng, h, w, waves=2)
    # Depth roughly follows 1/disparity, as a monocular net would, but with its own errors.
    closeness = np.clip(0.8 * (disparity - 5.0) / 55.0 + 0.2 * smooth_field(rng, h, w), 0, 1)
    depth = 150.0 - 110.0 * closeness
    mono = depth if depth_kind == "depth" else rng.uniform(0.5, 2.0) * 100.0 / depth
    if with_invalid:
        disparity = corrupt(rng, disparity)
        mono = corrupt(rng, mono)
    return {
        "rgb": rgb.astype(np.float32),
        "disparity": disparity.astype(np.float32),
        "depth": mono.astype(np.float32),
    }
