"""Synthetic stereo-laparoscopy sequences with ground truth, and the inputs DGORNet sees in use.

Scene (all lengths in mm, left camera at the origin looking down +Z, right camera at +b on X):
- a textured, deforming tissue surface at 40-150 mm, defined as a depth layer on an extended
  left-image grid (wider than the frame on the right, so the right camera's extra field of view
  exists); texture and relief live in *material* coordinates that move with a smooth pan /
  rotation / zoom ("camera motion") plus a breathing-like deformation ("tissue motion");
- one or two instrument shafts (cylinders, nearer than the tissue) entering from the border,
  moving smoothly, casting occlusions;
- Lambertian shading with a light at the laparoscope tip, 1/Z^2 fall-off and view-dependent
  Blinn-Phong specular highlights (computed separately for the left and right cameras).

Rendering: the left view is the front-most layer per pixel. The right view forward-warps every
layer along its rows (u_r = u_l - f*b/Z, rectified, no vertical disparity) as linear 1-D
segments with a z-buffer, so disocclusions, occlusions and foreshortening are geometrically
right. Ground truth: left disparity, left occlusion (left pixel not visible in the right view,
including out of frame), left optical flow k-1 -> k (analytic, from the motion model).

Inputs as in real use: coarse disparity from cv2.StereoSGBM on the 8-bit rendered pair, holes
inpainted (cv2.inpaint, Telea) the way a dense network leaves them smoothly filled; the right
disparity from the same matcher on the mirrored pair, giving the left-right-consistency mask
M_LRC (1 = consistent); simulated monocular depth alpha*g(Z)+beta with a smooth low-frequency
distortion, gamma-like non-linearity, compressed instrument relief, blur and noise (parameters
drawn per sequence); left and right optical flow k-1 -> k from cv2 DIS. Some training frames
have sparse ground truth (SCARED-like blobs).

Everything is deterministic by seed. Textures: procedural or scikit-image's bundled photographs
(none of them stereo pairs); the held-out split uses different photographs and procedural seeds.

CLI (from the repository root):
    PYTHONPATH=python python -m dgornet.synthdata --out DIR --seed S --sequences N --frames F \
        [--split train|test] [--width 320 --height 256] [--sparse-fraction 0.3]

Output: DIR/seq_XXXX.npz per sequence (arrays with a leading frame axis, see `SEQ_KEYS`) and
DIR/dataset.json (camera, split, seeds, textures per sequence).
"""

from __future__ import annotations

import argparse
import json
import math
import os
from pathlib import Path

import numpy as np

# Camera of the issue: f ~ 1035 px and baseline 4.4 mm at 1280x1024; scaled with the width.
REF_WIDTH, REF_FOCAL, BASELINE_MM = 1280, 1035.0, 4.4
NEAREST_MM = 23.0             # nothing is nearer (instrument entry 28 mm minus its radius)
FOCAL_SCALE = (0.7, 1.6)      # per-sequence focal length, relative to camera(width)
BASELINE_RANGE_MM = (3.0, 7.0)  # per-sequence stereo baseline

# Photographs bundled with scikit-image (no download). The held-out split and the out-of-family
# evaluation set (dgornet.evalsets) use photographs that training never sees.
TRAIN_PHOTOS = ("astronaut", "brick", "coffee", "grass", "gravel", "immunohistochemistry",
                "chelsea", "rocket", "moon", "page", "text", "horse", "microaneurysms",
                "colorwheel", "checkerboard", "binary_blobs", "shepp_logan_phantom")
TEST_PHOTOS = ("retina", "hubble_deep_field", "coins", "cell", "camera", "clock")

# Arrays in each seq_XXXX.npz (leading axis = frame):
SEQ_KEYS = {
    "left": "uint8 [F,H,W,3] rendered left image",
    "right": "uint8 [F,H,W,3] rendered right image",
    "gt_disparity": "float32 [F,H,W] left disparity in px (0 where gt_valid is false)",
    "gt_valid": "bool [F,H,W] ground truth available (sparse on some frames)",
    "occlusion": "bool [F,H,W] left pixel not visible in the right view (incl. out of frame)",
    "gt_flow": "float32 [F,H,W,2] left flow (dx,dy) from frame k-1 to k on frame k-1's grid; "
               "row k holds the flow into frame k (row 0 is zero)",
    "coarse": "float32 [F,H,W] matcher's left disparity, holes inpainted (all > 0)",
    "coarse_holes": "float32 [F,H,W] the same as the matcher leaves it: 0 = no match (and, when "
                    "the sequence's matcher punches LRC holes, 0 where the LRC check fails)",
    "coarse_right": "float32 [F,H,W] matcher's right disparity, holes inpainted",
    "lrc": "bool [F,H,W] M_LRC, left-right consistent (|dL - dR(x-dL)| <= 1 px, both valid)",
    "mono": "float32 [F,H,W] simulated monocular depth (affine-invariant, arbitrary units)",
    "flow_left": "float32 [F,H,W,2] DIS flow left k-1 -> k on frame k-1's grid (row 0 zero)",
    "flow_right": "float32 [F,H,W,2] DIS flow right k-1 -> k on frame k-1's grid (row 0 zero)",
}


def camera(width: int) -> tuple[float, float]:
    """The reference (focal px, baseline mm) for a frame `width` px wide; each sequence scales
    the focal length by FOCAL_SCALE and draws its baseline from BASELINE_RANGE_MM."""
    return REF_FOCAL * width / REF_WIDTH, BASELINE_MM


def search_range(max_disparity: float) -> int:
    """A matcher search range (multiple of 16) that covers `max_disparity` px."""
    return int(16 * math.ceil((max_disparity + 4.0) / 16.0))


# ---------------------------------------------------------------------------------- textures

def _photo(name: str, colour: bool = False) -> np.ndarray:
    """A scikit-image photograph in [0, 1]: luminance `[h,w]`, or RGB `[h,w,3]` with `colour`."""
    import skimage.data

    a = getattr(skimage.data, name)().astype(np.float64)
    if a.max() > 1.5:
        a /= 255.0
    if colour:
        return np.clip(a[..., :3] if a.ndim == 3 else np.stack([a] * 3, -1), 0, 1)
    if a.ndim == 3:
        a = a[..., :3] @ np.array([0.3, 0.5, 0.2])
    return a


def _resize(a: np.ndarray, h: int, w: int) -> np.ndarray:
    import cv2

    return cv2.resize(a.astype(np.float32), (w, h), interpolation=cv2.INTER_LINEAR).astype(np.float64)


def _noise(rng: np.random.Generator, size: int, octaves: int = 5) -> np.ndarray:
    """Multi-octave value noise in [0, 1], `size`x`size`."""
    out = np.zeros((size, size))
    amp, total = 1.0, 0.0
    for o in range(octaves):
        n = 4 * 2 ** o
        out += amp * _resize(rng.random((n, n)), size, size)
        total += amp
        amp *= 0.55
    out /= total
    return (out - out.min()) / max(out.max() - out.min(), 1e-9)


def _vessels(rng: np.random.Generator, size: int) -> np.ndarray:
    """Dark branching lines (blood vessels), 1 on vessels."""
    import cv2

    img = np.zeros((size, size), np.float32)
    for _ in range(rng.integers(4, 10)):
        p = rng.uniform(0, size, 2)
        ang = rng.uniform(0, 2 * np.pi)
        width = float(rng.uniform(1.0, 4.0))
        for _ in range(int(rng.integers(20, 60))):
            ang += rng.normal(0, 0.25)
            q = p + 8.0 * np.array([np.cos(ang), np.sin(ang)])
            cv2.line(img, tuple(int(v) for v in p), tuple(int(v) for v in q), 1.0,
                     max(1, int(round(width))), cv2.LINE_AA)
            p = q
            width = max(0.8, width * 0.985)
    return cv2.GaussianBlur(img, (0, 0), 1.2).astype(np.float64)


def make_texture(rng: np.random.Generator, split: str, size: int = 768) -> tuple[np.ndarray, str]:
    """Tissue-coloured RGB texture in [0,1] `[size,size,3]` and its description."""
    photos = TRAIN_PHOTOS if split == "train" else TEST_PHOTOS
    base = _noise(rng, size)
    if rng.random() < 0.65:
        name = photos[int(rng.integers(len(photos)))]
        ph = _photo(name)
        # random crop of at least half the photo, resized to the texture
        h, w = ph.shape
        ch, cw = int(h * rng.uniform(0.5, 1.0)), int(w * rng.uniform(0.5, 1.0))
        y0, x0 = int(rng.integers(0, h - ch + 1)), int(rng.integers(0, w - cw + 1))
        ph = _resize(ph[y0:y0 + ch, x0:x0 + cw], size, size)
        ph = (ph - ph.min()) / max(ph.max() - ph.min(), 1e-9)
        lum = 0.6 * ph + 0.4 * base
        desc = f"photo:{name}+noise"
    else:
        lum = base
        desc = "procedural"
    ves = _vessels(rng, size)
    # tissue palette: pink/red/yellowish, modulated by luminance and vessels
    c0 = np.array([0.75, 0.35, 0.35]) + rng.uniform(-0.1, 0.1, 3)
    c1 = np.array([0.95, 0.70, 0.60]) + rng.uniform(-0.1, 0.1, 3)
    cv = np.array([0.45, 0.08, 0.10])
    rgb = c0 + (c1 - c0) * lum[..., None]
    rgb = rgb * (1 - 0.6 * ves[..., None]) + cv * 0.6 * ves[..., None]
    return np.clip(rgb, 0.02, 1.0), desc


def _bilinear(tex: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Sample `tex` ([h,w] or [h,w,c]) at float coords with wrap-around (mirror tiling)."""
    h, w = tex.shape[:2]

    def mirror(a, n):
        a = np.mod(a, 2 * (n - 1))
        return np.where(a > n - 1, 2 * (n - 1) - a, a)

    x, y = mirror(x, w), mirror(y, h)
    x0 = np.clip(np.floor(x).astype(np.int64), 0, w - 2)
    y0 = np.clip(np.floor(y).astype(np.int64), 0, h - 2)
    fx, fy = x - x0, y - y0
    if tex.ndim == 3:
        fx, fy = fx[..., None], fy[..., None]
    return ((tex[y0, x0] * (1 - fx) + tex[y0, x0 + 1] * fx) * (1 - fy)
            + (tex[y0 + 1, x0] * (1 - fx) + tex[y0 + 1, x0 + 1] * fx) * fy)


def smooth_random(rng: np.random.Generator, h: int, w: int, cells: int = 3) -> np.ndarray:
    """Smooth field in [-1, 1] from a bicubic-upsampled `cells`x`cells` random grid."""
    import cv2

    g = rng.uniform(-1, 1, (cells + 1, cells + 1)).astype(np.float32)
    return cv2.resize(g, (w, h), interpolation=cv2.INTER_CUBIC).astype(np.float64).clip(-1.5, 1.5)


# ------------------------------------------------------------------------------ the scene

class Scene:
    """One sequence's scene parameters; `layers(t)` gives the layer maps at time t."""

    def __init__(self, rng: np.random.Generator, h: int, w: int, split: str):
        f_ref, _ = camera(w)
        self.f = f_ref * rng.uniform(*FOCAL_SCALE)
        self.b = rng.uniform(*BASELINE_RANGE_MM)
        self.max_disparity = self.f * self.b / NEAREST_MM
        # extra columns on the right of the layer grid, so the right camera's view exists
        self.margin = int(math.ceil(self.max_disparity)) + 8
        self.h, self.w, self.wx = h, w, w + self.margin
        # headlight vignetting and camera effects (haze from smoke, defocus) for this sequence
        self.vignette = rng.uniform(0.0, 0.5)
        self.haze = rng.uniform(0.1, 0.4) if rng.random() < 0.15 else 0.0
        self.defocus = rng.uniform(0.8, 2.0) if rng.random() < 0.15 else 0.0
        self.cx, self.cy = (w - 1) / 2, (h - 1) / 2
        self.tex, self.tex_desc = make_texture(rng, split)
        s = w / 320.0
        # material mapping: pan, rotation, zoom (texture px per image px)
        self.pan0 = rng.uniform(200, 560, 2)
        self.pan_v = rng.uniform(-2.0, 2.0, 2) * s
        self.rot0, self.rot_v = rng.uniform(0, 2 * np.pi), rng.uniform(-0.01, 0.01)
        self.zoom0, self.zoom_a = rng.uniform(0.9, 1.6) / s, rng.uniform(0, 0.04)
        self.phase = rng.uniform(0, 2 * np.pi)
        self.omega = rng.uniform(0.15, 0.35)
        # deformation: a few smooth sine displacements (image px)
        self.defo = [(rng.uniform(-1, 1, 2) * 2 * np.pi / (w * rng.uniform(0.6, 1.5)),
                      rng.uniform(0, 2 * np.pi), rng.uniform(1.0, 4.0) * s, rng.uniform(0, 2 * np.pi))
                     for _ in range(3)]
        # depth: base, tilt and relief in material coordinates
        self.z_base = rng.uniform(65, 110)
        self.z_tilt = rng.uniform(-25, 25, 2)
        self.relief = [(rng.uniform(-1, 1, 2) * 2 * np.pi / rng.uniform(150, 500),
                        rng.uniform(0, 2 * np.pi), rng.uniform(3, 12)) for _ in range(4)]
        self.breath = rng.uniform(1.0, 4.0)
        self.z_drift = rng.uniform(-1.0, 1.0)
        self.ks, self.shin = rng.uniform(0.3, 0.9), rng.uniform(15, 60)
        self.exposure = rng.uniform(0.8, 1.2)
        self.instruments = [self._instrument(rng) for _ in range(int(rng.integers(1, 4)))]

    def _instrument(self, rng):
        side = rng.choice(["bottom", "left", "right", "top"], p=[0.4, 0.2, 0.3, 0.1])
        w, h = self.w, self.h
        if side == "bottom":
            e = np.array([rng.uniform(0.1, 0.9) * w, h + 10.0])
            ang = -np.pi / 2 + rng.uniform(-0.6, 0.6)
        elif side == "top":
            e = np.array([rng.uniform(0.2, 0.8) * w, -10.0])
            ang = np.pi / 2 + rng.uniform(-0.5, 0.5)
        elif side == "left":
            e = np.array([-10.0, rng.uniform(0.2, 0.9) * h])
            ang = rng.uniform(-0.5, 0.5)
        else:
            e = np.array([w + self.margin * 0.5, rng.uniform(0.2, 0.9) * h])
            ang = np.pi + rng.uniform(-0.5, 0.5)
        return dict(
            entry=e, ang=ang, length=rng.uniform(0.35, 0.75) * math.hypot(w, h),
            radius=rng.uniform(2.0, 4.5),          # mm
            z_frac_tip=rng.uniform(0.45, 0.85),    # tip depth / tissue depth at tip
            z_frac_entry=rng.uniform(0.55, 1.0),   # entry depth / tip depth
            v=rng.uniform(-1.5, 1.5, 2) * w / 320, w_ang=rng.uniform(-0.02, 0.02),
            w_len=rng.uniform(-2, 2) * w / 320, phase=rng.uniform(0, 2 * np.pi),
            color=np.array([0.55, 0.57, 0.6]) * rng.uniform(0.2, 1.1),
            ks=rng.uniform(0.5, 1.0), shin=rng.uniform(20, 80),
        )

    # ---- tissue -----------------------------------------------------------------------
    def _affine(self, t):
        th = self.rot0 + self.rot_v * t
        z = self.zoom0 * (1 + self.zoom_a * math.sin(self.omega * 0.5 * t + self.phase))
        c, s = math.cos(th), math.sin(th)
        L = z * np.array([[c, -s], [s, c]])
        return L, self.pan0 + self.pan_v * t

    def _defo(self, u, v, t):
        du = np.zeros_like(u)
        dv = np.zeros_like(u)
        for k, ph, amp, ph2 in self.defo:
            a = amp * math.sin(self.omega * t + ph2)
            arg = k[0] * u + k[1] * v + ph
            du += a * np.sin(arg)
            dv += a * np.cos(arg)
        return du, dv

    def material(self, u, v, t):
        """Material (texture) coordinates seen at image point (u, v) at time t."""
        L, c = self._affine(t)
        du, dv = self._defo(u, v, t)
        x, y = u - self.cx + du, v - self.cy + dv
        return L[0, 0] * x + L[0, 1] * y + c[0], L[1, 0] * x + L[1, 1] * y + c[1]

    def material_inverse(self, mx, my, t, iters=6):
        """Image point showing material (mx, my) at time t (fixed-point inversion)."""
        L, c = self._affine(t)
        Li = np.linalg.inv(L)
        x = Li[0, 0] * (mx - c[0]) + Li[0, 1] * (my - c[1])
        y = Li[1, 0] * (mx - c[0]) + Li[1, 1] * (my - c[1])
        u, v = x + self.cx, y + self.cy
        for _ in range(iters):
            du, dv = self._defo(u, v, t)
            u, v = x - du + self.cx, y - dv + self.cy
        return u, v

    def tissue_depth(self, u, v, mx, my, t):
        z = self.z_base + self.z_drift * t
        z = z + self.z_tilt[0] * (u / self.w - 0.5) + self.z_tilt[1] * (v / self.h - 0.5)
        for k, ph, amp in self.relief:
            z = z + amp * np.sin(k[0] * mx + k[1] * my + ph)
        z = z + self.breath * math.sin(self.omega * t + self.phase) * np.cos(
            2 * np.pi * (u / self.w - 0.5)) * np.cos(np.pi * (v / self.h - 0.5))
        return np.clip(z, 40.0, 150.0)

    # ---- instruments ------------------------------------------------------------------
    def _shaft(self, ins, t):
        e = ins["entry"] + ins["v"] * 8 * np.sin(0.1 * t + ins["phase"])
        ang = ins["ang"] + ins["w_ang"] * 8 * np.sin(0.13 * t + ins["phase"])
        length = ins["length"] + ins["w_len"] * 8 * np.sin(0.11 * t + ins["phase"])
        d = np.array([math.cos(ang), math.sin(ang)])
        n = np.array([-d[1], d[0]])
        return e, d, n, length

    def _shaft_depths(self, ins, t, e, d, length):
        tip = e + d * length
        tu, tv = np.array([tip[0]]), np.array([tip[1]])
        mx, my = self.material(tu, tv, t)
        z_tip = max(30.0, ins["z_frac_tip"] * float(self.tissue_depth(tu, tv, mx, my, t)[0]))
        z_entry = max(28.0, ins["z_frac_entry"] * z_tip)
        return z_entry, z_tip

    def instrument_layer(self, ins, t, uu, vv):
        """(mask, depth, s, c_norm) of one shaft on the grid (uu, vv)."""
        e, d, n, length = self._shaft(ins, t)
        z_entry, z_tip = self._shaft_depths(ins, t, e, d, length)
        pu, pv = uu - e[0], vv - e[1]
        s = pu * d[0] + pv * d[1]
        c = pu * n[0] + pv * n[1]
        sc = np.clip(s, 0, length)
        zc = z_entry + (z_tip - z_entry) * sc / length
        r = self.f * ins["radius"] / zc
        cn = c / r
        # rounded tip: beyond the tip, distance to the tip point
        beyond = s > length
        dist_tip = np.hypot(s - length, c) / r
        mask = (s >= 0) & (np.abs(cn) < 1) & ~beyond | (beyond & (dist_tip < 1))
        q = np.where(beyond, dist_tip, np.abs(cn))
        depth = zc - ins["radius"] * np.sqrt(np.clip(1 - q ** 2, 0, 1))
        return mask, depth, s, cn

    def instrument_flow(self, ins, t0, t1, s, cn):
        """Image position at t1 of the shaft point (s, cn) at t0."""
        e, d, n, length = self._shaft(ins, t1)
        z_entry, z_tip = self._shaft_depths(ins, t1, e, d, length)
        sc = np.clip(s, 0, length)
        r = self.f * ins["radius"] / (z_entry + (z_tip - z_entry) * sc / length)
        return e[0] + s * d[0] + cn * r * n[0], e[1] + s * d[1] + cn * r * n[1]


def _normals(z: np.ndarray, f: float, cx: float, cy: float) -> np.ndarray:
    """Unit surface normals (towards the camera) of a depth map over the pixel grid."""
    h, w = z.shape
    vv, uu = np.mgrid[0:h, 0:w].astype(np.float64)
    X, Y = (uu - cx) * z / f, (vv - cy) * z / f
    P = np.stack([X, Y, z], -1)
    du = np.gradient(P, axis=1)
    dv = np.gradient(P, axis=0)
    n = np.cross(du, dv)
    n *= -np.sign(n[..., 2:3] + 1e-12)  # facing the camera (negative Z)
    return n / np.linalg.norm(n, axis=-1, keepdims=True).clip(1e-9)


def _shade(albedo, n, z, f, cx, cy, cam_x, light_x, ks, shin, exposure):
    """Diffuse and specular for a camera at (cam_x, 0, 0), light at (light_x, 0, 0)."""
    h, w = z.shape
    vv, uu = np.mgrid[0:h, 0:w].astype(np.float64)
    P = np.stack([(uu - cx) * z / f, (vv - cy) * z / f, z], -1)
    L = np.array([light_x, 0, 0]) - P
    L /= np.linalg.norm(L, axis=-1, keepdims=True)
    V = np.array([cam_x, 0, 0]) - P
    V /= np.linalg.norm(V, axis=-1, keepdims=True)
    H = L + V
    H /= np.linalg.norm(H, axis=-1, keepdims=True)
    ndl = np.clip((n * L).sum(-1), 0, 1)
    ndh = np.clip((n * H).sum(-1), 0, 1)
    fall = np.clip((70.0 / z) ** 2, 0.25, 2.5) * exposure
    diffuse = albedo * (0.15 + 0.85 * ndl)[..., None] * fall[..., None]
    spec = ks * ndh ** shin * fall
    return diffuse, spec


def forward_warp_right(layers, f, b, w_out):
    """Render the right view from left-grid layers by 1-D segment rasterisation per row.

    `layers`: list of dicts with `mask [H,Wx]`, `depth [H,Wx]`, `attr [H,Wx,C]`.
    Returns (attr [H,w_out,C], depth [H,w_out]); uncovered pixels get depth inf.
    """
    h, wx = layers[0]["depth"].shape
    C = layers[0]["attr"].shape[-1]
    flat_idx, flat_z, flat_a = [], [], []
    rows = np.arange(h)[:, None]
    for lay in layers:
        m, z, a = lay["mask"], lay["depth"], lay["attr"]
        x = np.arange(wx)[None, :] - f * b / z             # right-image x of each sample
        seg = m[:, :-1] & m[:, 1:]
        x0, x1 = x[:, :-1], x[:, 1:]
        span = x1 - x0
        seg &= span > 1e-3                                 # back-facing segments vanish
        for k in range(4):
            ur = np.ceil(x0) + k
            ok = seg & (ur < x1) & (ur >= 0) & (ur < w_out)
            if not ok.any():
                continue
            tt = np.where(ok, (ur - x0) / np.where(span > 0, span, 1), 0)
            r_i, c_i = np.nonzero(ok)
            tk = tt[r_i, c_i]
            zz = z[r_i, c_i] * (1 - tk) + z[r_i, c_i + 1] * tk
            aa = a[r_i, c_i] * (1 - tk[:, None]) + a[r_i, c_i + 1] * tk[:, None]
            flat_idx.append(r_i * w_out + ur[r_i, c_i].astype(np.int64))
            flat_z.append(zz)
            flat_a.append(aa)
    idx = np.concatenate(flat_idx)
    zz = np.concatenate(flat_z)
    aa = np.concatenate(flat_a)
    order = np.lexsort((zz, idx))
    idx, zz, aa = idx[order], zz[order], aa[order]
    first = np.ones(idx.size, bool)
    first[1:] = idx[1:] != idx[:-1]
    out_a = np.zeros((h * w_out, C))
    out_z = np.full(h * w_out, np.inf)
    out_a[idx[first]] = aa[first]
    out_z[idx[first]] = zz[first]
    del rows
    return out_a.reshape(h, w_out, C), out_z.reshape(h, w_out)


def front_layer(layers) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(index, depth, attributes) of the front-most layer at each grid pixel (the left view)."""
    zstack = np.stack([np.where(lay["mask"], lay["depth"], np.inf) for lay in layers])
    front = np.argmin(zstack, 0)
    z = np.take_along_axis(zstack, front[None], 0)[0]
    attr = np.stack([lay["attr"] for lay in layers])
    return front, z, np.take_along_axis(attr, front[None, ..., None], 0)[0]


def right_view(layers, f, b, w_out) -> tuple[np.ndarray, np.ndarray]:
    """`forward_warp_right`, with back-facing slivers filled from the nearest covered pixel
    on their left."""
    a_r, zr = forward_warp_right(layers, f, b, w_out)
    holes = ~np.isfinite(zr)
    if holes.any():
        h = zr.shape[0]
        idx = np.where(~holes, np.arange(w_out)[None, :], 0)
        np.maximum.accumulate(idx, axis=1, out=idx)
        a_r = a_r[np.arange(h)[:, None], idx]
        zr = zr[np.arange(h)[:, None], idx]
    return a_r, zr


def left_occlusion(disp: np.ndarray, zl: np.ndarray, zr: np.ndarray) -> np.ndarray:
    """Left pixels whose match is out of the right frame or hidden behind something nearer."""
    h, w = disp.shape
    ur = np.round(np.arange(w)[None, :] - disp).astype(np.int64)
    zr_at = zr[np.arange(h)[:, None], np.clip(ur, 0, w - 1)]
    return (ur < 0) | (zr_at < zl * 0.985)


def render_frame(scene: Scene, t: float, rng: np.random.Generator):
    """Render one stereo frame. Returns a dict with left/right float images, GT maps and the
    per-pixel layer info needed for flow."""
    import cv2

    h, w, wx, f, b = scene.h, scene.w, scene.wx, scene.f, scene.b
    vv, uu = np.mgrid[0:h, 0:wx].astype(np.float64)
    mx, my = scene.material(uu, vv, t)
    zt = scene.tissue_depth(uu, vv, mx, my, t)
    albedo = _bilinear(scene.tex, mx, my)
    nt = _normals(zt, f, scene.cx, scene.cy)
    layers = []
    dL, sL = _shade(albedo, nt, zt, f, scene.cx, scene.cy, 0.0, b / 2, scene.ks, scene.shin,
                    scene.exposure)
    dR, sR = _shade(albedo, nt, zt, f, scene.cx, scene.cy, b, b / 2, scene.ks, scene.shin,
                    scene.exposure)
    layers.append(dict(mask=np.ones((h, wx), bool), depth=zt,
                       attr=np.concatenate([dL, sL[..., None], dR, sR[..., None]], -1),
                       kind=0))
    ins_info = []
    for i, ins in enumerate(scene.instruments):
        m, z, s, cn = scene.instrument_layer(ins, t, uu, vv)
        zi = np.where(m, z, 1e3)
        ni = _normals(np.where(m, z, cv2.GaussianBlur(zi.astype(np.float32), (0, 0), 2)), f,
                      scene.cx, scene.cy)
        stripes = 0.85 + 0.15 * np.sin(s * 0.35)
        alb = ins["color"][None, None, :] * stripes[..., None]
        dLi, sLi = _shade(alb, ni, zi, f, scene.cx, scene.cy, 0.0, b / 2, ins["ks"], ins["shin"],
                          scene.exposure)
        dRi, sRi = _shade(alb, ni, zi, f, scene.cx, scene.cy, b, b / 2, ins["ks"], ins["shin"],
                          scene.exposure)
        layers.append(dict(mask=m, depth=zi,
                           attr=np.concatenate([dLi, sLi[..., None], dRi, sRi[..., None]], -1),
                           kind=i + 1))
        ins_info.append((m, s, cn))
    front, zl, a_l = front_layer(layers)
    left = a_l[..., 0:3] + a_l[..., 3:4]
    specular = a_l[..., 3]
    a_r, zr = right_view(layers, f, b, w)
    right = a_r[..., 4:7] + a_r[..., 7:8]
    zl, left, front, specular = zl[:, :w], left[:, :w], front[:, :w], specular[:, :w]
    disp = f * b / zl
    occ = left_occlusion(disp, zl, zr)
    # camera: vignetting, haze (smoke), optical blur, exposure clip, sensor noise
    r2 = ((uu[:, :w] - scene.cx) ** 2 + (vv[:, :w] - scene.cy) ** 2) / (scene.cx ** 2 + scene.cy ** 2)
    vignette = (1.0 - scene.vignette * r2)[..., None]
    haze = scene.haze * (0.6 + 0.4 * smooth_random(rng, h, w, 3))[..., None] if scene.haze else 0.0
    sigma = max(0.6, scene.defocus)
    imgs = []
    for im in (left, right):
        im = im * vignette
        im = im * (1 - haze) + haze * np.array([0.9, 0.85, 0.85])
        im = cv2.GaussianBlur(im.astype(np.float32), (0, 0), sigma).astype(np.float64)
        im = im + rng.normal(0, 0.008, im.shape)
        imgs.append(np.clip(im, 0, 1))
    return dict(left=imgs[0], right=imgs[1], disparity=disp, depth=zl, occlusion=occ,
                front=front, ins_info=ins_info, uu=uu[:, :w], vv=vv[:, :w], specular=specular)


def gt_flow(scene: Scene, fr: dict, t0: float, t1: float) -> np.ndarray:
    """Analytic left optical flow from time t0 to t1 on frame t0's grid, `[H,W,2]`."""
    uu, vv, front = fr["uu"], fr["vv"], fr["front"]
    mx, my = scene.material(uu, vv, t0)
    u1, v1 = scene.material_inverse(mx, my, t1)
    for i, (ins, (m, s, cn)) in enumerate(zip(scene.instruments, fr["ins_info"])):
        sel = front == i + 1
        if sel.any():
            s_, cn_ = s[:, :scene.w], cn[:, :scene.w]
            iu, iv = scene.instrument_flow(ins, t0, t1, s_, cn_)
            u1 = np.where(sel, iu, u1)
            v1 = np.where(sel, iv, v1)
    return np.stack([u1 - uu, v1 - vv], -1).astype(np.float32)


# ----------------------------------------------------------------------- simulated inputs

def matcher_config(rng: np.random.Generator, min_disparity: float, max_disparity: float) -> dict:
    """A classical matcher configuration as users run them: SGBM (three modes, block sizes
    3-9) or block matching, with or without left-right-consistency hole punching; its search
    range covers [min_disparity, max_disparity] as a user would set it for the scene."""
    kind = "bm" if rng.random() < 0.25 else "sgbm"
    lo = int(16 * math.floor(0.8 * min_disparity / 16))
    cfg = dict(kind=kind, min_disparity=lo,
               num_disparities=min(search_range(max_disparity - lo), 256),
               uniqueness=int(rng.integers(5, 16)), speckle_window=int(rng.choice([0, 50, 100])),
               speckle_range=int(rng.integers(1, 3)), lrc_punch=bool(rng.random() < 0.5))
    if kind == "sgbm":
        cfg.update(block=int(rng.choice([3, 5, 7, 9])),
                   mode=str(rng.choice(["sgbm", "3way", "hh4"])), p2_factor=int(rng.choice([16, 32, 64])))
    else:
        cfg.update(block=int(rng.choice([9, 11, 15, 21])))
    return cfg


def _matcher(cfg: dict):
    import cv2

    bs = cfg["block"]
    if cfg["kind"] == "bm":
        m = cv2.StereoBM_create(numDisparities=cfg["num_disparities"], blockSize=bs)
        m.setMinDisparity(cfg.get("min_disparity", 0))
        m.setUniquenessRatio(cfg["uniqueness"])
        m.setSpeckleWindowSize(cfg["speckle_window"])
        m.setSpeckleRange(cfg["speckle_range"])
        m.setTextureThreshold(10)
        return m
    mode = {"sgbm": cv2.STEREO_SGBM_MODE_SGBM, "3way": cv2.STEREO_SGBM_MODE_SGBM_3WAY,
            "hh4": cv2.STEREO_SGBM_MODE_HH4}[cfg["mode"]]
    return cv2.StereoSGBM_create(minDisparity=cfg.get("min_disparity", 0),
                                 numDisparities=cfg["num_disparities"],
                                 blockSize=bs, P1=8 * 3 * bs * bs,
                                 P2=cfg["p2_factor"] * 3 * bs * bs, disp12MaxDiff=-1,
                                 uniquenessRatio=cfg["uniqueness"],
                                 speckleWindowSize=cfg["speckle_window"],
                                 speckleRange=cfg["speckle_range"], preFilterCap=31, mode=mode)


def _match(matcher, cfg: dict, a8: np.ndarray, b8: np.ndarray) -> np.ndarray:
    import cv2

    if cfg["kind"] == "bm":
        a8 = cv2.cvtColor(a8, cv2.COLOR_RGB2GRAY)
        b8 = cv2.cvtColor(b8, cv2.COLOR_RGB2GRAY)
    return matcher.compute(a8, b8).astype(np.float32) / 16.0


def fill_holes(disp: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Smoothly inpaint invalid disparity (cv2 Telea), as a dense network leaves holes filled."""
    import cv2

    if valid.all():
        return disp.astype(np.float32)
    d = np.where(valid, disp, 0).astype(np.float32)
    filled = cv2.inpaint(d, (~valid).astype(np.uint8), 5, cv2.INPAINT_TELEA)
    filled = np.where(valid, d, cv2.GaussianBlur(filled, (0, 0), 2.0))
    return np.maximum(filled, 0.5).astype(np.float32)


DEFAULT_MATCHER = dict(kind="sgbm", min_disparity=0, num_disparities=48, block=5, mode="3way", p2_factor=32,
                       uniqueness=10, speckle_window=60, speckle_range=2, lrc_punch=False)


def stereo_inputs(left8: np.ndarray, right8: np.ndarray, cfg: dict | None = None):
    """(coarse_left, coarse_right, lrc, holes): the matcher `cfg` both ways, holes filled,
    M_LRC, and the left disparity as the matcher leaves it (0 = no match; with
    `cfg["lrc_punch"]` also 0 where the left-right check fails)."""
    cfg = cfg or DEFAULT_MATCHER
    nd = cfg["num_disparities"] + cfg.get("min_disparity", 0)
    m = _matcher(cfg)
    dl = _match(m, cfg, left8, right8)
    # Right disparity: the same matcher on the mirrored pair. The mirrored images are padded
    # (edge replicate) by the search range first, so the matcher's blind band at the start of
    # the row falls outside the right image instead of on its right border.
    pad = ((0, 0), (nd, 0), (0, 0))
    rf = np.pad(np.ascontiguousarray(right8[:, ::-1]), pad, mode="edge")
    lf = np.pad(np.ascontiguousarray(left8[:, ::-1]), pad, mode="edge")
    dr = _match(m, cfg, rf, lf)[:, nd:][:, ::-1]
    # the matcher marks "no match" as min_disparity − 1
    lo = max(cfg.get("min_disparity", 0), 0.0)
    vl, vr = (dl >= lo) & (dl > 0), (dr >= lo) & (dr > 0)
    h, w = dl.shape
    xr = np.round(np.arange(w)[None, :] - dl).astype(np.int64)
    inside = (xr >= 0) & (xr < w)
    dr_at = dr[np.arange(h)[:, None], np.clip(xr, 0, w - 1)]
    lrc = vl & inside & (dr_at > 0) & (np.abs(dl - dr_at) <= 1.0)
    kept = lrc if cfg["lrc_punch"] else vl
    holes = np.where(kept, dl, 0).astype(np.float32)
    return fill_holes(dl, vl), fill_holes(dr, vr), lrc, holes


class MonoSim:
    """Per-sequence monocular-depth simulator (affine-invariant depth with structured errors)."""

    def __init__(self, rng: np.random.Generator, h: int, w: int):
        self.alpha = float(np.exp(rng.uniform(np.log(0.05), np.log(5.0))))
        self.beta_rel = rng.uniform(-0.3, 1.0)
        self.gamma = rng.uniform(0.8, 1.25)
        self.amp = rng.uniform(0.03, 0.15)
        self.field = smooth_random(rng, h, w, int(rng.integers(2, 5)))
        self.field2 = smooth_random(rng, h, w, 2)
        self.blur = rng.uniform(0.8, 3.0)
        self.noise = rng.uniform(0.003, 0.02)
        self.inst_gain = rng.uniform(0.0, 1.0)   # instruments' relief compressed toward tissue
        self.spec_bump = rng.uniform(0.0, 0.15)  # highlights read as bumps toward the camera
        self.drift = rng.uniform(0.0, 0.08)      # frame-to-frame drift of scale and shift
        self.log_scale = 0.0
        self.shift = 0.0

    def __call__(self, rng, t, depth, tissue_depth, front, specular=None):
        import cv2

        z = np.where(front > 0, tissue_depth - self.inst_gain * (tissue_depth - depth), depth)
        if specular is not None and self.spec_bump > 0:
            bump = cv2.GaussianBlur(np.clip(specular, 0, 1).astype(np.float32), (0, 0), 2.0)
            z = z * (1 - self.spec_bump * np.clip(bump * 3, 0, 1))
        wob = self.field * math.cos(0.05 * t) + self.field2 * math.sin(0.05 * t)
        z = z * (1 + self.amp * wob)
        zn = (z / 80.0) ** self.gamma * 80.0
        zn = cv2.GaussianBlur(zn.astype(np.float32), (0, 0), self.blur).astype(np.float64)
        zn = zn * (1 + self.noise * rng.standard_normal(zn.shape))
        # a monocular network's scale and shift are not stable over a video
        self.log_scale += self.drift * rng.standard_normal()
        self.shift += 0.5 * self.drift * rng.standard_normal()
        mono = self.alpha * math.exp(self.log_scale) * (
            zn + (self.beta_rel + self.shift) * float(np.mean(zn)))
        floor = 1e-3 * self.alpha * float(np.mean(zn))
        return np.maximum(mono, floor).astype(np.float32)


def dense_network_coarse(rng: np.random.Generator, gt: np.ndarray, occlusion: np.ndarray):
    """(filled, holes): a coarse map as a dense stereo *network* leaves it, simulated from the
    ground truth: sub-pixel noise and a smooth bias, the nearer surface fattened by a few px
    across depth edges and smeared into part of the occluded band, a few outlier blobs; the
    holes version drops what a left-right check would (the rest of the occluded band, the
    left border, the outliers) to 0."""
    import cv2

    h, w = gt.shape
    sigma = rng.uniform(0.1, 0.6)
    coarse = gt + sigma * rng.standard_normal((h, w)) + rng.uniform(0, 1.0) * smooth_random(
        rng, h, w, int(rng.integers(3, 8)))
    # fattening: the max disparity over a short row window bleeds across edges
    k = int(rng.integers(1, 4)) * 2 + 1
    near = cv2.dilate(gt.astype(np.float32), np.ones((1, k), np.uint8))
    edge = (near - gt) > 2.0
    coarse = np.where(edge, near + sigma * rng.standard_normal((h, w)), coarse)
    kf = int(rng.integers(5, 26))
    fat = cv2.dilate(gt.astype(np.float32), np.ones((1, kf), np.uint8))
    smear = smooth_random(rng, h, w, 8) > rng.uniform(-0.6, 0.4)
    occ_fat = occlusion & smear
    coarse = np.where(occ_fat, fat, coarse)
    # the rest of the occluded band: interpolated background-ish guesses
    guess = gt + rng.uniform(-0.3, 0.3) * gt * smooth_random(rng, h, w, 6)
    coarse = np.where(occlusion & ~smear, guess, coarse)
    blobs = smooth_random(rng, h, w, int(rng.integers(8, 16))) > rng.uniform(0.9, 1.2)
    coarse = np.where(blobs, coarse + rng.choice([-1, 1]) * rng.uniform(4, 15), coarse)
    coarse = np.maximum(coarse, 0.5).astype(np.float32)
    out_of_frame = np.arange(w)[None, :] < gt
    give_up = (occlusion & ~smear) | out_of_frame | blobs | (
        occlusion & (rng.random((h, w)) < rng.uniform(0, 0.5)))
    return coarse, np.where(give_up, 0, coarse).astype(np.float32)


def sparse_mask(rng: np.random.Generator, h: int, w: int) -> np.ndarray:
    """SCARED-like sparse ground-truth coverage: blobs covering 3-30 % of the frame."""
    field = smooth_random(rng, h, w, int(rng.integers(6, 14)))
    frac = rng.uniform(0.03, 0.3)
    return field > np.quantile(field, 1 - frac)


def dis_flow(a8: np.ndarray, b8: np.ndarray) -> np.ndarray:
    import cv2

    dis = cv2.DISOpticalFlow_create(cv2.DISOPTICAL_FLOW_PRESET_MEDIUM)
    ga = cv2.cvtColor(a8, cv2.COLOR_RGB2GRAY)
    gb = cv2.cvtColor(b8, cv2.COLOR_RGB2GRAY)
    return dis.calc(ga, gb, None).astype(np.float32)


def to8(im: np.ndarray) -> np.ndarray:
    return np.clip(np.round(im * 255.0), 0, 255).astype(np.uint8)


def generate_sequence(seed: int, frames: int, h: int, w: int, split: str,
                      sparse_fraction: float) -> tuple[dict, dict]:
    """All arrays of one sequence (see SEQ_KEYS) and its description."""
    rng = np.random.default_rng(seed)
    scene = Scene(rng, h, w, split)
    mono_sim = MonoSim(rng, h, w)
    matcher = None
    dt = rng.uniform(0.6, 1.4)
    out = {k: [] for k in SEQ_KEYS}
    prev = None
    for k in range(frames):
        t = k * dt
        fr = render_frame(scene, t, rng)
        l8, r8 = to8(fr["left"]), to8(fr["right"])
        if matcher is None:  # set up for the scene's depth range, as a user would
            d = fr["disparity"]
            matcher = matcher_config(rng, float(d.min()), min(1.25 * float(d.max()) + 8,
                                                               scene.max_disparity))
        coarse, coarse_r, lrc, holes = stereo_inputs(l8, r8, matcher)
        # tissue depth behind instruments, for the monocular simulation
        uu, vv = fr["uu"], fr["vv"]
        mx, my = scene.material(uu, vv, t)
        mono = mono_sim(rng, t, fr["depth"], scene.tissue_depth(uu, vv, mx, my, t), fr["front"],
                        fr["specular"])
        valid = np.ones((h, w), bool)
        if split == "train" and rng.random() < sparse_fraction:
            valid = sparse_mask(rng, h, w)
        zero2 = np.zeros((h, w, 2), np.float32)
        if prev is None:
            fl = fr_l = fr_r = zero2
        else:
            fl = gt_flow(scene, prev[0], prev[1], t)
            fr_l = dis_flow(prev[2], l8)
            fr_r = dis_flow(prev[3], r8)
        out["left"].append(l8)
        out["right"].append(r8)
        out["gt_disparity"].append(np.where(valid, fr["disparity"], 0).astype(np.float32))
        out["gt_valid"].append(valid)
        out["occlusion"].append(fr["occlusion"])
        out["gt_flow"].append(fl)
        out["coarse"].append(coarse)
        out["coarse_holes"].append(holes)
        out["coarse_right"].append(coarse_r)
        out["lrc"].append(lrc)
        out["mono"].append(mono)
        out["flow_left"].append(fr_l)
        out["flow_right"].append(fr_r)
        prev = (fr, t, l8, r8)
    arrays = {k: np.stack(v) for k, v in out.items()}
    info = dict(seed=seed, texture=scene.tex_desc, instruments=len(scene.instruments),
                focal_px=scene.f, baseline_mm=scene.b, matcher=matcher,
                vignette=scene.vignette, haze=scene.haze, defocus=scene.defocus,
                mono=dict(alpha=mono_sim.alpha, beta_rel=mono_sim.beta_rel,
                          gamma=mono_sim.gamma, amp=mono_sim.amp, blur=mono_sim.blur,
                          noise=mono_sim.noise, inst_gain=mono_sim.inst_gain,
                          spec_bump=mono_sim.spec_bump, drift=mono_sim.drift))
    return arrays, info


def write_dataset(out: str | os.PathLike, seed: int, sequences: int, frames: int,
                  width: int = 320, height: int = 256, split: str = "train",
                  sparse_fraction: float = 0.3, verbose: bool = False) -> dict:
    """Write `sequences` sequences of `frames` frames to `out`; returns dataset.json's dict.
    Sequence i uses seed `seed * 1000 + i`."""
    import cv2

    cv2.setNumThreads(1)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    meta = dict(format="dgornet-synth-2", split=split, width=width, height=height,
                camera="per sequence (focal_px, baseline_mm in each sequence's entry)",
                seed=seed, frames=frames,
                sparse_fraction=sparse_fraction if split == "train" else 0.0,
                keys=SEQ_KEYS, sequences=[])
    for i in range(sequences):
        arrays, info = generate_sequence(seed * 1000 + i, frames, height, width, split,
                                         sparse_fraction)
        name = f"seq_{i:04d}.npz"
        np.savez(out / name, **arrays)
        info["file"] = name
        meta["sequences"].append(info)
        if verbose:
            occ = arrays["occlusion"].mean()
            print(f"{name}: {info['texture']}, {info['instruments']} instrument(s), "
                  f"occluded {occ:.3f}", flush=True)
    (out / "dataset.json").write_text(json.dumps(meta, indent=1))
    return meta


def main(argv=None) -> None:
    p = argparse.ArgumentParser(prog="python -m dgornet.synthdata", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", required=True)
    p.add_argument("--seed", type=int, required=True)
    p.add_argument("--sequences", type=int, default=12)
    p.add_argument("--frames", type=int, default=20)
    p.add_argument("--width", type=int, default=320)
    p.add_argument("--height", type=int, default=256)
    p.add_argument("--split", choices=("train", "test"), default="train")
    p.add_argument("--sparse-fraction", type=float, default=0.3)
    a = p.parse_args(argv)
    write_dataset(a.out, a.seed, a.sequences, a.frames, a.width, a.height, a.split,
                  a.sparse_fraction, verbose=True)


if __name__ == "__main__":
    main()
