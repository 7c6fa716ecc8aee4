"""Training frames in memory and random crop batches of frame pairs for the trainer.

A `FrameStore` holds frames of one resolution (synthetic sequences from `synthdata`, or
SCARED-style keyframes from `scared`) with everything the loss needs, and the list of training
pairs (k−1, k); keyframes without a temporal neighbour are pairs (k, k) with `has_flow` false,
so OFDLoss ignores them while the supervised and mask terms still train.

Preprocessing follows docs/MODEL.md §2 on the **full frame** (μS, μD and the position map are
those of the whole frame, as at inference), and crops are cut from the normalised planes, so the
network sees in training exactly what it sees at inference.

Stereo input as users give it: a store may hold, beside the hole-filled coarse map, the map as
the matcher left it (`coarse_holes`, 0 = no match). `make_batch(holes_fraction=p)` feeds that
version for a fraction p of the crop pairs; its invalid pixels reach the network as s = 0
exactly as the CLI passes a matcher's holes (MODEL.md §2 step 3). `network_fraction=q` feeds,
for a share q of the pairs on densely labelled frames, a simulated dense stereo-network map
instead (`synthdata.dense_network_coarse`, hole-filled or with LRC-style holes at random).

The stereo-weight target (`mask_target`): the paper's pseudo-label M_LRC ("lrc"), or, where
ground truth exists, whether the stereo input is actually right ("gt"): 1 where
|S − S_gt| ≤ 1 px, 0 from 2 px on, linear between, 0 on holes; M_LRC where there is no label.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from .preprocess import (DEFAULT_IMAGE_MEAN, DEFAULT_IMAGE_STD, align_depth, canvas_size,
                         inverse_depth, normalise_by_mean, normalise_image, position_map)


@dataclass
class FrameStore:
    """Frames of one size. Arrays have a leading frame axis; see `synthdata.SEQ_KEYS`."""

    left: np.ndarray          # uint8 [N,H,W,3]
    coarse: np.ndarray        # float32 [N,H,W] px, > 0
    mono: np.ndarray          # float32 [N,H,W] monocular depth (depth_kind "depth")
    gt: np.ndarray            # float32 [N,H,W] px
    gt_valid: np.ndarray      # bool [N,H,W]
    lrc: np.ndarray           # bool [N,H,W]
    flow_left: np.ndarray     # float32 [N,H,W,2] flow into frame k, on frame k−1's grid
    flow_right: np.ndarray    # float32 [N,H,W,2]
    pairs: np.ndarray         # int64 [P,3]: (index k−1, index k, has_flow)
    occlusion: np.ndarray | None = None
    names: list = field(default_factory=list)
    coarse_holes: np.ndarray | None = None   # float32 [N,H,W] px, 0 = no match
    fb: np.ndarray | None = None             # float64 [N] focal px × baseline mm per frame

    def __post_init__(self):
        n, h, w = self.coarse.shape
        self.h, self.w = h, w
        self.x = np.empty((n, 3, h, w), np.float32)
        self.s = np.empty((n, h, w), np.float32)
        self.d = np.empty((n, h, w), np.float32)
        self.mu_s = np.empty(n, np.float64)
        if self.coarse_holes is not None:
            self.s_holes = np.empty((n, h, w), np.float32)
            self.mu_s_holes = np.empty(n, np.float64)
        for i in range(n):
            self.x[i] = normalise_image(self.left[i] / 255.0, DEFAULT_IMAGE_MEAN, DEFAULT_IMAGE_STD)
            s, self.mu_s[i] = normalise_by_mean(self.coarse[i], "disparity")
            d, _ = normalise_by_mean(inverse_depth(self.mono[i], "depth"), "inverse depth")
            self.s[i], self.d[i] = s, d
            if self.coarse_holes is not None:
                self.s_holes[i], self.mu_s_holes[i] = normalise_by_mean(self.coarse_holes[i],
                                                                        "disparity")
        self._pos = {}
        self._network = {}   # frame index -> {holes: (coarse, s, μS)}, see network_coarse
        self._aligned = {}   # (frame, stereo variant) -> d after §2 step 3b

    def depth_for(self, i: int, variant, s_full: np.ndarray, depth_alignment: str) -> np.ndarray:
        """Frame i's normalised inverse depth as the network sees it beside the stereo map
        `s_full` (one of the frame's stereo variants, named by `variant`): §2 step 3b aligns
        it to that map, on the full frame as at inference."""
        if depth_alignment == "none":
            return self.d[i]
        key = (i, variant, depth_alignment)
        if key not in self._aligned:
            d, _, _ = align_depth(s_full.astype(np.float64), self.d[i].astype(np.float64),
                                  depth_alignment)
            self._aligned[key] = d.astype(np.float32)
        return self._aligned[key]

    def __len__(self):
        return self.coarse.shape[0]

    def network_coarse(self, i: int, holes: bool) -> tuple[np.ndarray, np.ndarray, float]:
        """(coarse px, s, μS) of frame i's simulated stereo-network map (cached, seeded by i)."""
        from .synthdata import dense_network_coarse

        if i not in self._network:
            filled, with_holes = dense_network_coarse(np.random.default_rng([7, i]), self.gt[i],
                                                      self.occlusion[i])
            self._network[i] = {}
            for key, c in ((False, filled), (True, with_holes)):
                s, mu = normalise_by_mean(c, "disparity")
                self._network[i][key] = (c, s.astype(np.float32), mu)
        return self._network[i][holes]

    def dense_label(self, i: int) -> bool:
        return self.occlusion is not None and bool(self.gt_valid[i].all())

    def position(self, n: int) -> np.ndarray:
        """The full frame's position map (canvas per §2), cropped back to H×W."""
        if n not in self._pos:
            hp, wp = canvas_size(self.h, self.w)
            self._pos[n] = position_map(hp, wp, n)[:, :self.h, :self.w].astype(np.float32)
        return self._pos[n]


def load_synthetic(directory) -> FrameStore:
    """All sequences of a `synthdata` dataset directory as one store."""
    directory = Path(directory)
    meta = json.loads((directory / "dataset.json").read_text())
    keys = ["left", "coarse", "mono", "gt_disparity", "gt_valid", "lrc", "flow_left",
            "flow_right", "occlusion"]
    if meta.get("format") != "dgornet-synth-1":
        keys.append("coarse_holes")
    parts = {k: [] for k in keys}
    pairs, names, fb, base = [], [], [], 0
    for seq in meta["sequences"]:
        with np.load(directory / seq["file"]) as z:
            for k in parts:
                parts[k].append(z[k])
            f = z["coarse"].shape[0]
        fb += [seq.get("focal_px", meta.get("focal_px", 0.0))
               * seq.get("baseline_mm", meta.get("baseline_mm", 0.0))] * f
        pairs += [(base + k - 1, base + k, 1) for k in range(1, f)]
        names += [f"{seq['file']}:{k}" for k in range(f)]
        base += f
    cat = {k: np.concatenate(v) for k, v in parts.items()}
    return FrameStore(left=cat["left"], coarse=cat["coarse"], mono=cat["mono"],
                      gt=cat["gt_disparity"], gt_valid=cat["gt_valid"], lrc=cat["lrc"],
                      flow_left=cat["flow_left"], flow_right=cat["flow_right"],
                      pairs=np.array(pairs, np.int64).reshape(-1, 3), occlusion=cat["occlusion"],
                      names=names, coarse_holes=cat.get("coarse_holes"),
                      fb=np.array(fb, np.float64))


def stereo_weight_target(coarse: np.ndarray, gt: np.ndarray, gt_valid: np.ndarray,
                         lrc: np.ndarray, kind: str = "gt") -> np.ndarray:
    """The target for M (1 = trust the stereo input) on one crop, float32; see the module doc."""
    has = coarse > 0
    lrc = lrc & has
    if kind == "lrc":
        return lrc.astype(np.float32)
    if kind != "gt":
        raise ValueError(f"mask target must be 'gt' or 'lrc', got {kind!r}")
    right = np.clip(2.0 - np.abs(coarse - gt), 0.0, 1.0)
    return np.where(has, np.where(gt_valid, right, lrc), 0.0).astype(np.float32)


def make_batch(stores: list[FrameStore], rng: np.random.Generator, pairs: int, crop: tuple,
               n_pos: int, holes_fraction: float = 0.0,
               mask_target: str = "lrc", network_fraction: float = 0.0,
               depth_alignment: str = "none") -> dict[str, torch.Tensor]:
    """A batch of `pairs` random crop pairs (same crop in frames k−1 and k).

    Returns network inputs `x, pos, d, s` and loss targets for 2·pairs crops laid out as
    [k−1 crops | k crops] (see losses.semi_supervised_loss). `crop` = (h, w), multiples of 4;
    `None` takes whole frames (then every pair comes from the first store's size).
    Stores are drawn in proportion to their number of pairs. A fraction `holes_fraction` of
    the pairs gets the matcher's map with holes (stores that have one); `mask_target` picks
    the target for M ("lrc" or "gt", see `stereo_weight_target`), returned as `lrc`.
    `depth_alignment` is the model's §2 step 3b, applied per frame and stereo variant.
    """
    if crop is None:
        stores = [s for s in stores if (s.h, s.w) == (stores[0].h, stores[0].w)]
        crop = (stores[0].h, stores[0].w)
    ch, cw = crop
    weights = np.array([len(s.pairs) for s in stores], np.float64)
    which = rng.choice(len(stores), size=pairs, p=weights / weights.sum())
    rows = {k: [] for k in ("x", "pos", "d", "s", "mu_s", "gt", "gt_valid", "lrc")}
    fl, fr, off, has = [], [], [], []
    picks = []
    for si in which:
        st = stores[si]
        p = st.pairs[rng.integers(len(st.pairs))]
        y0 = int(rng.integers(0, st.h - ch + 1))
        x0 = int(rng.integers(0, st.w - cw + 1))
        holes = st.coarse_holes is not None and rng.random() < holes_fraction
        network = (rng.random() < network_fraction and st.dense_label(int(p[0]))
                   and st.dense_label(int(p[1])))
        picks.append((st, p, y0, x0, holes, network))
    for half in (0, 1):
        for st, p, y0, x0, holes, network in picks:
            i = int(p[half])
            sl = (slice(y0, y0 + ch), slice(x0, x0 + cw))
            if network:
                coarse_full, s_full, mu = st.network_coarse(i, holes)
            else:
                coarse_full = (st.coarse_holes if holes else st.coarse)[i]
                s_full = (st.s_holes if holes else st.s)[i]
                mu = (st.mu_s_holes if holes else st.mu_s)[i]
            coarse = coarse_full[sl]
            rows["x"].append(st.x[i][(slice(None),) + sl])
            rows["pos"].append(st.position(n_pos)[(slice(None),) + sl])
            variant = ("network", holes) if network else ("holes" if holes else "filled")
            rows["d"].append(st.depth_for(i, variant, s_full, depth_alignment)[sl][None])
            rows["s"].append(s_full[sl][None])
            rows["mu_s"].append(np.float32(mu))
            rows["gt"].append(st.gt[i][sl][None])
            rows["gt_valid"].append(st.gt_valid[i][sl][None])
            rows["lrc"].append(stereo_weight_target(coarse, st.gt[i][sl], st.gt_valid[i][sl],
                                                    st.lrc[i][sl], mask_target)[None])
    for st, p, y0, x0, _, _ in picks:
        k0, k1, hf = (int(v) for v in p)
        # flow into frame k is stored at row k, on frame k−1's grid
        fl.append(st.flow_left[k1][y0:y0 + ch, x0:x0 + cw].transpose(2, 0, 1))
        fr.append(st.flow_right[k1].transpose(2, 0, 1))
        off.append((x0, y0))
        has.append(hf)
    t = {k: torch.from_numpy(np.ascontiguousarray(np.stack(v))) for k, v in rows.items()}
    t["gt_valid"] = t["gt_valid"].bool()
    t["lrc"] = t["lrc"].float()
    # full right flows of different store sizes cannot stack; all stores in one batch must
    # then share a size: pad to the largest
    hmax = max(a.shape[1] for a in fr)
    wmax = max(a.shape[2] for a in fr)
    fr = [np.pad(a, ((0, 0), (0, hmax - a.shape[1]), (0, wmax - a.shape[2])), mode="edge")
          for a in fr]
    t["flow_left"] = torch.from_numpy(np.ascontiguousarray(np.stack(fl)))
    t["flow_right"] = torch.from_numpy(np.ascontiguousarray(np.stack(fr)))
    t["offset"] = torch.tensor(off, dtype=torch.float32)
    t["has_flow"] = torch.tensor(has, dtype=torch.float32)
    return t
