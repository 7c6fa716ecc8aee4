"""The three evaluation sets, in one format, and the out-of-family scene generator.

Every set is a folder with `frames.npz` (leading frame axis, one size per set) and `set.json`:

| array | meaning |
|---|---|
| `left` | uint8 [N,H,W,3] left image |
| `coarse` | float32 [N,H,W] the stereo input exactly as given to the refiner: holes are 0 or NaN |
| `coarse_filled` | float32 [N,H,W] the same with holes inpainted, to score "coarse" on every pixel |
| `mono` | float32 [N,H,W] monocular depth (depth_kind "depth", affine-invariant) |
| `gt` | float32 [N,H,W] ground-truth disparity (px) |
| `gt_valid` | bool [N,H,W] |
| `occlusion` | bool [N,H,W] left pixel not visible in the right view |
| `lrc` | bool [N,H,W] left-right-consistent stereo (the "no harm" pixels; 0 on holes) |
| `fb` | float64 [N] focal px × baseline mm, for depth errors |

The sets (`python -m dgornet.evalsets --out DIR` writes all three):
- `synthetic`: the held-out split of the training generator (`synthdata --split test`: other
  seeds, other photographs), the coarse map hole-filled as a dense stereo network leaves it.
- `samples`: the README sample's generator (`samplegen`, a different renderer and a simulated
  matcher that fattens the tool and gives up in half the occluded band), many seeds. Its coarse
  map has holes (0 and NaN); "consistent" are the pixels the matcher kept.
- `layered`: out of family, a scene type training never sees: 3-6 planar photo cut-outs
  (photographs training never uses, full colour, no tissue palette, no shading) at different
  depths in front of a slanted photo background; rendered with the same rectified stereo
  geometry, matched by a real classical matcher (SGBM/BM, `synthdata.matcher_config`), left
  as the matcher leaves it (holes), with simulated monocular depth.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from . import synthdata as sd

LAYERED_PHOTOS = sd.TEST_PHOTOS + ("logo",)
ARRAYS = ("left", "coarse", "coarse_filled", "mono", "gt", "gt_valid", "occlusion", "lrc", "fb")


class EvalSet:
    """One evaluation set in memory (see the module doc for the arrays)."""

    def __init__(self, arrays: dict, meta: dict):
        for k in ARRAYS:
            setattr(self, k, arrays[k])
        self.meta = meta
        self.name = meta["name"]
        self.names = meta.get("frame_names") or [f"{self.name}:{i}" for i in range(len(self))]
        self.h, self.w = self.gt.shape[1:]

    def __len__(self):
        return self.gt.shape[0]


def save(out, arrays: dict, meta: dict) -> None:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(out / "frames.npz", **{k: arrays[k] for k in ARRAYS})
    (out / "set.json").write_text(json.dumps(meta, indent=1))


def load(directory) -> EvalSet:
    directory = Path(directory)
    meta = json.loads((directory / "set.json").read_text())
    with np.load(directory / "frames.npz") as z:
        arrays = {k: z[k] for k in ARRAYS}
    return EvalSet(arrays, meta)


def _stack(frames: list[dict]) -> dict:
    return {k: np.stack([f[k] for f in frames]) for k in ARRAYS}


# ------------------------------------------------------------------------------ synthetic

def synthetic_set(synth_dir) -> tuple[dict, dict]:
    """The held-out synthdata split as an evaluation set (hole-filled coarse)."""
    synth_dir = Path(synth_dir)
    meta = json.loads((synth_dir / "dataset.json").read_text())
    frames, names = [], []
    for seq in meta["sequences"]:
        with np.load(synth_dir / seq["file"]) as z:
            for k in range(z["coarse"].shape[0]):
                frames.append(dict(left=z["left"][k], coarse=z["coarse"][k],
                                   coarse_filled=z["coarse"][k], mono=z["mono"][k],
                                   gt=z["gt_disparity"][k], gt_valid=z["gt_valid"][k],
                                   occlusion=z["occlusion"][k], lrc=z["lrc"][k],
                                   fb=np.float64(seq["focal_px"] * seq["baseline_mm"])))
                names.append(f"{seq['file']}:{k}")
    info = dict(name="synthetic", source=f"dgornet.synthdata --split {meta.get('split', 'test')} --seed {meta['seed']}",
                frames=len(frames), width=meta["width"], height=meta["height"],
                frame_names=names,
                coarse="matcher output (SGBM/BM configurations), holes inpainted")
    return _stack(frames), info


# -------------------------------------------------------------------------------- samples

def samples_set(seeds) -> tuple[dict, dict]:
    """The README sample generator over `seeds` (each seed a new scene and tool pose)."""
    from .samplegen import BASELINE_MM, FOCAL_PX, make_frame

    frames = []
    for seed in seeds:
        fr = make_frame(int(seed), vary=True)
        coarse = fr["coarse"].astype(np.float32)
        kept = np.isfinite(coarse) & (coarse > 0)
        frames.append(dict(left=fr["left"], coarse=coarse,
                           coarse_filled=sd.fill_holes(np.where(kept, coarse, 0), kept),
                           mono=fr["mono"].astype(np.float32), gt=fr["gt"].astype(np.float32),
                           gt_valid=np.ones(coarse.shape, bool), occlusion=fr["hidden"],
                           lrc=kept, fb=np.float64(FOCAL_PX * BASELINE_MM)))
    h, w = frames[0]["gt"].shape
    info = dict(name="samples", source=f"dgornet.samplegen seeds {list(map(int, seeds))}",
                frames=len(frames), width=w, height=h,
                coarse="simulated matcher: noise, tool fattened or given up (0) in the occluded "
                       "band, no match left of the frame (0), NaN on highlights",
                consistent="the pixels the matcher kept")
    return _stack(frames), info


# -------------------------------------------------------------------------------- layered

def _shape_mask(rng, uu, vv, cx, cy, size) -> np.ndarray:
    """A random cut-out: ellipse, rotated rectangle or star-ish polygon, centred at (cx, cy)."""
    kind = rng.integers(3)
    du, dv = uu - cx, vv - cy
    th = rng.uniform(0, np.pi)
    c, s = math.cos(th), math.sin(th)
    x, y = c * du + s * dv, -s * du + c * dv
    a, b = size * rng.uniform(0.6, 1.0), size * rng.uniform(0.35, 1.0)
    if kind == 0:
        return (x / a) ** 2 + (y / b) ** 2 < 1
    if kind == 1:
        return (np.abs(x) < a) & (np.abs(y) < b)
    ang = np.arctan2(y, x)
    rad = np.hypot(x / a, y / b)
    k = int(rng.integers(3, 7))
    return rad < 0.75 + 0.25 * np.cos(k * ang + rng.uniform(0, 2 * np.pi))


def layered_frame(rng: np.random.Generator, h: int, w: int, photos=LAYERED_PHOTOS) -> dict:
    """One out-of-family frame: photo cut-outs on planes at different depths."""
    import cv2

    f = 300.0 * w / 320.0 * rng.uniform(0.8, 1.25)
    b = rng.uniform(4.0, 9.0)
    z_back = rng.uniform(90.0, 220.0)
    z_near = 0.3 * z_back
    margin = int(math.ceil(f * b / (z_near * 0.9))) + 8
    wx = w + margin
    vv, uu = np.mgrid[0:h, 0:wx].astype(np.float64)
    cx, cy = (w - 1) / 2, (h - 1) / 2

    def plane(z0, slope):
        return z0 * (1 + slope[0] * (uu - cx) / w + slope[1] * (vv - cy) / h)

    def textured(name, zoom):
        ph = sd._photo(name, colour=True)
        ph = sd._resize(ph, int(ph.shape[0] * zoom), int(ph.shape[1] * zoom))
        ox, oy = rng.uniform(0, ph.shape[1]), rng.uniform(0, ph.shape[0])
        return sd._bilinear(ph, uu + ox, vv + oy)

    layers = []
    names = list(rng.permutation(photos))
    back_z = plane(z_back, rng.uniform(-0.3, 0.3, 2))
    layers.append(dict(mask=np.ones((h, wx), bool), depth=back_z,
                       attr=textured(names[0], rng.uniform(0.8, 1.6))))
    for i in range(int(rng.integers(3, 7))):
        z0 = rng.uniform(z_near, 0.85 * z_back)
        m = _shape_mask(rng, uu, vv, rng.uniform(0, w), rng.uniform(0, h),
                        rng.uniform(0.12, 0.35) * w)
        if not m[:, :w].any():
            continue
        layers.append(dict(mask=m, depth=plane(z0, rng.uniform(-0.15, 0.15, 2)),
                           attr=textured(names[(i + 1) % len(names)], rng.uniform(0.6, 1.5))))
    _, zl, left = sd.front_layer(layers)
    zl, left = zl[:, :w], left[:, :w]
    right, zr = sd.right_view(layers, f, b, w)
    disp = f * b / zl
    occ = sd.left_occlusion(disp, zl, zr)
    imgs = []
    for im in (left, right):
        im = cv2.GaussianBlur(im.astype(np.float32), (0, 0), 0.6).astype(np.float64)
        imgs.append(sd.to8(np.clip(im + rng.normal(0, 0.008, im.shape), 0, 1)))
    cfg = sd.matcher_config(rng, float(disp.min()), 1.25 * float(disp.max()) + 8)
    filled, _, lrc, kept = sd.stereo_inputs(imgs[0], imgs[1], cfg)
    mono_sim = sd.MonoSim(rng, h, w)
    mono = mono_sim(rng, 0.0, zl, zl, np.zeros((h, w), np.int64))
    return dict(left=imgs[0], coarse=kept, coarse_filled=filled, mono=mono,
                gt=disp.astype(np.float32), gt_valid=np.ones((h, w), bool), occlusion=occ,
                lrc=lrc & (kept > 0), fb=np.float64(f * b), matcher=cfg, layers=len(layers))


def layered_set(seed: int, frames: int, h: int = 256, w: int = 320,
                photos=LAYERED_PHOTOS) -> tuple[dict, dict]:
    """`frames` layered scenes; `photos` are the test photographs (reported set) or, for a
    validation set to select checkpoints on, the training ones."""
    import cv2

    cv2.setNumThreads(1)
    out, matchers = [], []
    for i in range(frames):
        fr = layered_frame(np.random.default_rng(seed * 1000 + i), h, w, photos)
        matchers.append(fr.pop("matcher"))
        fr.pop("layers")
        out.append(fr)
    info = dict(name="layered", source=f"dgornet.evalsets.layered_set seed {seed}",
                frames=frames, width=w, height=h, photos=list(photos),
                matchers=matchers,
                coarse="classical matcher output as it leaves it (0 = no match or LRC-punched)")
    return _stack(out), info


def main(argv=None) -> None:
    p = argparse.ArgumentParser(prog="python -m dgornet.evalsets", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", required=True, help="writes OUT/{synthetic,samples,layered}")
    p.add_argument("--synthetic", default=None,
                   help="held-out synthdata directory (--split test) for the synthetic set")
    p.add_argument("--sample-frames", type=int, default=16)
    p.add_argument("--layered-frames", type=int, default=16)
    p.add_argument("--seed", type=int, default=31)
    p.add_argument("--validation", action="store_true",
                   help="a validation set to select checkpoints on: layered scenes from the "
                        "training photographs (pass a --split train synthdata directory as "
                        "--synthetic and another --seed)")
    a = p.parse_args(argv)
    out = Path(a.out)
    if a.synthetic:
        save(out / "synthetic", *synthetic_set(a.synthetic))
    save(out / "samples", *samples_set(range(a.seed * 100, a.seed * 100 + a.sample_frames)))
    photos = sd.TRAIN_PHOTOS if a.validation else LAYERED_PHOTOS
    save(out / "layered", *layered_set(a.seed, a.layered_frames, photos=photos))
    for name in ("synthetic", "samples", "layered"):
        if (out / name / "set.json").exists():
            s = load(out / name)
            kept = np.isfinite(s.coarse) & (s.coarse > 0)
            print(f"{name}: {len(s)} frames {s.w}x{s.h}, occluded {s.occlusion.mean():.3f}, "
                  f"consistent {s.lrc.mean():.3f}, coarse kept {kept.mean():.3f}, "
                  f"disparity {s.gt.min():.1f}-{s.gt.max():.1f} px")


if __name__ == "__main__":
    main()
