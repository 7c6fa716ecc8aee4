"""SCARED-style keyframes (rectified stereo + disparity or depth ground truth) for the trainer.

Layout: a root folder with one folder per keyframe, found at any depth (e.g. the SCARED-like
`dataset_1/keyframe_2/`). A keyframe folder holds

| file | content |
|---|---|
| `left.png` (or `Left_Image.png`) | rectified left image, RGB, 8 or 16 bit |
| `right.png` (or `Right_Image.png`) | rectified right image |
| `disparity.tiff` | ground-truth left disparity, float32 px; 0 / NaN / negative = no label |
| *or* `depth.tiff` (or `left_depth_map.tiff`) | ground-truth depth in mm, float32 (1 channel, or 3 channels X,Y,Z of which Z is used); 0 / NaN = no label; needs `calib.json` |
| `calib.json` | `{"focal_px": f, "baseline_mm": b}` of the rectified pair (disparity = f·b/Z) |
| `mono.tiff` (optional) | monocular depth from your depth network (affine-invariant depth) |
| `coarse.tiff` (optional) | coarse disparity from your stereo network; default: StereoSGBM here, holes filled |

M_LRC always comes from StereoSGBM run both ways on the pair (as in `synthdata`). Without
`mono.tiff` the loader refuses, unless `simulate_mono=True`, which derives a distorted depth
from the ground truth (for tests and experiments only; real use needs a real depth network).
Keyframes have no temporal neighbour, so they train the supervised and mask terms; OFDLoss
ignores them (pairs (k, k) with has_flow = 0).

`write_standin(root, ...)` writes a tiny synthetic stand-in in this layout (used by the tests).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .data import FrameStore

LEFT_NAMES = ("left.png", "Left_Image.png")
RIGHT_NAMES = ("right.png", "Right_Image.png")
DEPTH_NAMES = ("depth.tiff", "left_depth_map.tiff")


def _first(folder: Path, names) -> Path | None:
    for n in names:
        if (folder / n).exists():
            return folder / n
    return None


def _read_rgb8(path: Path) -> np.ndarray:
    import cv2

    im = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if im is None:
        raise ValueError(f"{path}: cannot read image")
    if im.ndim == 2:
        im = np.stack([im] * 3, -1)
    im = im[..., :3][..., ::-1]  # BGR(A) -> RGB
    if im.dtype == np.uint16:
        im = (im.astype(np.float64) / 257.0).round()
    return np.ascontiguousarray(im.astype(np.uint8))


def _read_float(path: Path) -> np.ndarray:
    import cv2

    a = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if a is None:
        raise ValueError(f"{path}: cannot read")
    a = a.astype(np.float32)
    if a.ndim == 3:  # SCARED's left_depth_map.tiff holds X, Y, Z; OpenCV reverses the
        a = a[..., 0]  # channel order, so Z is channel 0 here
    return a


def keyframe_dirs(root) -> list[Path]:
    root = Path(root)
    return sorted({p.parent for n in LEFT_NAMES for p in root.rglob(n)})


def load_keyframe(folder: Path, simulate_mono: bool = False, seed: int = 0) -> dict:
    """One keyframe as arrays: left uint8, coarse, mono, gt, gt_valid, lrc."""
    from .synthdata import MonoSim, stereo_inputs

    left_p, right_p = _first(folder, LEFT_NAMES), _first(folder, RIGHT_NAMES)
    if left_p is None or right_p is None:
        raise ValueError(f"{folder}: needs left.png and right.png")
    left, right = _read_rgb8(left_p), _read_rgb8(right_p)
    if left.shape != right.shape:
        raise ValueError(f"{folder}: left {left.shape} and right {right.shape} differ")
    h, w = left.shape[:2]
    calib = json.loads((folder / "calib.json").read_text()) if (folder / "calib.json").exists() else None
    if (folder / "disparity.tiff").exists():
        gt = _read_float(folder / "disparity.tiff")
        depth_gt = None
    else:
        dp = _first(folder, DEPTH_NAMES)
        if dp is None:
            raise ValueError(f"{folder}: needs disparity.tiff or depth.tiff")
        if calib is None:
            raise ValueError(f"{folder}: depth ground truth needs calib.json (focal_px, baseline_mm)")
        depth_gt = _read_float(dp)
        with np.errstate(divide="ignore", invalid="ignore"):
            gt = calib["focal_px"] * calib["baseline_mm"] / depth_gt
    if gt.shape != (h, w):
        raise ValueError(f"{folder}: ground truth {gt.shape} does not match the images {(h, w)}")
    valid = np.isfinite(gt) & (gt > 0)
    gt = np.where(valid, gt, 0).astype(np.float32)
    coarse_s, _, lrc, _ = stereo_inputs(left, right)
    if (folder / "coarse.tiff").exists():
        coarse = _read_float(folder / "coarse.tiff")
        ok = np.isfinite(coarse) & (coarse > 0)
        from .synthdata import fill_holes
        coarse = fill_holes(np.where(ok, coarse, 0), ok)
    else:
        coarse = coarse_s
    if (folder / "mono.tiff").exists():
        mono = _read_float(folder / "mono.tiff")
    elif simulate_mono:
        rng = np.random.default_rng(seed)
        z = np.where(valid, 1.0 / np.maximum(gt, 1e-6), np.nan)
        z = np.where(np.isfinite(z), z, np.nanmedian(z) if np.isfinite(z).any() else 1.0)
        mono = MonoSim(rng, h, w)(rng, 0.0, z, z, np.zeros((h, w), np.int64))
    else:
        raise ValueError(f"{folder}: no mono.tiff (monocular depth); pass simulate_mono=True "
                         "only for experiments")
    return dict(left=left, coarse=coarse.astype(np.float32), mono=mono.astype(np.float32),
                gt=gt, gt_valid=valid, lrc=lrc)


def load_keyframes(root, simulate_mono: bool = False, seed: int = 0) -> FrameStore:
    """All keyframes under `root` (they must share one size) as a FrameStore without flow."""
    dirs = keyframe_dirs(root)
    if not dirs:
        raise ValueError(f"{root}: no keyframe folder (with left.png) found")
    frames = [load_keyframe(d, simulate_mono, seed + i) for i, d in enumerate(dirs)]
    sizes = {f["left"].shape for f in frames}
    if len(sizes) != 1:
        raise ValueError(f"{root}: keyframes of different sizes {sorted(sizes)}; split them")
    n = len(frames)
    h, w = frames[0]["gt"].shape
    zero = np.zeros((n, h, w, 2), np.float32)
    st = {k: np.stack([f[k] for f in frames]) for k in frames[0]}
    return FrameStore(left=st["left"], coarse=st["coarse"], mono=st["mono"], gt=st["gt"],
                      gt_valid=st["gt_valid"], lrc=st["lrc"], flow_left=zero, flow_right=zero,
                      pairs=np.array([(i, i, 0) for i in range(n)], np.int64),
                      names=[str(d) for d in dirs])


def write_standin(root, keyframes: int = 2, seed: int = 0, width: int = 96, height: int = 64,
                  use_depth: bool = True) -> list[Path]:
    """Write a tiny SCARED-style stand-in (rendered with synthdata) under `root`."""
    import cv2

    from .synthdata import generate_sequence

    root = Path(root)
    arrays, info = generate_sequence(seed, keyframes, height, width, "test", 0.0)
    f, b = info["focal_px"], info["baseline_mm"]
    out = []
    for k in range(keyframes):
        d = root / "dataset_1" / f"keyframe_{k + 1}"
        d.mkdir(parents=True, exist_ok=True)
        cv2.imwrite(str(d / "Left_Image.png"), arrays["left"][k][..., ::-1])
        cv2.imwrite(str(d / "Right_Image.png"), arrays["right"][k][..., ::-1])
        gt = arrays["gt_disparity"][k].copy()
        gt[: height // 8] = 0  # an unlabelled band, as in SCARED
        if use_depth:
            with np.errstate(divide="ignore"):
                z = np.where(gt > 0, f * b / gt, 0).astype(np.float32)
            cv2.imwrite(str(d / "depth.tiff"), z)
            (d / "calib.json").write_text(json.dumps({"focal_px": f, "baseline_mm": b}))
        else:
            cv2.imwrite(str(d / "disparity.tiff"), gt.astype(np.float32))
        cv2.imwrite(str(d / "mono.tiff"), arrays["mono"][k])
        out.append(d)
    return out
