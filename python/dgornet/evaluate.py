"""Held-out evaluation: EPE, Bad3 and RMSE (mm) for the coarse input, the aligned monocular
depth, a classical fusion baseline and DGORNet's refined output; the ablation table; the figure;
and the small evaluation subset the Rust engine is checked against.

`--data` is an evaluation set of `dgornet.evalsets` (a folder with set.json) or a synthdata
folder (then its hole-filled coarse maps are the input).

    PYTHONPATH=python python -m dgornet.evaluate --data /tmp/dgor/test \
        --weights weights/dgornet-synthetic.safetensors \
        --ablation "w/o PE=/tmp/dgor/ablation_nope.safetensors" \
        --ablation "w/o OFDLoss=/tmp/dgor/ablation_noofd.safetensors" \
        --json results/quality/results.json --tables /tmp/dgor/tables.md \
        --figure docs/figures/refinement.png --eval-subset tests/data/synthetic_eval

Methods (all per full frame, pixels pooled over the whole test set):
- coarse: the stereo input, scored with its holes inpainted (`coarse_filled`);
- depth aligned: 1/mono after a global least-squares affine fit (a·(1/mono) + c) to the coarse
  disparity on the LRC-consistent pixels of that frame;
- classical: coarse where LRC-consistent, the aligned depth elsewhere;
- depth aligned, robust (no mask): 1/mono after MODEL.md §2 step 3b's robust fit to the stereo
  input as given (no consistency mask), for reference;
- refined: `dgornet.refine` with the float32 model (docs/MODEL.md pipeline, depth_kind "depth")
  on the stereo input exactly as given (holes stay invalid).
Metrics over pixels with valid ground truth: EPE = mean |d − d_gt| (px); Bad3 = % of pixels with
|d − d_gt| > 3 px; RMSE = sqrt(mean (Z − Z_gt)²) in mm with Z = f·b / max(d, 0.5 px).
Regions: all, occluded (GT occlusion: not visible in the right view, incl. out of frame),
non-occluded, LRC-consistent (the "no harm" pixels: stereo the user could already trust),
LRC-inconsistent (M_LRC = 0, where the stereo input is flagged unreliable or missing), and
the occluded pixels split into out of frame (round(x − d_gt) < 0: the left border band) and by
foreground (hidden behind a nearer surface, i.e. beside the instruments).
"""

from __future__ import annotations

import argparse
import hashlib
import json
from pathlib import Path

import numpy as np
import torch

from . import evalsets
from .export import load
from .preprocess import align_depth_to_stereo, inverse_depth, normalise_by_mean, refine

REGIONS = ("all", "occluded", "non_occluded", "lrc_consistent", "lrc_inconsistent",
           "occluded_out_of_frame", "occluded_by_foreground")
MIN_DISP = 0.5


def align_depth(mono: np.ndarray, coarse: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """a·(1/mono) + c fitted to `coarse` on `mask` by least squares (global, per frame)."""
    inv = 1.0 / np.asarray(mono, np.float64)
    m = mask & np.isfinite(inv)
    if m.sum() < 10:
        m = np.isfinite(inv)
    A = np.stack([inv[m], np.ones(m.sum())], 1)
    (a, c), *_ = np.linalg.lstsq(A, np.asarray(coarse, np.float64)[m], rcond=None)
    return a * inv + c


class Accumulator:
    """Pooled sums for EPE / Bad3 / RMSE per region."""

    def __init__(self, fb: float):
        self.fb = fb
        self.s = {r: np.zeros(4) for r in REGIONS}  # n, sum|e|, n_bad3, sum (dZ)^2

    def add(self, pred, gt, valid, occ, lrc, fb: float | None = None):
        """Pool one frame; `fb` (focal px × baseline mm) overrides the constructor's for it."""
        fb = self.fb if fb is None else fb
        pred = np.asarray(pred, np.float64)
        gt = np.asarray(gt, np.float64)
        err = np.abs(pred - gt)
        dz = fb / np.maximum(pred, MIN_DISP) - fb / np.maximum(gt, 1e-6)
        # occluded pixels split: the match leaves the right image (left border band), or a
        # nearer surface (an instrument) hides it
        out = np.round(np.arange(gt.shape[-1])[None, :] - gt) < 0
        masks = {"all": valid, "occluded": valid & occ, "non_occluded": valid & ~occ,
                 "lrc_consistent": valid & lrc, "lrc_inconsistent": valid & ~lrc, "occluded_out_of_frame": valid & occ & out,
                 "occluded_by_foreground": valid & occ & ~out}
        for r, m in masks.items():
            self.s[r] += [m.sum(), err[m].sum(), (err[m] > 3).sum(), (dz[m] ** 2).sum()]

    def result(self) -> dict:
        out = {}
        for r, (n, se, nb, sz) in self.s.items():
            n = max(n, 1)
            out[r] = dict(epe=se / n, bad3=100.0 * nb / n, rmse_mm=float(np.sqrt(sz / n)),
                          pixels=int(self.s[r][0]))
        return out


def predictions(store, i, models: dict) -> dict:
    rgb = store.left[i] / 255.0
    coarse, mono, lrc = store.coarse[i], store.mono[i], store.lrc[i]
    filled = store.coarse_filled[i].astype(np.float64)
    aligned = align_depth(mono, filled, lrc)
    # MODEL.md §2 step 3b alone: the depth fitted robustly to the stereo input as given,
    # without the consistency mask (what a depth-aligning model starts from)
    s, mu_s = normalise_by_mean(np.nan_to_num(np.asarray(coarse, np.float64), nan=0.0),
                                "disparity")
    d, _ = normalise_by_mean(inverse_depth(mono, "depth"), "inverse depth")
    a, c = align_depth_to_stereo(s, d)
    out = {"coarse": filled, "depth aligned": aligned,
           "classical": np.where(lrc, filled, aligned),
           "depth aligned, robust (no mask)": mu_s * (a * d + c)}
    for name, model in models.items():
        res = refine(model, rgb, coarse, mono, "depth")
        out[name] = res["refined_disparity"]
        out[name + ":occlusion"] = res["occlusion"]
    return out


def evaluate(store, models: dict):
    """(pooled results per method, predictions per frame, per-frame [n, sum|e|] per method
    and region, for the bootstrap)."""
    accs, keep, per_frame = {}, {}, {}
    for i in range(len(store)):
        pr = predictions(store, i, models)
        for k, v in pr.items():
            if k.endswith(":occlusion"):
                continue
            acc = accs.setdefault(k, Accumulator(float(store.fb[i])))
            before = {r: acc.s[r][:2].copy() for r in REGIONS}
            acc.add(v, store.gt[i], store.gt_valid[i], store.occlusion[i], store.lrc[i],
                    float(store.fb[i]))
            per_frame.setdefault(k, []).append(
                {r: (acc.s[r][:2] - before[r]).tolist() for r in REGIONS})
        keep[i] = pr
    return {k: a.result() for k, a in accs.items()}, keep, per_frame


def bootstrap_diff(per_frame: dict, a: str, b: str, region: str = "all", reps: int = 2000,
                   seed: int = 0) -> tuple[float, float, float]:
    """Pooled EPE(b) − EPE(a) and its 95 % paired bootstrap interval over test frames (this
    covers the choice of test frames, not training-seed variation)."""
    rng = np.random.default_rng(seed)
    na = np.array([f[region] for f in per_frame[a]])
    nb = np.array([f[region] for f in per_frame[b]])
    def diff(idx):
        return nb[idx, 1].sum() / max(nb[idx, 0].sum(), 1) - na[idx, 1].sum() / max(na[idx, 0].sum(), 1)
    n = len(na)
    samples = [diff(rng.integers(0, n, n)) for _ in range(reps)]
    return diff(np.arange(n)), float(np.percentile(samples, 2.5)), float(np.percentile(samples, 97.5))


def table(results: dict, methods: list[str], metric_cols=("epe", "bad3", "rmse_mm")) -> str:
    head = "| method | " + " | ".join(
        f"{m.upper() if m != 'rmse_mm' else 'RMSE (mm)'} {r}" for r in ("all", "occ", "non-occ")
        for m in metric_cols) + " |"
    lines = [head, "|" + "---|" * (1 + 3 * len(metric_cols))]
    for meth in methods:
        r = results[meth]
        cells = []
        for reg in ("all", "occluded", "non_occluded"):
            for m in metric_cols:
                cells.append(f"{r[reg][m]:.3f}" if m != "bad3" else f"{r[reg][m]:.2f}")
        lines.append(f"| {meth} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def compact_table(results: dict, methods: list[str]) -> str:
    lines = ["| method | EPE (px) | Bad3 (%) | RMSE (mm) | EPE occ. | EPE non-occ. | "
             "EPE LRC-consistent (no harm) | EPE LRC-inconsistent | EPE occ. out of frame | "
             "EPE occ. by foreground |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for meth in methods:
        r = results[meth]
        lines.append(f"| {meth} | {r['all']['epe']:.3f} | {r['all']['bad3']:.2f} | "
                     f"{r['all']['rmse_mm']:.3f} | {r['occluded']['epe']:.3f} | "
                     f"{r['non_occluded']['epe']:.3f} | {r['lrc_consistent']['epe']:.3f} | "
                     f"{r['lrc_inconsistent']['epe']:.3f} | "
                     f"{r['occluded_out_of_frame']['epe']:.3f} | "
                     f"{r['occluded_by_foreground']['epe']:.3f} |")
    return "\n".join(lines)


def figure(store, keep: dict, frames: list[int], model_name: str, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cols = ["left image", "coarse (SGBM, filled)", "refined (DGORNet)", "GT occlusion",
            "|coarse − GT| (px)", "|refined − GT| (px)"]
    fig, axes = plt.subplots(len(frames), len(cols), figsize=(3.0 * len(cols), 2.6 * len(frames)))
    axes = np.atleast_2d(axes)
    for r, i in enumerate(frames):
        gt = store.gt[i]
        pr = keep[i]
        vmax = float(np.percentile(gt[store.gt_valid[i]], 99.5)) * 1.05
        vmin = float(np.percentile(gt[store.gt_valid[i]], 0.5)) * 0.95
        panels = [(store.left[i], None), (pr["coarse"], "disp"), (pr[model_name], "disp"),
                  (store.occlusion[i].astype(float), "mask"),
                  (np.abs(pr["coarse"] - gt), "err"), (np.abs(pr[model_name] - gt), "err")]
        for c, (img, kind) in enumerate(panels):
            ax = axes[r, c]
            if kind is None:
                im = ax.imshow(img)
            elif kind == "disp":
                im = ax.imshow(img, cmap="magma", vmin=vmin, vmax=vmax)
            elif kind == "mask":
                im = ax.imshow(img, cmap="gray", vmin=0, vmax=1)
            else:
                im = ax.imshow(img, cmap="inferno", vmin=0, vmax=5)
            if kind in ("disp", "err"):
                fig.colorbar(im, ax=ax, fraction=0.035, pad=0.02)
            if kind == "err":
                ax.set_xlabel(f"EPE {np.mean(img[store.gt_valid[i]]):.2f} px", fontsize=8)
            ax.set_xticks([])
            ax.set_yticks([])
            if r == 0:
                ax.set_title(cols[c], fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=80)
    plt.close(fig)


def subset_epe(pred: np.ndarray, gt: np.ndarray, occlusion: np.ndarray) -> tuple[dict, dict]:
    """({region: EPE or None}, {region: (error sum, pixels)}) of one subset crop: all labelled
    pixels (gt > 0), and those GT-occluded or not."""
    err = np.abs(np.asarray(pred, np.float64) - gt)
    valid = gt > 0
    masks = {"all": valid, "occluded": valid & (occlusion == 1),
             "non_occluded": valid & (occlusion == 0)}
    epe = {r: float(err[m].mean()) if m.any() else None for r, m in masks.items()}
    return epe, {r: (float(err[m].sum()), int(m.sum())) for r, m in masks.items()}


def write_eval_subset(store, model, weights_path: Path, out_dir: Path, frames: list[int],
                      crop=(102, 147)) -> dict:
    """Crops of test frames + the PyTorch float32 EPE on them, for the Rust engine check."""
    from safetensors.numpy import save_file

    out_dir.mkdir(parents=True, exist_ok=True)
    ch, cw = crop
    manifest = dict(
        format="dgornet-synthetic-eval-1",
        weights="weights/dgornet-synthetic.safetensors",
        weights_sha256=hashlib.sha256(weights_path.read_bytes()).hexdigest(),
        depth_kind="depth",
        definition=("Each frame_N.safetensors is one input frame: rgb [H,W,3] F32 in [0,1], "
                    "disparity [H,W] F32 (coarse, px), depth [H,W] F32 (monocular depth, "
                    "depth_kind 'depth'), gt_disparity [H,W] F32 (px, 0 = no label), "
                    "occlusion [H,W] U8 (1 = GT-occluded), refined_disparity [H,W] F32 (the "
                    "PyTorch float32 output, for debugging). Run the whole frame through the "
                    "engine (MODEL.md §2-§5, μ over this crop). EPE = mean |refined − gt| over "
                    "pixels with gt_disparity > 0; 'occluded' restricts to occlusion == 1, "
                    "'non_occluded' to occlusion == 0; 'pooled' pools the pixels of all frames."),
        frames=[])
    sums = {r: [0.0, 0] for r in ("all", "occluded", "non_occluded")}
    for n, i in enumerate(frames):
        occ = store.occlusion[i]
        # crop with most occluded pixels away from the left border band (instrument edges)
        score = np.where(np.arange(store.w)[None, :] >= 48, occ, 0).astype(np.float64)
        cs = score.cumsum(0).cumsum(1)
        cs = np.pad(cs, ((1, 0), (1, 0)))
        tot = cs[ch:, cw:] - cs[:-ch, cw:] - cs[ch:, :-cw] + cs[:-ch, :-cw]
        y0, x0 = np.unravel_index(np.argmax(tot), tot.shape)
        sl = (slice(y0, y0 + ch), slice(x0, x0 + cw))
        rgb = (store.left[i][sl] / 255.0).astype(np.float32)
        disp = store.coarse[i][sl].astype(np.float32)
        depth = store.mono[i][sl].astype(np.float32)
        gt = np.where(store.gt_valid[i][sl], store.gt[i][sl], 0).astype(np.float32)
        occ_c = occ[sl].astype(np.uint8)
        res = refine(model, rgb, disp, depth, "depth")
        ref = res["refined_disparity"].astype(np.float32)
        epe, frame_sums = subset_epe(ref, gt, occ_c)
        cepe, _ = subset_epe(disp, gt, occ_c)
        for r, (s, count) in frame_sums.items():
            sums[r][0] += s
            sums[r][1] += count
        name = f"frame_{n}.safetensors"
        save_file({"rgb": np.ascontiguousarray(rgb), "disparity": disp, "depth": depth,
                   "gt_disparity": gt, "occlusion": occ_c, "refined_disparity": ref},
                  str(out_dir / name), metadata={"depth_kind": "depth",
                                                 "source": f"{store.names[i]} crop y{y0} x{x0}"})
        manifest["frames"].append(dict(file=name, source=store.names[i], crop=[int(y0), int(x0), ch, cw],
                                       pixels={r: count for r, (_, count) in frame_sums.items()},
                                       refined_epe=epe, coarse_epe=cepe))
    manifest["pooled"] = {"refined_epe": {r: s / max(n, 1) for r, (s, n) in sums.items()}}
    manifest["tolerance_px"] = 0.01
    (out_dir / "manifest.json").write_text(json.dumps(manifest, indent=1))
    return manifest


def load_eval_data(path):
    """An evalsets folder, or a synthdata folder as the `synthetic` set."""
    path = Path(path)
    if (path / "set.json").exists():
        return evalsets.load(path)
    return evalsets.EvalSet(*evalsets.synthetic_set(path))


def main(argv=None) -> None:
    p = argparse.ArgumentParser(prog="python -m dgornet.evaluate", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", required=True, help="held-out synthdata directory")
    p.add_argument("--weights", required=True)
    p.add_argument("--name", default="refined (DGORNet)")
    p.add_argument("--ablation", action="append", default=[], metavar="NAME=PATH")
    p.add_argument("--json", default=None)
    p.add_argument("--tables", default=None, help="write the markdown tables here")
    p.add_argument("--figure", default=None)
    p.add_argument("--figure-frames", type=int, nargs="+", default=[1, 22])
    p.add_argument("--eval-subset", default=None)
    p.add_argument("--eval-frames", type=int, nargs="+", default=[2, 13, 22])
    p.add_argument("--threads", type=int, default=1)
    a = p.parse_args(argv)
    torch.set_num_threads(a.threads)
    store = load_eval_data(a.data)
    model, wmeta = load(a.weights)
    models = {a.name: model}
    for spec in a.ablation:
        name, path = spec.split("=", 1)
        models[name] = load(path)[0]
    results, keep, per_frame = evaluate(store, models)
    main_methods = ["coarse", "depth aligned", "classical", "depth aligned, robust (no mask)",
                    a.name]
    abl = [a.name] + [s.split("=", 1)[0] for s in a.ablation]
    txt = [f"### Evaluation set `{store.name}` ({len(store)} frames, {store.w}×{store.h}; "
           f"{store.meta.get('source', '')})", "", table(results, main_methods), "",
           compact_table(results, main_methods), ""]
    boot = {}
    if a.ablation:
        txt += ["### Ablations (same budget)", "", compact_table(results, abl), ""]
        txt += ["| ablation | Δ EPE all vs full [95 % CI] | Δ EPE occ. vs full [95 % CI] |",
                "|---|---|---|"]
        for name in abl[1:]:
            d_all = bootstrap_diff(per_frame, a.name, name, "all")
            d_occ = bootstrap_diff(per_frame, a.name, name, "occluded")
            boot[name] = dict(all=d_all, occluded=d_occ)
            txt.append(f"| {name} | {d_all[0]:+.3f} [{d_all[1]:+.3f}, {d_all[2]:+.3f}] | "
                       f"{d_occ[0]:+.3f} [{d_occ[1]:+.3f}, {d_occ[2]:+.3f}] |")
        txt.append("")
    for base in ("coarse", "classical"):
        d = bootstrap_diff(per_frame, base, a.name, "all")
        boot[f"refined vs {base}"] = dict(all=d)
    co, cl, re = (results[m]["all"]["epe"] for m in ("coarse", "classical", a.name))
    coo, reo = results["coarse"]["occluded"]["epe"], results[a.name]["occluded"]["epe"]
    cc, rc = (results[m]["lrc_consistent"]["epe"] for m in ("coarse", a.name))
    targets = dict(
        overall_gain_vs_coarse_pct=100 * (1 - re / co),
        occluded_gain_vs_coarse_pct=100 * (1 - reo / coo),
        gain_vs_classical_pct=100 * (1 - re / cl),
        no_harm_ratio=rc / cc,
    )
    targets["done"] = bool(re < co and re < cl and targets["no_harm_ratio"] <= 1.02)
    txt += ["Refined vs coarse overall {overall_gain_vs_coarse_pct:+.1f} %, occluded "
            "{occluded_gain_vs_coarse_pct:+.1f} %, vs classical {gain_vs_classical_pct:+.1f} %; "
            "no harm (refined / coarse EPE on LRC-consistent pixels) {no_harm_ratio:.3f} "
            "(floor ≤ 1.02). Floors met: {done}.".format(**targets)]
    for k, v in boot.items():
        if k.startswith("refined vs"):
            d = v["all"]
            txt.append(f"EPE {k.replace('refined vs ', 'refined − ')}: {d[0]:+.3f} px "
                       f"[95 % paired bootstrap over test frames {d[1]:+.3f}, {d[2]:+.3f}]")
    text = "\n".join(txt)
    print(text)
    if a.tables:
        Path(a.tables).write_text(text + "\n")
    out = dict(results=results, targets=targets, test_frames=len(store), bootstrap=boot,
               per_frame=per_frame,
               weights={k: wmeta.get(k) for k in wmeta if k.startswith("dgornet.")})
    if a.figure:
        figure(store, keep, a.figure_frames, a.name, Path(a.figure))
    if a.eval_subset:
        out["eval_subset"] = write_eval_subset(store, model, Path(a.weights), Path(a.eval_subset),
                                               a.eval_frames)
        print(json.dumps(out["eval_subset"]["pooled"]))
    if a.json:
        Path(a.json).write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
