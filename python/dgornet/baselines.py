"""Every baseline of an evaluation set beside the network, per region, with 95 % intervals
from a bootstrap clustered by sequence; results keyed by the weights' sha256.

    PYTHONPATH=python python -m dgornet.baselines --data DIR/independent \
        --weights weights/dgornet-synthetic.safetensors --json results/quality/independent.json

Methods, per frame (EPE in px over pixels with ground truth):
- `coarse`: the stereo input, holes inpainted (`coarse_filled`);
- `aligned LS`: 1/mono fitted by least squares, a·(1/mono) + c, to the coarse map on the
  left-right-consistent pixels (`evaluate.align_depth`);
- `aligned robust`: 1/mono after MODEL.md §2 step 3b's robust fit to the stereo input as given
  (no mask), what the network's depth branch starts from;
- `aligned robust, consistent`: the same robust fit, on the consistent pixels only;
- `fuse LS`, `fuse robust`, `fuse robust, consistent`: the coarse map where consistent, the
  aligned depth of that name elsewhere (they need the left-right check; the network does not);
- `network:<sha256>`: `dgornet.refine` with the float32 model on the stereo input as given.
Regions: `all`, `consistent` (the left-right-consistent pixels, the "no harm" region) and
`failed` (all others), plus `occluded` and `non_occluded` for reference.

Intervals: the frames of a sequence share a scene, so the bootstrap resamples whole sequences
(`set.json`'s `frame_sequence`; for a synthdata split the `seq_XXXX.npz` file; otherwise each
frame is its own scene) and pools the pixels of the drawn frames. Paired differences and the
floors of the issue (network below `fuse robust`, no-harm ratio ≤ 1.02, failed pixels
≤ 1.05 × `aligned LS`) are bootstrapped the same way. The JSON keeps the per-frame sums
(pixels, Σ|e|, pixels over 3 px per method, frame and region) so tables can be regenerated.
"""

from __future__ import annotations

import argparse
import datetime
import hashlib
import json
import platform
import re
import subprocess
from pathlib import Path

import numpy as np
import torch

from .evaluate import align_depth, load_eval_data
from .export import load
from .preprocess import align_depth_to_stereo, inverse_depth, normalise_by_mean, refine

REGIONS = ("all", "consistent", "failed", "occluded", "non_occluded")
BASELINES = ("coarse", "aligned LS", "aligned robust", "aligned robust, consistent",
             "fuse LS", "fuse robust", "fuse robust, consistent")
REPS = 2000
BOOTSTRAP_SEED = 0


def sha256_file(path) -> str:
    """sha256 of a file's bytes (weights are named by it, not by their file name)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def robust_aligned(coarse: np.ndarray, mono: np.ndarray, mask: np.ndarray | None) -> np.ndarray:
    """1/mono after MODEL.md §2 step 3b's fit to the stereo input (on `mask` only if given),
    in px."""
    raw = np.nan_to_num(np.asarray(coarse, np.float64), nan=0.0)
    s, mu_s = normalise_by_mean(raw, "disparity")
    d, _ = normalise_by_mean(inverse_depth(mono, "depth"), "inverse depth")
    a, c = align_depth_to_stereo(s if mask is None else np.where(mask, s, 0.0), d)
    return mu_s * (a * d + c)


def baseline_maps(store, i: int) -> dict:
    """The baselines' disparity maps of frame i."""
    coarse, mono, lrc = store.coarse[i], store.mono[i], store.lrc[i]
    filled = store.coarse_filled[i].astype(np.float64)
    ls = align_depth(mono, filled, lrc)
    rob = robust_aligned(coarse, mono, None)
    rob_c = robust_aligned(coarse, mono, lrc)
    return {"coarse": filled, "aligned LS": ls, "aligned robust": rob,
            "aligned robust, consistent": rob_c, "fuse LS": np.where(lrc, filled, ls),
            "fuse robust": np.where(lrc, filled, rob),
            "fuse robust, consistent": np.where(lrc, filled, rob_c)}


def region_masks(store, i: int) -> dict:
    """Frame i's regions over the pixels with ground truth."""
    v, lrc, occ = store.gt_valid[i], store.lrc[i], store.occlusion[i]
    return {"all": v, "consistent": v & lrc, "failed": v & ~lrc, "occluded": v & occ,
            "non_occluded": v & ~occ}


def frame_sums(pred: np.ndarray, gt: np.ndarray, masks: dict) -> dict:
    """Per region [pixels, Σ|e|, pixels with |e| > 3 px]."""
    err = np.abs(np.asarray(pred, np.float64) - gt)
    return {r: [int(m.sum()), float(err[m].sum()), int((err[m] > 3).sum())] for r, m in masks.items()}


def clusters(store) -> list[int]:
    """The scene (sequence) of every frame, for the clustered bootstrap."""
    seq = store.meta.get("frame_sequence")
    if seq is not None:
        return [int(s) for s in seq]
    keys = [re.match(r"^(seq_\d+\.npz):\d+$", n) for n in store.names]
    if all(keys):
        files = [k.group(1) for k in keys]
        order = {f: j for j, f in enumerate(dict.fromkeys(files))}
        return [order[f] for f in files]
    return list(range(len(store)))


def evaluate_set(store, models: dict) -> dict:
    """{method: [per-frame {region: sums}]} for the baselines and `models` (name → model)."""
    per_frame = {m: [] for m in (*BASELINES, *models)}
    for i in range(len(store)):
        masks = region_masks(store, i)
        gt = store.gt[i].astype(np.float64)
        maps = baseline_maps(store, i)
        for name, model in models.items():
            maps[name] = refine(model, store.left[i] / 255.0, store.coarse[i], store.mono[i],
                                "depth")["refined_disparity"]
        for m in per_frame:
            per_frame[m].append(frame_sums(maps[m], gt, masks))
    return per_frame


def _sums(per_frame: list, region: str) -> np.ndarray:
    return np.array([f[region] for f in per_frame], np.float64)   # [frames, 3]


class Bootstrap:
    """Resamples of whole clusters; `weights[r, f]` counts how often frame f is drawn."""

    def __init__(self, frame_clusters: list[int], reps: int = REPS, seed: int = BOOTSTRAP_SEED):
        ids = np.unique(frame_clusters)
        index = {c: j for j, c in enumerate(ids)}
        member = np.zeros((len(ids), len(frame_clusters)))
        for f, c in enumerate(frame_clusters):
            member[index[c], f] = 1
        draws = np.random.default_rng(seed).integers(0, len(ids), (reps, len(ids)))
        counts = np.stack([np.bincount(d, minlength=len(ids)) for d in draws])
        self.weights = counts @ member
        self.clusters = len(ids)

    def epe(self, s: np.ndarray) -> tuple[float, np.ndarray]:
        """(pooled EPE, its bootstrap replicates) from per-frame sums."""
        point = s[:, 1].sum() / max(s[:, 0].sum(), 1)
        reps = (self.weights @ s[:, 1]) / np.maximum(self.weights @ s[:, 0], 1)
        return float(point), reps


def _interval(reps: np.ndarray) -> list[float]:
    return [float(np.percentile(reps, 2.5)), float(np.percentile(reps, 97.5))]


def summarise(per_frame: dict, boot: Bootstrap) -> dict:
    """Pooled EPE, Bad3 and 95 % interval per method and region."""
    out = {}
    for m, frames in per_frame.items():
        out[m] = {}
        for r in REGIONS:
            s = _sums(frames, r)
            point, reps = boot.epe(s)
            out[m][r] = dict(epe=point, ci95=_interval(reps), pixels=int(s[:, 0].sum()),
                             bad3=float(100 * s[:, 2].sum() / max(s[:, 0].sum(), 1)))
    return out


def compare(per_frame: dict, boot: Bootstrap, net: str) -> dict:
    """The network against the baselines, and the issue's floors, with clustered intervals."""
    def ep(m, r):
        return boot.epe(_sums(per_frame[m], r))

    out = {}
    for base in ("coarse", "fuse LS", "fuse robust", "fuse robust, consistent"):
        (pn, rn), (pb, rb) = ep(net, "all"), ep(base, "all")
        better = sum(f["all"][1] / max(f["all"][0], 1) < g["all"][1] / max(g["all"][0], 1)
                     for f, g in zip(per_frame[net], per_frame[base]))
        out[f"network - {base}, all"] = dict(diff=pn - pb, ci95=_interval(rn - rb),
                                             frames_better=int(better),
                                             frames=len(per_frame[net]))
    (pn, rn), (pc, rc) = ep(net, "consistent"), ep("coarse", "consistent")
    no_harm = dict(ratio=pn / pc, ci95=_interval(rn / rc), floor=1.02)
    (pf, rf), (pa, ra) = ep(net, "failed"), ep("aligned LS", "failed")
    fill = dict(ratio=pf / pa, ci95=_interval(rf / ra), floor=1.05)
    (pr, rr) = ep("fuse robust", "all")
    below = dict(network=ep(net, "all")[0], fuse_robust=pr)
    floors = dict(below_fuse_robust=bool(below["network"] < below["fuse_robust"]),
                  no_harm=bool(no_harm["ratio"] <= 1.02), failed_fill=bool(fill["ratio"] <= 1.05))
    return dict(differences=out, no_harm_ratio=no_harm,
                failed_vs_aligned_ls_ratio=fill, floors=floors,
                floors_met=bool(all(floors.values())))


def environment() -> dict:
    """Git commit, CPU, date and library versions of the run."""
    def git(*args):
        try:
            return subprocess.run(["git", *args], capture_output=True, text=True,
                                  check=True).stdout.strip()
        except (OSError, subprocess.CalledProcessError):
            return None
    cpu = None
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next((ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name")), None)
    except OSError:
        pass
    status = git("status", "--porcelain")
    return dict(git_commit=git("rev-parse", "HEAD"), git_dirty=bool(status),
                cpu=cpu or platform.processor(), date=datetime.datetime.now(datetime.timezone.utc)
                .isoformat(timespec="seconds"), torch=torch.__version__, numpy=np.__version__,
                threads=torch.get_num_threads())


def data_digest(store) -> str:
    """sha256 over the set's arrays (dtype, shape and bytes of each)."""
    h = hashlib.sha256()
    for k in ("left", "coarse", "coarse_filled", "mono", "gt", "gt_valid", "occlusion", "lrc", "fb"):
        a = np.ascontiguousarray(getattr(store, k))
        h.update(f"{k}{a.dtype.str}{a.shape}".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def frozen_record(store) -> dict | None:
    """For the `independent` set: whether the evaluated arrays are the frozen ones
    (python/dgornet/independent_manifest.json)."""
    if store.name != "independent":
        return None
    from .independent import ARRAYS, MANIFEST, array_digest

    rec = json.loads(MANIFEST.read_text())
    same = all(array_digest(getattr(store, k)) == rec["arrays"][k] for k in ARRAYS)
    return dict(manifest="python/dgornet/independent_manifest.json",
                manifest_sha256=sha256_file(MANIFEST), arrays_match_manifest=bool(same))


def table(results: dict, methods: list[str]) -> str:
    """Markdown: EPE [95 % interval] per method and region."""
    lines = ["| method | all | consistent | failed |", "|---|---|---|---|"]
    for m in methods:
        cells = [f"{results[m][r]['epe']:.3f} [{results[m][r]['ci95'][0]:.3f}, "
                 f"{results[m][r]['ci95'][1]:.3f}]" for r in ("all", "consistent", "failed")]
        lines.append(f"| {m} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def run(data, weights: list[str], reps: int = REPS) -> dict:
    """The whole record of one set: baselines, networks, comparisons, per-frame sums."""
    store = load_eval_data(data)
    nets, models = [], {}
    for w in weights:
        model, meta = load(w)
        sha = sha256_file(w)
        name = f"network:{sha}"
        models[name] = model
        nets.append(dict(key=name, sha256=sha, path=str(w),
                         metadata={k: v for k, v in meta.items() if k.startswith("dgornet.")}))
    per_frame = evaluate_set(store, models)
    frame_clusters = clusters(store)
    boot = Bootstrap(frame_clusters, reps)
    results = summarise(per_frame, boot)
    return dict(
        format="dgornet-baselines-1", set=store.name, frames=len(store),
        sequences=boot.clusters, size=[store.h, store.w], source=store.meta.get("source"),
        data_sha256=data_digest(store), frozen=frozen_record(store), weights=nets, environment=environment(),
        bootstrap=dict(reps=reps, seed=BOOTSTRAP_SEED, unit="sequence (cluster)",
                       interval="percentile 2.5-97.5"),
        methods=list(per_frame), regions=list(REGIONS), results=results,
        comparisons={n["key"]: compare(per_frame, boot, n["key"]) for n in nets},
        frame_names=list(store.names), frame_clusters=frame_clusters,
        per_frame=per_frame, per_frame_columns=["pixels", "sum_abs_error_px", "pixels_over_3px"])


def main(argv=None) -> None:
    p = argparse.ArgumentParser(prog="python -m dgornet.baselines", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", required=True, help="an evaluation set (dgornet.evalsets or "
                   "dgornet.independent folder) or a synthdata folder")
    p.add_argument("--weights", action="append", default=[], help="a checkpoint (repeatable)")
    p.add_argument("--json", default=None)
    p.add_argument("--reps", type=int, default=REPS)
    p.add_argument("--threads", type=int, default=1)
    a = p.parse_args(argv)
    torch.set_num_threads(a.threads)
    rec = run(a.data, a.weights or ["weights/dgornet-synthetic.safetensors"], a.reps)
    print(f"### `{rec['set']}`: {rec['frames']} frames, {rec['sequences']} sequences "
          f"(EPE px [95 % interval, bootstrap over sequences])\n")
    print(table(rec["results"], rec["methods"]))
    for key, c in rec["comparisons"].items():
        print(f"\n{key[:20]}…: floors {c['floors']}; no-harm {c['no_harm_ratio']['ratio']:.3f} "
              f"{c['no_harm_ratio']['ci95']}; failed / aligned LS "
              f"{c['failed_vs_aligned_ls_ratio']['ratio']:.3f} {c['failed_vs_aligned_ls_ratio']['ci95']}")
        for k, d in c["differences"].items():
            print(f"  {k}: {d['diff']:+.3f} [{d['ci95'][0]:+.3f}, {d['ci95'][1]:+.3f}], "
                  f"{d['frames_better']}/{d['frames']} frames better")
    if a.json:
        Path(a.json).parent.mkdir(parents=True, exist_ok=True)
        Path(a.json).write_text(json.dumps(rec, indent=1) + "\n")


if __name__ == "__main__":
    main()
