"""The `independent` evaluation set: a scene renderer, a stereo matcher and a monocular-depth
error model of its own, sharing no code, photographs or seeds with the training pipeline.

Nothing here imports the training generator (`synthdata`), the other evaluation sets
(`evalsets`, `samplegen`) or the trainer (`data`, `train`); only numpy, scipy and the image
readers of Pillow and matplotlib are used. The set is frozen: `independent_manifest.json`
next to this file holds the sha256 of every array of every frame, and
`python/tests/test_independent.py` regenerates frames and checks them against it.

Scene, per sequence (lengths in mm; the left camera at the origin looking down +Z, the right
camera at +b on X, both pinhole with focal f px, rectified):
- tissue: a height field Z = g(X, Y) in world coordinates, a tilted paraboloid plus Gaussian
  bumps and an optional fold, its slope bounded so that every camera ray meets it once;
  textured in world coordinates with a photograph (tinted), Voronoi lobules and wavy vessels;
- 1-3 foreground objects, capsules (a cylinder with hemispherical ends): instrument shafts
  entering from beyond the border, and short swab-like pads; nearer than the tissue;
- the frames of a sequence move the tissue (slide and breathing) and the objects.
Rendering: every pixel of *each* camera is ray cast (Newton's method on the height field,
closed-form capsule intersections), 2×2 supersampled for the images. Photometry: two point
lights at the scope tip beside the lenses, wrapped diffuse shading with inverse-square
fall-off, a Beckmann-like specular lobe evaluated per camera, per-camera vignetting, gain,
lens blur and Poisson-Gaussian sensor noise, a Reinhard tone curve and gamma, 8-bit output.
Ground truth at pixel centres: disparity f·b/Z; occlusion by casting, for each left pixel, a
ray from the right camera to the left pixel's surface point (occluded when something nearer
is hit first, or when the point leaves the right frame).

Stereo input: a census-transform block matcher (census window and aggregation window per
sequence, winner-take-all, parabola sub-pixel fit, uniqueness ratio, left-right check); it
leaves 0 where it rejects a pixel, and "consistent" (`lrc`) is what it keeps.

Monocular depth (depth up to an unknown scale and shift, as docs/MODEL.md §1 takes it): a
layered piecewise model. The tissue's relief is flattened or exaggerated and passed through a
random monotone map (order kept, magnitudes not); each object gets its own scale error and a
compressed relief, kept in front of the tissue around it (ordinal correctness only); a smooth
multiplicative warp of sinusoids, texture copying (bright reads near), object boundaries
bled into their surroundings, correlated noise, and a scale and shift that drift over the
sequence.

Output: the evaluation-set format of the project (`frames.npz` with the arrays of `ARRAYS`,
and `set.json`), read by `python -m dgornet.evaluate --data DIR`. `set.json` has
`frame_sequence`, the sequence of every frame, so that intervals can be clustered by sequence.

    PYTHONPATH=python python -m dgornet.independent --out DIR            # write the set
    PYTHONPATH=python python -m dgornet.independent --out DIR --check    # and compare it
"""

from __future__ import annotations

import argparse
import datetime
import gzip
import hashlib
import json
import math
from pathlib import Path

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

NAME = "independent"
WIDTH, HEIGHT = 320, 256
SEQUENCES, FRAMES_PER_SEQUENCE = 8, 3
# Seeds of this set only: sequence i draws its scene from SEQUENCE_SEEDS[i] and frame k of it
# its noise from [SEQUENCE_SEEDS[i], k]. No other split seeds a generator with these.
SEQUENCE_SEEDS = tuple(9_034_001 + i for i in range(SEQUENCES))
# Photographs in matplotlib's bundled sample data, used by no other split (the other splits
# use scikit-image's). Textures of the tissue cycle through the first three; the pads wear
# the fourth.
TISSUE_PHOTOS = ("grace_hopper.jpg", "s1045.ima.gz", "jacksboro_fault_dem.npz")
PAD_PHOTO = "Minduka_Present_Blue_Pack.png"
PHOTOS = TISSUE_PHOTOS + (PAD_PHOTO,)
SUPERSAMPLE = 2
MAX_SEARCH = 80               # the matcher's largest search range (px)
NEAREST_DISPARITY = 58.0      # nothing visible is nearer than f·b / this
MAX_SLOPE = 0.9               # |∇g| bound: a ray meets the tissue exactly once
LOBULE_CELLS = 64             # the lobule lattice is LOBULE_CELLS² cells of 3-10 mm
# The arrays of an evaluation set, as `python -m dgornet.evaluate` reads them.
ARRAYS = ("left", "coarse", "coarse_filled", "mono", "gt", "gt_valid", "occlusion", "lrc", "fb")
MANIFEST = Path(__file__).with_name("independent_manifest.json")


# ------------------------------------------------------------------------------- photographs

def _sample_data(name: str) -> Path:
    from matplotlib import cbook

    return Path(cbook.get_sample_data(name, asfileobj=False))


def load_photo(name: str) -> np.ndarray:
    """One of PHOTOS as float64 RGB `[h, w, 3]` in [0, 1]."""
    path = _sample_data(name)
    if name.endswith(".ima.gz"):
        # a 256×256 MRI slice, 16-bit big-endian; the head only, not the black surround
        with gzip.open(path) as f:
            mri = np.frombuffer(f.read(), ">u2").reshape(256, 256)[20:196, 36:212]
        g = mri.astype(np.float64) / mri.max()
        return np.repeat(g[..., None], 3, -1)
    if name.endswith(".npz"):
        # an elevation model, shaded as relief (light from the upper left)
        with np.load(path) as z:
            elev = z["elevation"].astype(np.float64)
        gy, gx = np.gradient(elev)
        shade = 0.5 + (gx - gy) / (4.0 * np.std(gx - gy))
        return np.repeat(np.clip(shade, 0, 1)[..., None], 3, -1)
    from PIL import Image

    with Image.open(path) as im:
        a = np.asarray(im.convert("RGBA"), np.float64) / 255.0
    rows, cols = np.nonzero(a[..., 3] > 0.99)
    a = a[rows.min():rows.max() + 1, cols.min():cols.max() + 1]   # the opaque part
    alpha = a[..., 3:]
    return a[..., :3] * alpha + 0.5 * (1 - alpha)


def photo_digest(name: str) -> str:
    """sha256 of a photograph as `load_photo` decodes it."""
    return array_digest(load_photo(name))


def _sample(tex: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Bilinear lookup of an RGB texture at float pixel coordinates, mirrored outside."""
    return np.stack([ndimage.map_coordinates(tex[..., c], [y, x], order=1, mode="mirror")
                     for c in range(3)], -1)


# --------------------------------------------------------------------------------- the scene

def _backproject(f, cx, cy, u, v, z) -> np.ndarray:
    return np.array([(u - cx) * z / f, (v - cy) * z / f, z], np.float64)


def draw_tissue(rng: np.random.Generator, f: float, w: int, h: int, z_min: float) -> dict:
    """Height-field parameters: base depth, tilt, paraboloid, bumps, fold, texture."""
    z0 = rng.uniform(60.0, 105.0)
    half_x, half_y = 0.5 * w * z0 / f, 0.5 * h * z0 / f   # visible half extent at z0 (mm)
    n = int(rng.integers(5, 10))
    bumps = np.stack([rng.uniform(-1.3, 1.3, n) * half_x, rng.uniform(-1.3, 1.3, n) * half_y,
                      rng.choice([-1.0, 1.0], n) * rng.uniform(2.0, 9.0, n),
                      rng.uniform(6.0, 22.0, n)], 1)
    fold = None
    if rng.random() < 0.5:
        ang = rng.uniform(0, np.pi)
        fold = np.array([math.cos(ang), math.sin(ang), rng.uniform(-0.5, 0.5) * half_x,
                         rng.uniform(2.0, 6.0), rng.uniform(3.0, 8.0)])
    t = dict(z0=z0, tilt=rng.uniform(-0.3, 0.3, 2), bowl=rng.uniform(-0.004, 0.004, 2),
             bumps=bumps, fold=fold, offset=np.zeros(2), breath=0.0)
    _bound_surface(t, 1.6 * half_x, 1.6 * half_y, max(0.7 * z0, 1.25 * z_min))
    photo = TISSUE_PHOTOS[int(rng.integers(len(TISSUE_PHOTOS)))]
    t["texture"] = dict(photo=photo, px_per_mm=rng.uniform(3.0, 8.0), angle=rng.uniform(0, 2 * np.pi),
                        origin=rng.uniform(0, 400, 2), colour_keep=rng.uniform(0.0, 0.5),
                        tint=np.array([1.0, rng.uniform(0.42, 0.7), rng.uniform(0.38, 0.6)]),
                        contrast=rng.uniform(0.5, 0.8), lobule_mm=rng.uniform(3.0, 10.0),
                        lobule_depth=rng.uniform(0.05, 0.25), vessel_mm=rng.uniform(8.0, 25.0),
                        vessel_width=rng.uniform(0.04, 0.12), vessel_phase=rng.uniform(0, 6.3, 4),
                        wrap=rng.uniform(0.0, 0.35), ks=rng.uniform(0.15, 0.6),
                        roughness=rng.uniform(0.08, 0.25),
                        lobule_jitter=rng.uniform(-0.4, 0.4, (LOBULE_CELLS ** 2, 2)))
    return t


def tissue_surface(t: dict, X: np.ndarray, Y: np.ndarray):
    """(Z, ∂Z/∂X, ∂Z/∂Y) of the tissue height field at world (X, Y)."""
    x, y = X - t["offset"][0], Y - t["offset"][1]
    z = t["z0"] + t["breath"] + t["tilt"][0] * x + t["tilt"][1] * y + t["bowl"][0] * x * x \
        + t["bowl"][1] * y * y
    gx = t["tilt"][0] + 2 * t["bowl"][0] * x
    gy = t["tilt"][1] + 2 * t["bowl"][1] * y
    for bx, by, amp, sig in t["bumps"]:
        e = amp * np.exp(-((x - bx) ** 2 + (y - by) ** 2) / (2 * sig * sig))
        z = z + e
        gx = gx - e * (x - bx) / (sig * sig)
        gy = gy - e * (y - by) / (sig * sig)
    if t["fold"] is not None:
        nx, ny, c, amp, wid = t["fold"]
        dist = nx * x + ny * y - c
        e = amp * np.exp(-dist * dist / (2 * wid * wid))
        z = z + e
        gx = gx - e * dist * nx / (wid * wid)
        gy = gy - e * dist * ny / (wid * wid)
    return z, gx, gy


def _bound_surface(t: dict, half_x: float, half_y: float, z_lo: float) -> None:
    """Scale the relief down until |∇g| ≤ MAX_SLOPE (so a ray meets the surface once and
    Newton's method finds that point) and the surface stays beyond z_lo (within the
    matcher's search range) over the region the cameras can see."""
    Y, X = np.mgrid[-half_y:half_y:97j, -half_x:half_x:121j]
    for _ in range(40):
        z, gx, gy = tissue_surface(t, X, Y)
        if np.hypot(gx, gy).max() <= MAX_SLOPE and z.min() >= z_lo:
            return
        t["bumps"][:, 2] *= 0.85
        t["tilt"] *= 0.9
        t["bowl"] *= 0.85
        if t["fold"] is not None:
            t["fold"][3] *= 0.85
    raise RuntimeError("tissue relief could not be bounded")


def _rod_depth_ok(obj, f, cx, cy, w, h, z_min) -> bool:
    """Every part of the capsule that the left frame sees is at least z_min deep, and the
    entry end lies outside the frame."""
    a, b, r = obj["a"], obj["b"], obj["radius"]
    for s in np.linspace(0.0, 1.0, 200):
        p = a + s * (b - a)
        u, v = cx + f * p[0] / p[2], cy + f * p[1] / p[2]
        rp = f * r / (p[2] - r) + 2
        if -rp < u < w + rp + 80 and -rp < v < h + rp:   # +80: the right camera sees further
            if p[2] - r < z_min:
                return False
            if s == 0.0:
                return False
    return True


def draw_object(rng: np.random.Generator, kind: str, f: float, w: int, h: int, z0: float,
                z_min: float) -> dict:
    """A capsule in front of the tissue: an instrument shaft ("rod") from beyond the border
    towards the middle, or a short swab ("pad")."""
    cx, cy = (w - 1) / 2, (h - 1) / 2
    for _ in range(50):
        tip_u, tip_v = rng.uniform(0.2, 0.8) * w, rng.uniform(0.2, 0.8) * h
        if kind == "pad":
            radius = rng.uniform(3.5, 6.5)
            z = max(rng.uniform(0.55, 0.85) * z0, z_min + radius + 1)
            b = _backproject(f, cx, cy, tip_u, tip_v, z)
            ang = rng.uniform(0, 2 * np.pi)
            length = rng.uniform(3.0, 10.0)
            a = b + length * np.array([math.cos(ang), math.sin(ang), rng.uniform(-0.3, 0.3)])
            obj = dict(a=a, b=b, radius=radius)
            if a[2] - radius >= z_min:
                break
            continue
        radius = rng.uniform(2.2, 4.5)
        z_tip = max(rng.uniform(0.45, 0.8) * z0, z_min + radius + 1)
        side = int(rng.integers(4))
        far = rng.uniform(1.2, 2.0)
        entry = [(rng.uniform(0, w), h + far * h), (-far * w, rng.uniform(0, h)),
                 (w + far * w, rng.uniform(0, h)), (rng.uniform(0, w), -far * h)][side]
        z_entry = max(z_tip * rng.uniform(0.5, 0.95), 14.0)
        b = _backproject(f, cx, cy, tip_u, tip_v, z_tip)
        obj = None
        for _ in range(12):   # raise the entry end until the visible shaft is far enough
            cand = dict(a=_backproject(f, cx, cy, entry[0], entry[1], z_entry), b=b, radius=radius)
            if _rod_depth_ok(cand, f, cx, cy, w, h, z_min):
                obj = cand
                break
            z_entry = 0.5 * (z_entry + z_tip) + 1.0
        if obj is not None:
            break
    else:
        raise RuntimeError("no object placement found")
    metal = rng.random() < 0.6
    obj.update(kind=kind, velocity_tip=rng.uniform(-1.5, 1.5, 3) * np.array([1, 1, 0.5]),
               velocity_end=rng.uniform(-0.6, 0.6, 3) * np.array([1, 1, 0.3]),
               sleeve=rng.uniform(0.3, 0.8), base=rng.uniform(0.35, 0.65) if metal else rng.uniform(0.05, 0.12),
               sleeve_albedo=rng.uniform(0.04, 0.1), streaks=rng.uniform(0.05, 0.2),
               ks=rng.uniform(0.6, 1.2) if metal else rng.uniform(0.2, 0.4),
               roughness=rng.uniform(0.1, 0.2) if metal else rng.uniform(0.2, 0.35),
               wrap=0.0, photo_origin=rng.uniform(0, 120, 2), photo_scale=rng.uniform(4.0, 8.0),
               phase=rng.uniform(0, 2 * np.pi))
    return obj


def draw_sequence(seed: int, w: int = WIDTH, h: int = HEIGHT) -> dict:
    """Everything that stays fixed over one sequence, drawn from `seed`."""
    rng = np.random.default_rng(seed)
    f = rng.uniform(250.0, 340.0) * w / 320.0
    b = rng.uniform(4.0, 6.0)
    z_min = f * b / NEAREST_DISPARITY
    tissue = draw_tissue(rng, f, w, h, z_min)
    kinds = ["rod"] + ["rod" if rng.random() < 0.7 else "pad" for _ in range(int(rng.integers(0, 3)))]
    objects = [draw_object(rng, k, f, w, h, tissue["z0"], z_min) for k in kinds]
    lx, ly = rng.uniform(2.0, 5.0), rng.uniform(1.0, 4.0)
    cam = dict(f=f, b=b, z_min=z_min,
               lights=[(np.array([b / 2 + lx, ly, 0.0]), rng.uniform(0.6, 1.0)),
                       (np.array([b / 2 - lx, -ly, 0.0]), rng.uniform(0.6, 1.0))],
               ambient=rng.uniform(0.02, 0.08), exposure=rng.uniform(0.28, 0.42),
               white=rng.uniform(0.85, 1.15, 3), right_gain=rng.uniform(0.94, 1.06),
               vignette=rng.uniform(0.1, 0.6, 2), vignette_centre=rng.uniform(-0.08, 0.08, (2, 2)),
               blur=rng.uniform(0.25, 0.9, 2), shot=rng.uniform(1e-4, 8e-4),
               read=rng.uniform(0.002, 0.006), tone_white=rng.uniform(1.5, 4.0),
               gamma=rng.uniform(1.8, 2.4))
    motion = dict(slide=rng.uniform(-1.5, 1.5, 2), breath=rng.uniform(0.5, 3.0),
                  omega=rng.uniform(0.8, 2.0), phase=rng.uniform(0, 2 * np.pi))
    matcher = draw_matcher(rng)
    mono = draw_mono_model(rng)
    return dict(seed=seed, w=w, h=h, camera=cam, tissue=tissue, objects=objects,
                motion=motion, matcher=matcher, mono=mono)


def scene_at(seq: dict, k: int) -> tuple[dict, list]:
    """The tissue and objects of frame k of a sequence (tissue slid and breathing, objects
    moved)."""
    m = seq["motion"]
    t = dict(seq["tissue"])
    t["offset"] = k * m["slide"]
    t["breath"] = m["breath"] * math.sin(m["omega"] * k + m["phase"])
    objs = []
    for o in seq["objects"]:
        o = dict(o)
        o["a"] = o["a"] + k * o["velocity_end"]
        o["b"] = o["b"] + k * o["velocity_tip"]
        objs.append(o)
    return t, objs


# ------------------------------------------------------------------------------ ray casting

def _tissue_hit(t: dict, ox: float, rx: np.ndarray, ry: np.ndarray) -> np.ndarray:
    """Depth Z where the rays (ox + Z·rx, Z·ry, Z) meet the height field (Newton's method;
    the slope bound makes Z − g monotonic along every ray)."""
    z = np.full(rx.shape, t["z0"] + t["breath"])
    for _ in range(9):   # converged to ~1e-13 mm after 7 on every sequence of the set
        g, gx, gy = tissue_surface(t, ox + z * rx, z * ry)
        z = z - (z - g) / (1.0 - gx * rx - gy * ry)
    return z


def _ball_hit(o: np.ndarray, r: np.ndarray, c: np.ndarray, radius: float) -> np.ndarray:
    oc = o - c
    qa = np.einsum("...i,...i", r, r)
    qb = 2 * (r @ oc)
    qc = oc @ oc - radius * radius
    disc = qb * qb - 4 * qa * qc
    with np.errstate(invalid="ignore"):
        t = (-qb - np.sqrt(disc)) / (2 * qa)
    return np.where((disc >= 0) & (t > 0), t, np.inf)


def _capsule_hit(obj: dict, o: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Ray parameter (= depth, since r_z = 1) of the first hit on a capsule, inf if none. The
    first hit on the capsule is the nearest of the hits on its lateral cylinder (within the
    segment) and on its two end balls: the flat cylinder caps lie inside the balls."""
    a, b, rad = obj["a"], obj["b"], obj["radius"]
    ln = float(np.linalg.norm(b - a))
    u = (b - a) / ln
    oa = o - a
    r_par = r @ u
    r_perp = r - r_par[..., None] * u
    oa_perp = oa - (oa @ u) * u
    qa = np.einsum("...i,...i", r_perp, r_perp)
    qb = 2 * (r_perp @ oa_perp)
    qc = oa_perp @ oa_perp - rad * rad
    disc = qb * qb - 4 * qa * qc
    with np.errstate(invalid="ignore", divide="ignore"):
        t = (-qb - np.sqrt(disc)) / (2 * qa)
    s = oa @ u + t * r_par
    t = np.where((disc >= 0) & (qa > 0) & (t > 0) & (s >= 0) & (s <= ln), t, np.inf)
    return np.minimum(t, np.minimum(_ball_hit(o, r, a, rad), _ball_hit(o, r, b, rad)))


def raycast(t: dict, objs: list, f: float, ox: float, u: np.ndarray, v: np.ndarray,
            cx: float, cy: float) -> tuple[np.ndarray, np.ndarray]:
    """(depth, label) of the first surface along each pixel ray of the camera at (ox, 0, 0):
    label 0 is the tissue, i + 1 object i."""
    rx, ry = (u - cx) / f, (v - cy) / f
    z = _tissue_hit(t, ox, rx, ry)
    label = np.zeros(z.shape, np.int64)
    r = np.stack([rx, ry, np.ones_like(rx)], -1)
    o = np.array([ox, 0.0, 0.0])
    for i, obj in enumerate(objs):
        zo = _capsule_hit(obj, o, r)
        nearer = zo < z
        z = np.where(nearer, zo, z)
        label = np.where(nearer, i + 1, label)
    return z, label


# -------------------------------------------------------------------------------- shading

def _normalise(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _tissue_albedo(t: dict, X: np.ndarray, Y: np.ndarray, photos: dict) -> np.ndarray:
    """Tinted photograph in world coordinates, darkened along Voronoi lobule borders and by
    wavy vessels."""
    tx = t["texture"]
    x, y = X - t["offset"][0], Y - t["offset"][1]
    c, s = math.cos(tx["angle"]), math.sin(tx["angle"])
    k = tx["px_per_mm"]
    px = k * (c * x - s * y) + tx["origin"][0]
    py = k * (s * x + c * y) + tx["origin"][1]
    ph = _sample(photos[tx["photo"]], px, py)
    lum = ph @ np.array([0.3, 0.55, 0.15])
    base = tx["tint"] * (1 - tx["contrast"] + tx["contrast"] * lum[..., None])
    albedo = (1 - tx["colour_keep"]) * base + tx["colour_keep"] * tx["tint"] * ph
    # lobules: the gap between the two nearest of a jittered lattice of cell centres
    cell = tx["lobule_mm"]
    g = (np.arange(LOBULE_CELLS) - LOBULE_CELLS / 2) * cell
    centres = np.stack(np.meshgrid(g, g), -1).reshape(-1, 2) + tx["lobule_jitter"] * cell
    dist, _ = cKDTree(centres).query(np.stack([x.ravel(), y.ravel()], 1), k=2)
    gap = ((dist[:, 1] - dist[:, 0]) / cell).reshape(x.shape)
    albedo = albedo * (1 - tx["lobule_depth"] * np.exp(-(gap / 0.08) ** 2))[..., None]
    # vessels: level lines of a domain-warped sinusoid
    wv, ph4 = tx["vessel_mm"], tx["vessel_phase"]
    warp = 0.4 * wv * np.sin(x / (1.7 * wv) + ph4[0]) + 0.3 * wv * np.sin(y / (1.3 * wv) + ph4[1])
    line = np.sin((x + 0.6 * y + warp) / wv * np.pi + ph4[2])
    vessel = np.exp(-(line / tx["vessel_width"]) ** 2) * (np.sin(y / (2.3 * wv) + ph4[3]) > -0.2)
    return albedo * (1 - 0.55 * vessel[..., None]) + 0.5 * vessel[..., None] * np.array([0.35, 0.04, 0.06])


def _object_albedo(obj: dict, p: np.ndarray, photos: dict) -> np.ndarray:
    """Metal or plastic with streaks along the axis and a dark sleeve near the entry (rods);
    a photograph wrapped round the capsule (pads)."""
    a, b = obj["a"], obj["b"]
    ln = float(np.linalg.norm(b - a))
    u = (b - a) / ln
    s = np.clip((p - a) @ u, 0, ln)
    perp = _normalise(np.cross(u, [0.0, 0.0, 1.0]) + 1e-12)
    ang = np.arctan2((p - a) @ np.cross(u, perp), (p - a) @ perp)
    if obj["kind"] == "pad":
        k = obj["photo_scale"]
        return _sample(photos[PAD_PHOTO], k * s + obj["photo_origin"][0],
                       k * obj["radius"] * ang + obj["photo_origin"][1])
    streak = 1 + obj["streaks"] * np.sin(7 * ang + obj["phase"]) * np.sin(0.9 * s + 2 * ang)
    grey = np.where(s < obj["sleeve"] * ln, obj["sleeve_albedo"], obj["base"] * streak)
    return grey[..., None] * np.array([1.0, 1.02, 1.05])


def _normals(t: dict, objs: list, p: np.ndarray, label: np.ndarray) -> np.ndarray:
    _, gx, gy = tissue_surface(t, p[..., 0], p[..., 1])
    n = _normalise(np.stack([gx, gy, -np.ones_like(gx)], -1))
    for i, obj in enumerate(objs):
        sel = label == i + 1
        if not sel.any():
            continue
        a, b = obj["a"], obj["b"]
        ln = float(np.linalg.norm(b - a))
        u = (b - a) / ln
        q = p[sel] - a
        s = np.clip(q @ u, 0, ln)
        n[sel] = _normalise(q - s[:, None] * u)
    return n


def shade(seq: dict, t: dict, objs: list, ox: float, z: np.ndarray, label: np.ndarray,
          u: np.ndarray, v: np.ndarray, photos: dict) -> np.ndarray:
    """Linear RGB radiance seen by the camera at (ox, 0, 0)."""
    cam = seq["camera"]
    f, cx, cy = cam["f"], (seq["w"] - 1) / 2, (seq["h"] - 1) / 2
    p = np.stack([ox + z * (u - cx) / f, z * (v - cy) / f, z], -1)
    n = _normals(t, objs, p, label)
    view = _normalise(np.array([ox, 0.0, 0.0]) - p)
    n = np.where((np.einsum("...i,...i", n, view) < 0)[..., None], -n, n)
    albedo = _tissue_albedo(t, p[..., 0], p[..., 1], photos)
    ks = np.full(z.shape, t["texture"]["ks"])
    rough = np.full(z.shape, t["texture"]["roughness"])
    wrap = np.full(z.shape, t["texture"]["wrap"])
    for i, obj in enumerate(objs):
        sel = label == i + 1
        if sel.any():
            albedo[sel] = _object_albedo(obj, p[sel], photos)
            ks[sel], rough[sel], wrap[sel] = obj["ks"], obj["roughness"], obj["wrap"]
    colour = cam["ambient"] * albedo
    z_ref = t["z0"]
    for pos, power in cam["lights"]:
        to_light = pos - p
        dist = np.linalg.norm(to_light, axis=-1)
        ldir = to_light / dist[..., None]
        fall = power * (z_ref / dist) ** 2
        ndl = np.einsum("...i,...i", n, ldir)
        diffuse = np.clip((ndl + wrap) / (1 + wrap), 0, None)
        half = _normalise(ldir + view)
        ndh = np.clip(np.einsum("...i,...i", n, half), 1e-4, 1.0)
        tan2 = (1 - ndh * ndh) / (ndh * ndh)
        spec = np.where(ndl > 0, np.exp(-tan2 / (rough * rough)), 0.0)
        colour = colour + (fall * diffuse)[..., None] * albedo + (fall * ks * spec)[..., None]
    return colour


def _sensor(rng: np.random.Generator, cam: dict, linear: np.ndarray, gain: float, which: int) -> np.ndarray:
    """Exposure, white balance, vignetting, lens blur, Poisson-Gaussian noise, Reinhard tone
    curve and gamma; 8-bit RGB."""
    h, w = linear.shape[:2]
    yy, xx = np.mgrid[0:h, 0:w]
    c = cam["vignette_centre"][which]
    r2 = ((xx - (0.5 + c[0]) * w) ** 2 + (yy - (0.5 + c[1]) * h) ** 2) / (0.25 * (w * w + h * h))
    vig = 1 - cam["vignette"][which] * r2 + 0.25 * cam["vignette"][which] * r2 * r2
    x = linear * gain * cam["white"] * vig[..., None]
    x = np.stack([ndimage.gaussian_filter(x[..., i], cam["blur"][which]) for i in range(3)], -1)
    x = np.clip(x + np.sqrt(cam["shot"] * np.clip(x, 0, None) + cam["read"] ** 2)
                * rng.standard_normal(x.shape), 0, None)
    wp2 = cam["tone_white"] ** 2
    y = x * (1 + x / wp2) / (1 + x)
    y = np.clip(y, 0, 1) ** (1 / cam["gamma"])
    return np.round(y * 255).astype(np.uint8)


def render_view(seq: dict, t: dict, objs: list, ox: float, photos: dict) -> np.ndarray:
    """Supersampled linear radiance of one camera, averaged to the pixel grid."""
    w, h, s = seq["w"], seq["h"], SUPERSAMPLE
    off = (np.arange(s) + 0.5) / s - 0.5
    v = (np.arange(h)[:, None] + off[None, :]).reshape(-1)
    u = (np.arange(w)[:, None] + off[None, :]).reshape(-1)
    vv, uu = np.meshgrid(v, u, indexing="ij")
    cx, cy = (w - 1) / 2, (h - 1) / 2
    z, label = raycast(t, objs, seq["camera"]["f"], ox, uu, vv, cx, cy)
    lin = shade(seq, t, objs, ox, z, label, uu, vv, photos)
    return lin.reshape(h, s, w, s, 3).mean((1, 3))


# ----------------------------------------------------------------------------- ground truth

def ground_truth(seq: dict, t: dict, objs: list) -> dict:
    """Disparity, depth, labels and occlusion at the left pixel centres."""
    cam, w, h = seq["camera"], seq["w"], seq["h"]
    f, b = cam["f"], cam["b"]
    cx, cy = (w - 1) / 2, (h - 1) / 2
    vv, uu = np.mgrid[0:h, 0:w].astype(np.float64)
    z, label = raycast(t, objs, f, 0.0, uu, vv, cx, cy)
    disp = f * b / z
    u_right = uu - disp
    # the ray from the right camera through the left pixel's surface point
    z_right, _ = raycast(t, objs, f, b, u_right, vv, cx, cy)
    hidden = z_right < z * (1 - 1e-6) - 1e-6
    out_of_frame = u_right < -0.5
    return dict(z=z, label=label, disparity=disp, occlusion=hidden | out_of_frame)


# ---------------------------------------------------------------------------- the matcher

def draw_matcher(rng: np.random.Generator) -> dict:
    """A census block matcher configuration for one sequence."""
    census = [(5, 5), (7, 7), (7, 9), (9, 7)][int(rng.integers(4))]
    return dict(census=list(census), window=int(rng.choice([5, 7, 9, 11])),
                uniqueness=float(rng.uniform(0.03, 0.12)), lr_tolerance=1.0)


def _grey(rgb8: np.ndarray) -> np.ndarray:
    return (77 * rgb8[..., 0].astype(np.int32) + 150 * rgb8[..., 1] + 29 * rgb8[..., 2]) >> 8


def census_transform(grey: np.ndarray, wh: int, ww: int) -> np.ndarray:
    """One bit per window neighbour (1 where darker than the centre), packed in uint64."""
    h, w = grey.shape
    ry, rx = wh // 2, ww // 2
    pad = np.pad(grey, ((ry, ry), (rx, rx)), mode="edge")
    code = np.zeros((h, w), np.uint64)
    bit = 0
    for dy in range(wh):
        for dx in range(ww):
            if dy == ry and dx == rx:
                continue
            darker = pad[dy:dy + h, dx:dx + w] < grey
            code |= darker.astype(np.uint64) << np.uint64(bit)
            bit += 1
    return code


def _box_sum(vol: np.ndarray, k: int) -> np.ndarray:
    """Sum over a k×k window (edge-replicated) of each slice of `[D, H, W]`, exact integers."""
    r = k // 2
    p = np.pad(vol, ((0, 0), (r + 1, r), (r + 1, r)), mode="edge").astype(np.int32)
    p[:, 0, :] = 0
    p[:, :, 0] = 0
    c = p.cumsum(1).cumsum(2)
    h, w = vol.shape[1:]
    return c[:, k:k + h, k:k + w] - c[:, :h, k:k + w] - c[:, k:k + h, :w] + c[:, :h, :w]


def _winner(agg: np.ndarray, uniqueness: float) -> tuple[np.ndarray, np.ndarray]:
    """(sub-pixel disparity, unique) from an aggregated cost volume `[D, H, W]`."""
    nd = agg.shape[0]
    best = agg.argmin(0)
    c0 = np.take_along_axis(agg, best[None], 0)[0].astype(np.float64)
    cm = np.take_along_axis(agg, np.clip(best - 1, 0, nd - 1)[None], 0)[0].astype(np.float64)
    cp = np.take_along_axis(agg, np.clip(best + 1, 0, nd - 1)[None], 0)[0].astype(np.float64)
    denom = cm - 2 * c0 + cp
    with np.errstate(invalid="ignore", divide="ignore"):
        delta = np.where(denom > 0, 0.5 * (cm - cp) / denom, 0.0)
    inner = (best > 0) & (best < nd - 1)
    disp = best + np.where(inner, np.clip(delta, -0.5, 0.5), 0.0)
    # second best outside the winner's ±1 neighbourhood
    dd = np.arange(nd)[:, None, None]
    masked = np.where(np.abs(dd - best[None]) <= 1, np.iinfo(np.int32).max, agg)
    second = masked.min(0).astype(np.float64)
    unique = (c0 * (1 + uniqueness) < second) & inner
    return disp, unique


def census_match(left8: np.ndarray, right8: np.ndarray, cfg: dict, nd: int) -> tuple[np.ndarray, np.ndarray]:
    """(left disparity with 0 where rejected, kept): census costs over disparities
    0 … nd−1, box aggregation, winner-take-all with a parabola fit, uniqueness ratio and
    the left-right check (the right disparity from the same cost volume)."""
    wh, ww = cfg["census"]
    cl = census_transform(_grey(left8), wh, ww)
    cr = census_transform(_grey(right8), wh, ww)
    h, w = cl.shape
    bits = wh * ww - 1
    vol = np.full((nd, h, w), bits, np.uint8)
    for d in range(nd):
        vol[d, :, d:] = np.bitwise_count(cl[:, d:] ^ cr[:, :w - d])
    agg = _box_sum(vol, cfg["window"])
    disp_l, uniq_l = _winner(agg, cfg["uniqueness"])
    # right view: the cost of right pixel x at disparity d is the left cost at x + d
    agg_r = np.full_like(agg, np.iinfo(np.int32).max // 4)
    for d in range(nd):
        agg_r[d, :, :w - d] = agg[d, :, d:]
    disp_r, _ = _winner(agg_r, cfg["uniqueness"])
    cols = np.arange(w)[None, :]
    xr = np.round(cols - disp_l).astype(np.int64)
    inside = xr - cfg["window"] // 2 - ww // 2 >= 0
    back = disp_r[np.arange(h)[:, None], np.clip(xr, 0, w - 1)]
    kept = uniq_l & inside & (np.abs(disp_l - back) <= cfg["lr_tolerance"])
    return np.where(kept, disp_l, 0.0).astype(np.float32), kept


def search_range(max_disparity: float) -> int:
    """The search range a user sets for the scene: a multiple of 8 with some headroom."""
    return int(min(MAX_SEARCH, 8 * math.ceil((1.15 * max_disparity + 4) / 8)))


def fill_holes(disp: np.ndarray, kept: np.ndarray) -> np.ndarray:
    """Each hole filled along its row with the farther (smaller) of the nearest kept values
    on either side, then smoothed inside the holes: coarse scored on every pixel."""
    h, w = disp.shape
    idx = np.where(kept, np.arange(w)[None, :], -1)
    left = np.maximum.accumulate(idx, 1)
    idx_r = np.where(kept, np.arange(w)[None, :], w)
    right = np.minimum.accumulate(idx_r[:, ::-1], 1)[:, ::-1]
    rows = np.arange(h)[:, None]
    lv = np.where(left >= 0, disp[rows, np.clip(left, 0, w - 1)], np.inf)
    rv = np.where(right < w, disp[rows, np.clip(right, 0, w - 1)], np.inf)
    fill = np.minimum(lv, rv)
    median = float(np.median(disp[kept])) if kept.any() else 1.0
    fill = np.where(np.isfinite(fill), fill, median)
    out = np.where(kept, disp, fill).astype(np.float64)
    smooth = ndimage.gaussian_filter(out, 2.0)
    return np.maximum(np.where(kept, out, smooth), 0.5).astype(np.float32)


# ------------------------------------------------------------------------- monocular depth

def draw_mono_model(rng: np.random.Generator) -> dict:
    """The parameters of one sequence's monocular-depth errors."""
    knots = np.concatenate([[0.0], np.cumsum(rng.dirichlet(np.full(4, 2.0)))])
    return dict(scale=float(np.exp(rng.uniform(math.log(0.02), math.log(20.0)))),
                shift=rng.uniform(-0.15, 0.6), relief=rng.uniform(0.35, 1.5), knots=knots,
                object_scale=rng.uniform(0.6, 1.35, 3), object_relief=rng.uniform(0.0, 0.8, 3),
                warp_amp=rng.uniform(0.02, 0.1), warp_k=rng.uniform(1.0, 4.0, (3, 2)) * rng.choice([-1, 1], (3, 2)),
                warp_phase=rng.uniform(0, 2 * np.pi, 3), texture_copy=rng.uniform(0.0, 0.06),
                bleed_sigma=rng.uniform(1.5, 5.0), bleed_band=rng.uniform(3.0, 10.0),
                blur=rng.uniform(0.5, 1.5), noise=rng.uniform(0.002, 0.01),
                drift=rng.uniform(0.0, 0.1), drift_phase=rng.uniform(0, 2 * np.pi, 2))


def _monotone(x: np.ndarray, knots: np.ndarray) -> np.ndarray:
    """A random increasing piecewise-linear map of [0, 1] onto itself."""
    return np.interp(x, np.linspace(0, 1, len(knots)), knots)


def monocular_depth(rng: np.random.Generator, model: dict, z: np.ndarray, label: np.ndarray,
                    left8: np.ndarray, k: int) -> np.ndarray:
    """Monocular depth of frame k (depth up to scale and shift) from the true depth `z`."""
    h, w = z.shape
    est = np.empty_like(z)
    tissue = label == 0
    # tissue: relief about the median scaled, then an order-preserving distortion
    lz = np.log(z)
    med = float(np.median(lz[tissue])) if tissue.any() else float(np.median(lz))
    rel = model["relief"] * (lz - med)
    lo, hi = rel.min(), rel.max()
    warped = lo + (hi - lo) * _monotone((rel - lo) / max(hi - lo, 1e-9), model["knots"])
    est[:] = np.exp(med + warped)
    # objects: own scale and compressed relief, kept in front of the tissue around them
    for i in range(1, int(label.max()) + 1):
        sel = label == i
        if not sel.any():
            continue
        j = (i - 1) % 3
        zm = float(np.median(z[sel]))
        obj = zm * model["object_scale"][j] * (z[sel] / zm) ** model["object_relief"][j]
        ring = ndimage.binary_dilation(sel, iterations=12) & tissue
        if ring.any():
            limit = 0.95 * float(est[ring].min())
            if obj.max() > limit:
                obj = obj * limit / obj.max()
        est[sel] = obj
    # boundaries bleed: blurred depth in a band around every object edge
    edges = label != ndimage.grey_erosion(label, size=3)
    if edges.any():
        band = ndimage.distance_transform_edt(~edges) < model["bleed_band"]
        est = np.where(band, ndimage.gaussian_filter(est, model["bleed_sigma"]), est)
    yy, xx = np.mgrid[0:h, 0:w] / max(h, w)
    field = sum(np.cos(2 * np.pi * (kx * xx + ky * yy) + ph)
                for (kx, ky), ph in zip(model["warp_k"], model["warp_phase"])) / 3
    est = est * np.exp(model["warp_amp"] * field)
    lum = ndimage.gaussian_filter(_grey(left8).astype(np.float64), 3.0)
    est = est * (1 - model["texture_copy"] * np.clip((lum - lum.mean()) / (lum.std() + 1e-9), -2, 2))
    est = ndimage.gaussian_filter(est, model["blur"])
    est = est * (1 + model["noise"] * ndimage.gaussian_filter(rng.standard_normal((h, w)), 2.0) * 4)
    drift = model["drift"]
    scale = model["scale"] * math.exp(drift * math.sin(1.3 * k + model["drift_phase"][0]))
    shift = model["shift"] + 0.5 * drift * math.sin(0.9 * k + model["drift_phase"][1])
    mono = scale * (est + shift * float(est.mean()))
    return np.maximum(mono, 1e-3 * scale * float(est.mean())).astype(np.float32)


# ----------------------------------------------------------------------------- the frames

def make_frame(seq: dict, k: int, photos: dict, nd: int) -> dict:
    """Frame k of a sequence: the arrays of ARRAYS."""
    rng = np.random.default_rng([seq["seed"], k])
    cam = seq["camera"]
    t, objs = scene_at(seq, k)
    gt = ground_truth(seq, t, objs)
    lin_l = render_view(seq, t, objs, 0.0, photos)
    lin_r = render_view(seq, t, objs, cam["b"], photos)
    # auto exposure of the rig, from the left view
    gain = cam["exposure"] / float(np.median(lin_l.mean(-1)))
    left8 = _sensor(rng, cam, lin_l, gain, 0)
    right8 = _sensor(rng, cam, lin_r, gain * cam["right_gain"], 1)
    coarse, kept = census_match(left8, right8, seq["matcher"], nd)
    mono = monocular_depth(rng, seq["mono"], gt["z"], gt["label"], left8, k)
    h, w = coarse.shape
    return dict(left=left8, coarse=coarse, coarse_filled=fill_holes(coarse, kept), mono=mono,
                gt=gt["disparity"].astype(np.float32), gt_valid=np.ones((h, w), bool),
                occlusion=gt["occlusion"], lrc=kept, fb=np.float64(cam["f"] * cam["b"]))


def _jsonable(x):
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    return x


def describe_sequence(seq: dict, nd: int) -> dict:
    """The parameters of a sequence as JSON."""
    objs = [{k: v for k, v in o.items()} for o in seq["objects"]]
    cam = dict(seq["camera"])
    tissue = dict(seq["tissue"], texture={k: v for k, v in seq["tissue"]["texture"].items()
                                          if k != "lobule_jitter"})
    cam["lights"] = [dict(position=p, power=pw) for p, pw in cam["lights"]]
    return _jsonable(dict(seed=seq["seed"], camera=cam, tissue=tissue, objects=objs,
                          motion=seq["motion"], matcher=dict(seq["matcher"], search_range=nd),
                          mono=seq["mono"]))


def generate(sequences=None, frames: int = FRAMES_PER_SEQUENCE, w: int = WIDTH,
             h: int = HEIGHT) -> tuple[list, dict]:
    """(frames, set.json dict) of the sequences with the given indices (default: all)."""
    sequences = range(SEQUENCES) if sequences is None else sequences
    photos = {n: load_photo(n) for n in PHOTOS}
    out, names, seq_of, described = [], [], [], []
    for i in sequences:
        seq = draw_sequence(SEQUENCE_SEEDS[i], w, h)
        nd = None
        for k in range(frames):
            if nd is None:   # the user sets the search range once, for the first frame
                t, objs = scene_at(seq, 0)
                nd = search_range(float(ground_truth(seq, t, objs)["disparity"].max()))
            out.append(make_frame(seq, k, photos, nd))
            names.append(f"{NAME}:seq{i}:{k}")
            seq_of.append(int(i))
        described.append(dict(index=int(i), **describe_sequence(seq, nd)))
    meta = dict(name=NAME, source="python -m dgornet.independent", frames=len(out), width=w,
                height=h, frame_names=names, frame_sequence=seq_of,
                sequence_seeds=[SEQUENCE_SEEDS[i] for i in sequences], photos=list(PHOTOS),
                coarse="census block matcher as it leaves its output (0 = rejected by the "
                       "uniqueness ratio or the left-right check)",
                consistent="the pixels the matcher kept (uniqueness and left-right check)",
                mono="layered piecewise monocular-depth error model (depth, unknown scale and "
                     "shift)",
                sequences=described)
    return out, meta


def stack(frames: list) -> dict:
    """Frames (dicts of arrays) to arrays with a leading frame axis."""
    return {k: np.stack([f[k] for f in frames]) for k in ARRAYS}


def save(out, frames: list, meta: dict) -> None:
    """Write `frames.npz` and `set.json`, the evaluation-set format."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(out / "frames.npz", **stack(frames))
    (out / "set.json").write_text(json.dumps(meta, indent=1))


# ------------------------------------------------------------------------ the frozen record

def array_digest(a: np.ndarray) -> str:
    """sha256 of an array's dtype, shape and bytes."""
    a = np.ascontiguousarray(a)
    h = hashlib.sha256(f"{a.dtype.str}{a.shape}".encode())
    h.update(a.tobytes())
    return h.hexdigest()


def frame_digests(frame: dict) -> dict:
    """{array name: sha256} of one frame."""
    return {k: array_digest(np.asarray(frame[k])) for k in ARRAYS}


def statistics(frames: list) -> dict:
    """Ground-truth and matcher statistics only (no refinement result)."""
    a = stack(frames)
    err = np.abs(a["coarse_filled"].astype(np.float64) - a["gt"])
    lrc, occ = a["lrc"], a["occlusion"]
    kept_err = err[lrc]
    return dict(frames=len(frames), occluded=float(occ.mean()), consistent=float(lrc.mean()),
                failed=float(1 - lrc.mean()),
                coarse_epe=dict(all=float(err.mean()), consistent=float(kept_err.mean()),
                                failed=float(err[~lrc].mean())),
                consistent_bad1=float((kept_err > 1).mean()),
                consistent_on_occluded=float((lrc & occ).sum() / max(occ.sum(), 1)),
                disparity_range=[float(a["gt"].min()), float(a["gt"].max())])


def environment() -> dict:
    """The library versions and CPU the digests were made with (floating-point results of
    vectorised maths may differ in the last bit on other CPUs or versions)."""
    import platform

    import matplotlib
    import PIL
    import scipy

    cpu = platform.processor()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next((ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name")), cpu)
    except OSError:
        pass
    return dict(python=platform.python_version(), numpy=np.__version__, scipy=scipy.__version__,
                pillow=PIL.__version__, matplotlib=matplotlib.__version__, cpu=cpu,
                machine=platform.machine())


def manifest(frames: list, meta: dict) -> dict:
    """The record that freezes the set: parameters, seeds, photographs and digests."""
    return dict(
        format="dgornet-independent-manifest-1", set=NAME,
        command="PYTHONPATH=python python -m dgornet.independent --out DIR",
        written=datetime.date.today().isoformat(),
        parameters=dict(width=meta["width"], height=meta["height"], sequences=SEQUENCES,
                        frames_per_sequence=FRAMES_PER_SEQUENCE, supersample=SUPERSAMPLE,
                        max_search=MAX_SEARCH, nearest_disparity=NEAREST_DISPARITY,
                        max_slope=MAX_SLOPE, sequence_seeds=list(SEQUENCE_SEEDS),
                        frame_seed="numpy default_rng([sequence seed, frame index])"),
        photos={n: photo_digest(n) for n in PHOTOS},
        environment=environment(),
        set_json_sha256=hashlib.sha256(json.dumps(meta, indent=1).encode()).hexdigest(),
        arrays={k: array_digest(v) for k, v in stack(frames).items()},
        frames=[dict(name=n, sequence=s, sha256=frame_digests(f))
                for n, s, f in zip(meta["frame_names"], meta["frame_sequence"], frames)],
        statistics=statistics(frames))


def check(frames: list, meta: dict, record: dict) -> list[str]:
    """Differences between generated frames and the frozen record (empty: identical)."""
    by_name = {f["name"]: f["sha256"] for f in record["frames"]}
    bad = []
    for n, f in zip(meta["frame_names"], frames):
        for k, digest in frame_digests(f).items():
            if by_name.get(n, {}).get(k) != digest:
                bad.append(f"{n}:{k}")
    return bad


def main(argv=None) -> None:
    p = argparse.ArgumentParser(prog="python -m dgornet.independent", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", required=True, help="the set's folder (frames.npz, set.json)")
    p.add_argument("--check", action="store_true",
                   help="compare the frames with independent_manifest.json (exit 1 if not equal)")
    p.add_argument("--write-manifest", action="store_true",
                   help="freeze: write independent_manifest.json from these frames")
    a = p.parse_args(argv)
    frames, meta = generate()
    save(a.out, frames, meta)
    print(json.dumps(statistics(frames), indent=1))
    if a.write_manifest:
        MANIFEST.write_text(json.dumps(manifest(frames, meta), indent=1) + "\n")
    if a.check:
        record = json.loads(MANIFEST.read_text())
        bad = check(frames, meta, record)
        same_meta = hashlib.sha256(json.dumps(meta, indent=1).encode()).hexdigest() == record["set_json_sha256"]
        print("manifest:", "identical" if not bad and same_meta else f"differs: {bad[:8]}")
        if bad or not same_meta:
            raise SystemExit(1)


if __name__ == "__main__":
    main()
