"""Per-frame preprocessing and postprocessing of docs/MODEL.md §2 and §5, and `refine`, the
whole single-frame pipeline. Host-side arithmetic is numpy float64; the network runs in the
model's own dtype.
"""

from __future__ import annotations

import math

import numpy as np
import torch

from .model import DGORNet

DEFAULT_IMAGE_MEAN = (0.5339, 0.3666, 0.4537)
DEFAULT_IMAGE_STD = (0.2006, 0.1978, 0.2128)
DEPTH_KINDS = ("depth", "inverse")
# MODEL.md §2 step 3b: "none" (format version 1) or "robust-affine" (version 2).
DEPTH_ALIGNMENTS = ("none", "robust-affine")
# MODEL.md §4.4: "none" (format versions 1, 2) or "trusted-dense" (version 3).
FILL_ALIGNMENTS = ("none", "trusted-dense")
FILL_DENSE_FRACTION = 0.98  # §4.4 runs only where this share of the frame has valid stereo
FILL_TRUST = 0.5            # §4.4 fits on the pixels whose stereo weight W exceeds this
# Network outputs with one channel; `refine` returns them as `[Hp, Wp]` planes (MODEL.md §8).
SINGLE_PLANE = ("mask_logit", "mask", "stereo_weight", "scale", "shift",
                "refined_inverse_depth_normalized", "refined_disparity_normalized")


def canvas_size(h: int, w: int) -> tuple[int, int]:
    """`(Hp, Wp)`: the next multiples of 4 (§2 step 4)."""
    if h < 1 or w < 1:
        raise ValueError(f"frame must be at least 1x1, got {h}x{w}")
    return 4 * math.ceil(h / 4), 4 * math.ceil(w / 4)


def position_map(hp: int, wp: int, n: int = 4) -> np.ndarray:
    """`P`, `[2N, Hp, Wp]` float64 (§2 step 5)."""
    if n < 0 or n % 2 != 0:
        raise ValueError(f"position_channels_per_axis must be even and >= 0, got {n}")
    y = (np.arange(hp, dtype=np.float64) + 1) / hp * (2 * math.pi)
    x = (np.arange(wp, dtype=np.float64) + 1) / wp * (2 * math.pi)
    p = np.empty((2 * n, hp, wp), dtype=np.float64)
    for k in range(n // 2):
        t = 10000.0 ** (2 * k / n)
        p[2 * k] = np.sin(y / t)[:, None]
        p[2 * k + 1] = np.cos(y / t)[:, None]
        p[n + 2 * k] = np.sin(x / t)[None, :]
        p[n + 2 * k + 1] = np.cos(x / t)[None, :]
    return p


def valid_mask(a: np.ndarray) -> np.ndarray:
    """Valid means finite and strictly positive (§1)."""
    a = np.asarray(a, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        return np.isfinite(a) & (a > 0)


def inverse_depth(mono: np.ndarray, depth_kind: str) -> np.ndarray:
    """`D_inv` of §2 step 2, float64; invalid input pixels stay invalid (set to NaN)."""
    if depth_kind not in DEPTH_KINDS:
        raise ValueError(f"depth_kind must be one of {DEPTH_KINDS}, got {depth_kind!r}")
    mono = np.asarray(mono, dtype=np.float64)
    valid = valid_mask(mono)
    out = np.full(mono.shape, np.nan)
    out[valid] = 1.0 / mono[valid] if depth_kind == "depth" else mono[valid]
    return out


def normalise_by_mean(a: np.ndarray, name: str) -> tuple[np.ndarray, float]:
    """`(a / mean over valid pixels, mean)` with invalid pixels set to 0 (§2 step 3)."""
    a = np.asarray(a, dtype=np.float64)
    valid = valid_mask(a)
    if not valid.any():
        raise ValueError(f"{name} has no valid pixel (finite and > 0); nothing to normalise by")
    mu = float(np.sum(a[valid], dtype=np.float64) / np.count_nonzero(valid))
    out = np.zeros(a.shape, dtype=np.float64)
    out[valid] = a[valid] / mu
    return out, mu


# §2 step 3b, depth alignment (checkpoint `depth_alignment` = "robust-affine").
ALIGN_PASSES = 4          # one plain least-squares fit, then three reweighted fits
ALIGN_CAUCHY_WIDTH = 1.0  # residuals are weighted 1 / (1 + (r / (width·σ))²)
ALIGN_SIGMA_FLOOR = 0.01  # σ never drops below 1 % of the mean disparity (normalised units)
ALIGN_MIN_PIXELS = 16
ALIGN_MIN_VARIANCE = 1e-8  # a weighted variance of d at or below this: no alignment


def align_depth_to_stereo(s: np.ndarray, d: np.ndarray, passes: int = ALIGN_PASSES,
                          width: float = ALIGN_CAUCHY_WIDTH,
                          prior: np.ndarray | None = None) -> tuple[float, float]:
    """`(a, c)` of the robust affine fit `s ≈ a·d + c` (MODEL.md §2 step 3b), float64.

    Over the frame's pixels where both s and d are valid (> 0): a least-squares fit, then
    `passes − 1` fits reweighted by Cauchy weights `1 / (1 + (r / (width·σ))²)` of the previous
    fit's residuals `r = s − a·d − c`, σ being the previous fit's weighted residual RMS (at least
    ALIGN_SIGMA_FLOOR). Moments are taken about 1 (s and d have mean 1). Returns (1, 0), no
    alignment, when fewer than ALIGN_MIN_PIXELS pixels qualify, when a fit is degenerate (the
    weighted variance of d at most ALIGN_MIN_VARIANCE) or when the final slope is not positive
    and finite.

    `prior` (≥ 0, optional; not part of MODEL.md) multiplies every pixel's weight, and pixels
    whose prior is not positive and finite are left out; without it every weight starts at 1.
    """
    s = np.asarray(s, np.float64)
    d = np.asarray(d, np.float64)
    m = (s > 0) & (d > 0)
    if prior is not None:
        prior = np.asarray(prior, np.float64)
        m &= (prior > 0) & np.isfinite(prior)
    if np.count_nonzero(m) < ALIGN_MIN_PIXELS:
        return 1.0, 0.0
    ds, dd = s[m] - 1.0, d[m] - 1.0
    p = np.ones_like(ds) if prior is None else prior[m]
    w = p
    a = c = 0.0
    for k in range(passes):
        if k > 0:
            r = ds - a * dd - c
            w = p / (1.0 + (r / (width * sigma)) ** 2)
        sw = w.sum()
        md, ms = (w * dd).sum() / sw, (w * ds).sum() / sw
        vd = (w * dd * dd).sum() / sw - md * md
        cds = (w * dd * ds).sum() / sw - md * ms
        vs = (w * ds * ds).sum() / sw - ms * ms
        if not vd > ALIGN_MIN_VARIANCE:
            return 1.0, 0.0
        a = cds / vd
        c = ms - a * md          # in the centred coordinates
        sigma = max(math.sqrt(max(vs - a * cds, 0.0)), ALIGN_SIGMA_FLOOR)
    # back to s = a·d + c in the uncentred coordinates: s − 1 = a (d − 1) + c_centred
    c = c + 1.0 - a
    if not (math.isfinite(a) and math.isfinite(c) and a > 0):
        return 1.0, 0.0
    return float(a), float(c)


def fill_alignment_fit(s: np.ndarray, dhat: np.ndarray, weight: np.ndarray,
                       fill_alignment: str) -> tuple[float, float]:
    """`(a, c)` of MODEL.md §4.4 on the cropped `H×W` frame, float64: §2 step 3b's robust fit
    of `s ≈ a·d̂ + c` over the pixels with `W > FILL_TRUST`, when at least FILL_DENSE_FRACTION
    of the frame's pixels have valid stereo (s > 0); (1, 0) otherwise."""
    if fill_alignment not in FILL_ALIGNMENTS:
        raise ValueError(f"fill_alignment must be one of {FILL_ALIGNMENTS}, got {fill_alignment!r}")
    s = np.asarray(s, np.float64)
    if fill_alignment == "none" or np.count_nonzero(s > 0) < FILL_DENSE_FRACTION * s.size:
        return 1.0, 0.0
    trusted = (np.asarray(weight, np.float64) > FILL_TRUST).astype(np.float64)
    return align_depth_to_stereo(s, dhat, prior=trusted)


def aligned_fill(dhat: np.ndarray, a: float, c: float) -> np.ndarray:
    """§4.4's fill `a·d̂ + c` where `d̂ > 0`, `d̂` elsewhere."""
    dhat = np.asarray(dhat, np.float64)
    return np.where(dhat > 0, a * dhat + c, dhat)


def align_depth(s: np.ndarray, d: np.ndarray, depth_alignment: str) -> tuple[np.ndarray, float, float]:
    """`(d', a, c)`: §2 step 3b applied to the normalised `d` (`d' = a·d + c` where d is valid,
    0 elsewhere); with "none", `d' = d`, `a = 1`, `c = 0`."""
    if depth_alignment not in DEPTH_ALIGNMENTS:
        raise ValueError(f"depth_alignment must be one of {DEPTH_ALIGNMENTS}, got {depth_alignment!r}")
    if depth_alignment == "none":
        return d, 1.0, 0.0
    a, c = align_depth_to_stereo(s, d)
    return np.where(d > 0, a * d + c, 0.0), a, c


def normalise_image(rgb: np.ndarray, mean, std) -> np.ndarray:
    """`[H, W, 3]` in [0,1] → `[3, H, W]` float64 `(rgb − mean) / std` (§2 step 1)."""
    rgb = np.asarray(rgb, dtype=np.float64)
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"rgb must be [H, W, 3], got {list(rgb.shape)}")
    mean = np.asarray(mean, dtype=np.float64).reshape(3, 1, 1)
    std = np.asarray(std, dtype=np.float64).reshape(3, 1, 1)
    return (rgb.transpose(2, 0, 1) - mean) / std


def pad_replicate(a: np.ndarray, hp: int, wp: int) -> np.ndarray:
    """Replicate-pad the last two axes on the bottom and right only (§2 step 4)."""
    h, w = a.shape[-2:]
    if hp < h or wp < w:
        raise ValueError(f"canvas {hp}x{wp} smaller than frame {h}x{w}")
    widths = [(0, 0)] * (a.ndim - 2) + [(0, hp - h), (0, wp - w)]
    return np.pad(a, widths, mode="edge")


def crop(a: np.ndarray, h: int, w: int) -> np.ndarray:
    return a[..., :h, :w]


def preprocess(rgb, disparity, mono, depth_kind="depth", mean=DEFAULT_IMAGE_MEAN,
               std=DEFAULT_IMAGE_STD, n=4, depth_alignment="none") -> dict[str, np.ndarray]:
    """§2 steps 1–5 for one frame; every array float64 on the `Hp×Wp` canvas."""
    disparity = np.asarray(disparity, dtype=np.float64)
    mono = np.asarray(mono, dtype=np.float64)
    h, w = disparity.shape
    if mono.shape != (h, w) or np.shape(rgb)[:2] != (h, w):
        raise ValueError(
            f"shape mismatch: rgb {list(np.shape(rgb))}, disparity {[h, w]}, "
            f"depth {list(mono.shape)}"
        )
    hp, wp = canvas_size(h, w)
    x = normalise_image(rgb, mean, std)
    s, mu_s = normalise_by_mean(disparity, "disparity")
    d, mu_d = normalise_by_mean(inverse_depth(mono, depth_kind), "inverse depth")
    d, a, c = align_depth(s, d, depth_alignment)
    return {
        "mu_s": np.array([mu_s]),
        "mu_d": np.array([mu_d]),
        "depth_alignment": np.array([a, c]),
        "image_normalized": pad_replicate(x, hp, wp),
        "position_map": position_map(hp, wp, n),
        "s": pad_replicate(s, hp, wp),
        "d": pad_replicate(d, hp, wp),
    }


@torch.no_grad()
def refine(model: DGORNet, rgb, disparity, depth, depth_kind="depth",
           mean=DEFAULT_IMAGE_MEAN, std=DEFAULT_IMAGE_STD) -> dict[str, np.ndarray]:
    """The whole §2→§5 pipeline for one frame.

    Returns a dict of numpy float64 arrays named as in MODEL.md §8: the preprocessed canvas
    inputs, every network intermediate (batch and single-plane channel axes dropped) and the
    cropped §5 outputs `refined_disparity`, `occlusion`, `refined_inverse_depth`.
    Raises ValueError when the disparity or the depth has no valid pixel.
    """
    was_training = model.training
    model.eval()
    try:
        pre = preprocess(rgb, disparity, depth, depth_kind, mean, std,
                         model.position_channels_per_axis, model.depth_alignment)
        dtype = next(model.parameters()).dtype
        device = next(model.parameters()).device

        def t(a):
            return torch.from_numpy(a).to(device=device, dtype=dtype)[None]

        out = model.forward_canvas(
            t(pre["image_normalized"]), t(pre["position_map"]), t(pre["d"])[:, None],
            t(pre["s"])[:, None],
        )
    finally:
        model.train(was_training)
    res = dict(pre)
    for k, v in out.items():
        v = v[0, 0] if k in SINGLE_PLANE else v[0]
        res[k] = v.detach().cpu().double().numpy()
    h, w = np.shape(disparity)
    mu_s = res["mu_s"][0]
    # §4.4 (format version 3): the fill refitted to the stereo the network trusts
    s, weight = res["s"], res["stereo_weight"]
    a, c = fill_alignment_fit(crop(s, h, w), crop(res["refined_inverse_depth_normalized"], h, w),
                              crop(weight, h, w), model.fill_alignment)
    res["fill_alignment"] = np.array([a, c])
    if (a, c) != (1.0, 0.0):
        fill = aligned_fill(res["refined_inverse_depth_normalized"], a, c)
        res["refined_inverse_depth_normalized"] = fill
        res["refined_disparity_normalized"] = weight * s + (1.0 - weight) * fill
    res["refined_disparity"] = mu_s * crop(res["refined_disparity_normalized"], h, w)
    res["occlusion"] = 1.0 - crop(res["stereo_weight"], h, w)
    res["refined_inverse_depth"] = mu_s * crop(res["refined_inverse_depth_normalized"], h, w)
    return res
