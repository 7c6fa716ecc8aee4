"""Study: does refitting the fill to the stereo the network trusts lower the refined EPE?

Issue 34, item 1, first option. After the OPM, the shipped pipeline (format version 2) fills the
pixels it distrusts with `d̂ = K·d + B`, `d` being 1/mono after MODEL.md §2 step 3b's robust
affine fit to the stereo input *without a mask* (the shipped DRM is the identity, K = 1, B = 0,
so `d̂` is that aligned depth). This script measures, in the PyTorch reference, what happens when
that fill is instead refitted, per frame, to the stereo weighted by the network's own trust
`W = M·[s > 0]` (MODEL.md §4.3), and the fusion becomes `ŝ = W·s + (1 − W)·(a·d̂ + c)`.

Variants (VARIANTS), all from the same network pass unless said otherwise:
- `shipped`: the format-version-2 pipeline as it ships (`dgornet.refine`);
- `refit LS (W)`: `a, c` by least squares weighted by W (one pass of the fit below);
- `refit LS (W>0.5)`: the same with the binary weights `[W > 0.5]`;
- `refit robust (W)`: §2 step 3b's fit (4 passes, Cauchy reweighting, same constants) with W
  as prior weights: fit 0 weighted by W, fits 1–3 by W × the Cauchy weight of the residual;
- `refit robust (W>0.5)`: the same with the prior weights `[W > 0.5]`;
- `alternate robust (W), 2 rounds`: refit the network's input `d` as in `refit robust (W)`,
  run the network again on that `d` (new M, new W), refit its `d̂` to s weighted by the new W;
  twice; the last pass's W and refit fill are fused (3 network passes a frame).
The fit works on the cropped `H×W` frame in the normalised units of §2 (s and d̂ near 1), over
the pixels with s > 0, d̂ > 0 and a prior weight > 0; it falls back to no refit (a = 1, c = 0,
the shipped fill) where §2 step 3b would (fewer than 16 pixels, flat depth, slope not positive).

Scored as `dgornet.baselines` scores (its region masks, per-frame sums, clustered bootstrap and
floor checks are reused): EPE in px over the labelled pixels, regions `all`, `consistent` (the
left-right-consistent stereo, the "no harm" pixels) and `failed` (all other labelled pixels),
95 % intervals from 2000 resamples of whole sequences; each variant's floors of issue 34 (below
`fuse robust`, no-harm ratio ≤ 1.02, failed pixels ≤ 1.05 × `aligned LS`) and its paired
difference to `shipped`.

Two stages, so that the choice never looks at a reported set:

    PYTHONPATH=python python python/tools/fill_study.py validate \
        --set /tmp/fs/val/synthetic --set /tmp/fs/val/samples --set /tmp/fs/val/layered \
        --json results/quality/fill_study.json
    PYTHONPATH=python python python/tools/fill_study.py report \
        --set /tmp/fs/eval/synthetic --set /tmp/fs/eval/samples --set /tmp/fs/eval/layered \
        --set /tmp/fs/eval/independent --json results/quality/fill_study.json

`validate` evaluates every variant on the validation sets, applies CHOICE_RULE (written here
before any number was seen) and records the choice; `report` evaluates only `shipped` and the
recorded choice on the reported sets, once (it refuses to overwrite a `reported` section).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT / "python") not in sys.path:
    sys.path.insert(0, str(ROOT / "python"))

from dgornet import baselines  # noqa: E402
from dgornet.evaluate import load_eval_data  # noqa: E402
from dgornet.export import load, parse_metadata  # noqa: E402
from dgornet.preprocess import (ALIGN_CAUCHY_WIDTH, ALIGN_PASSES,  # noqa: E402
                                align_depth_to_stereo, refine)

DEFAULT_WEIGHTS = ROOT / "weights" / "dgornet-synthetic.safetensors"
FORMAT = "dgornet-fill-study-1"
SHIPPED = "shipped"
VARIANTS = {
    SHIPPED: "format version 2 as shipped: fill d̂ = K·d + B (identity DRM: the §2-3b aligned depth)",
    "refit LS (W)": "fill a·d̂ + c, (a, c) by least squares weighted by W = M·[s > 0]",
    "refit LS (W>0.5)": "fill a·d̂ + c, (a, c) by least squares on the pixels with W > 0.5",
    "refit robust (W)": "fill a·d̂ + c, (a, c) by the §2-3b robust fit with prior weights W",
    "refit robust (W>0.5)": "fill a·d̂ + c, (a, c) by the §2-3b robust fit on the pixels with W > 0.5",
    "alternate robust (W), 2 rounds": "refit d as in 'refit robust (W)', rerun the network on it, "
                                      "refit its d̂ weighted by the new W; twice (3 network passes)",
    "dense-gated refit robust (W)": "'refit robust (W)' on a frame whose stereo input is dense "
                                    "(DENSE_FRACTION of its pixels valid), 'shipped' elsewhere",
    "dense-gated refit robust (W>0.5)": "'refit robust (W>0.5)' on a dense frame, 'shipped' elsewhere",
}
DENSE_FRACTION = 0.98
ALTERNATE_ROUNDS = 2
# Each round of the study: its candidates and its rule (the rule's text is recorded with the
# choice). Round "refit" came first; round "dense" was written after its validation numbers
# (every refit helped the dense `synthetic` validation set and harmed the consistent pixels of
# the holed `layered` one) and before any run of it.
DENSE_ROUND = ("dense-gated refit robust (W)", "dense-gated refit robust (W>0.5)")
REGIONS_SHOWN = ("all", "consistent", "failed")
CHOICE_RULE = (
    "Written before any validation number was seen. Candidates: every variant, 'shipped' "
    "included. (1) Eligible: no-harm ratio (EPE consistent / coarse EPE consistent) <= 1.02 on "
    "each of the three validation sets. (2) Among the eligible, keep those whose failed-pixel "
    "EPE is <= 1.05 x 'aligned LS' on each validation set; if none does, keep all eligible (and "
    "say the failed floor is not met on validation). (3) Choose the lowest mean, over the three "
    "validation sets (unweighted), of the pooled EPE over all labelled pixels; a variant within "
    "0.001 px of a simpler one (earlier in VARIANTS) loses to it. If the choice is 'shipped', "
    "format version 3 should not change the fill.")
DENSE_RULE = (
    "Round 'dense', written after round 'refit' (results/quality/fill_study.json) and before "
    "any run of this round: candidates 'shipped' and the two dense-gated refits (a refit only "
    "where at least DENSE_FRACTION = 0.98 of the frame's pixels have valid stereo: a stereo "
    "network's dense output, whose failures the unmasked §2-3b fit sees as data; with holes the "
    "surviving stereo is mostly trusted already). Steps (1)-(3) of round 'refit' unchanged.")
ROUNDS = {"refit": (tuple(v for v in VARIANTS if v not in DENSE_ROUND), CHOICE_RULE),
          "dense": ((SHIPPED, *DENSE_ROUND), DENSE_RULE)}
ELIGIBLE_NO_HARM = 1.02
FAILED_FLOOR = 1.05
TIE_PX = 1e-3


# --- the weighted fit -------------------------------------------------------------------------

def weighted_affine_fit(s: np.ndarray, d: np.ndarray, prior: np.ndarray, passes: int = ALIGN_PASSES,
                        width: float = ALIGN_CAUCHY_WIDTH) -> tuple[float, float]:
    """`(a, c)` of `s ≈ a·d + c` fitted with per-pixel prior weights, float64
    (`preprocess.align_depth_to_stereo` with its `prior`).

    MODEL.md §2 step 3b's fit with every pixel's weight multiplied by `prior` (≥ 0): over the
    pixels with s > 0, d > 0 and prior > 0, fit 0 is the least-squares fit weighted by `prior`,
    fits 1 … passes − 1 are weighted by `prior` × the Cauchy weight `1 / (1 + (r / (width·σ))²)`
    of the previous fit's residual, σ being its weighted residual RMS (at least
    ALIGN_SIGMA_FLOOR). Moments about 1, as in §2 step 3b. With `prior = 1` it is
    `preprocess.align_depth_to_stereo`; with `passes = 1` plain weighted least squares.
    (1, 0), no refit, when fewer than ALIGN_MIN_PIXELS pixels qualify, the weighted variance of
    d is at most ALIGN_MIN_VARIANCE, or the slope is not positive and finite.
    """
    return align_depth_to_stereo(s, d, passes, width, prior=prior)


def refit_fill(s, dhat, prior, robust: bool) -> tuple[np.ndarray, float, float]:
    """`(fill, a, c)`: `a·d̂ + c` where d̂ > 0 (d̂ elsewhere), fitted to s with `prior`."""
    a, c = weighted_affine_fit(s, dhat, prior, ALIGN_PASSES if robust else 1)
    dhat = np.asarray(dhat, np.float64)
    return np.where(dhat > 0, a * dhat + c, dhat), a, c


def fuse(s, weight, fill) -> np.ndarray:
    """MODEL.md §4.3: `W·s + (1 − W)·fill` (normalised units)."""
    return weight * s + (1.0 - weight) * fill


# --- the network ------------------------------------------------------------------------------

@torch.no_grad()
def network_pass(model, res: dict, d_canvas: np.ndarray) -> dict:
    """Stereo weight W and d̂ (canvas, float64) of the network run on `res`'s image, position
    map and s, with the depth input `d_canvas` in place of `res["d"]`."""
    dtype = next(model.parameters()).dtype

    def t(a):
        return torch.from_numpy(np.ascontiguousarray(a)).to(dtype=dtype)[None]

    out = model.forward_canvas(t(res["image_normalized"]), t(res["position_map"]),
                               t(d_canvas)[:, None], t(res["s"])[:, None])
    return {k: out[k][0, 0].double().numpy() for k in ("stereo_weight",
                                                       "refined_inverse_depth_normalized")}


def is_dense(coarse) -> bool:
    """Whether at least DENSE_FRACTION of the frame's stereo pixels are valid (finite, > 0)."""
    c = np.asarray(coarse, np.float64)
    return float(np.mean(np.isfinite(c) & (c > 0))) >= DENSE_FRACTION


def frame_variants(model, rgb, coarse, mono, mean, std, variants=tuple(VARIANTS)) -> tuple[dict, dict]:
    """({variant: refined disparity in px, H×W}, {variant: [a, c] of its last refit}) of one frame."""
    h, w = np.shape(coarse)
    dense = is_dense(coarse)
    res = refine(model, rgb, coarse, mono, "depth", mean, std)
    mu = float(res["mu_s"][0])
    s = res["s"][:h, :w]
    weight = res["stereo_weight"][:h, :w]
    dhat = res["refined_inverse_depth_normalized"][:h, :w]
    # the shipped fusion recomputed in float64 must be what the network returned
    again = mu * fuse(s, weight, dhat)
    assert np.allclose(again, res["refined_disparity"], rtol=1e-4, atol=1e-3 * mu), \
        "the §4.3 fusion recomputed here differs from the reference's"
    maps, fits = {}, {}
    for v in variants:
        if v == SHIPPED or (v.startswith("dense-gated") and not dense):
            maps[v], fits[v] = res["refined_disparity"], [1.0, 0.0]
        elif v.startswith(("refit", "dense-gated")):
            prior = (weight > 0.5).astype(np.float64) if "W>0.5" in v else weight
            fill, a, c = refit_fill(s, dhat, prior, robust="robust" in v)
            maps[v], fits[v] = mu * fuse(s, weight, fill), [a, c]
        elif v.startswith("alternate"):
            d_canvas, wt, dh = res["d"], weight, dhat
            for _ in range(ALTERNATE_ROUNDS):
                a, c = weighted_affine_fit(s, d_canvas[:h, :w], wt)
                d_canvas = np.where(d_canvas > 0, a * d_canvas + c, d_canvas)
                out = network_pass(model, res, d_canvas)
                wt = out["stereo_weight"][:h, :w]
                dh = out["refined_inverse_depth_normalized"][:h, :w]
            fill, a, c = refit_fill(s, dh, wt, robust=True)
            maps[v], fits[v] = mu * fuse(s, wt, fill), [a, c]
        else:
            raise ValueError(f"unknown variant {v!r}")
    return maps, fits


# --- one set ----------------------------------------------------------------------------------

def evaluate_set(store, model, mean, std, variants) -> tuple[dict, dict]:
    """({method: [per-frame {region: sums}]} for the baselines and the variants,
    {variant: [per-frame [a, c]]})."""
    per_frame = {m: [] for m in (*baselines.BASELINES, *variants)}
    fits = {v: [] for v in variants}
    for i in range(len(store)):
        masks = baselines.region_masks(store, i)
        gt = store.gt[i].astype(np.float64)
        maps = baselines.baseline_maps(store, i)
        vmaps, vfits = frame_variants(model, store.left[i] / 255.0, store.coarse[i],
                                      store.mono[i], mean, std, variants)
        maps.update(vmaps)
        for v in variants:
            fits[v].append(vfits[v])
        for m in per_frame:
            per_frame[m].append(baselines.frame_sums(maps[m], gt, masks))
    return per_frame, fits


def versus_shipped(per_frame: dict, boot, variant: str) -> dict:
    """Per region: EPE(variant) − EPE(shipped) with its clustered 95 % interval."""
    out = {}
    for r in REGIONS_SHOWN:
        pv, rv = boot.epe(baselines._sums(per_frame[variant], r))
        ps, rs = boot.epe(baselines._sums(per_frame[SHIPPED], r))
        out[r] = dict(diff=pv - ps, ci95=baselines._interval(rv - rs))
    return out


def run_set(path, model, mean, std, variants) -> dict:
    """The record of one set: EPE per method and region, each variant's floors, per-frame sums."""
    t0 = time.time()
    store = load_eval_data(path)
    per_frame, fits = evaluate_set(store, model, mean, std, variants)
    frame_clusters = baselines.clusters(store)
    boot = baselines.Bootstrap(frame_clusters, baselines.REPS)
    return dict(
        set=store.name, path=str(path), frames=len(store), sequences=boot.clusters,
        size=[store.h, store.w], source=store.meta.get("source"),
        data_sha256=baselines.data_digest(store), frozen=baselines.frozen_record(store),
        results=baselines.summarise(per_frame, boot),
        floors={v: baselines.compare(per_frame, boot, v) for v in variants},
        versus_shipped={v: versus_shipped(per_frame, boot, v) for v in variants if v != SHIPPED},
        refit_a_c=fits, frame_names=list(store.names), frame_clusters=frame_clusters,
        per_frame=per_frame, per_frame_columns=["pixels", "sum_abs_error_px", "pixels_over_3px"],
        seconds=round(time.time() - t0, 1))


# --- the choice -------------------------------------------------------------------------------

def choose(records: dict, rule: str = CHOICE_RULE) -> dict:
    """CHOICE_RULE (or a round's rule with the same steps) applied to {set: record} of the
    validation sets, over the variants every record has."""
    variants = [v for v in VARIANTS if all(v in r["floors"] for r in records.values())]
    no_harm = {v: [r["floors"][v]["no_harm_ratio"]["ratio"] for r in records.values()] for v in variants}
    failed = {v: [r["floors"][v]["failed_vs_aligned_ls_ratio"]["ratio"] for r in records.values()]
              for v in variants}
    mean_all = {v: float(np.mean([r["results"][v]["all"]["epe"] for r in records.values()]))
                for v in variants}
    eligible = [v for v in variants if max(no_harm[v]) <= ELIGIBLE_NO_HARM]
    meets_failed = [v for v in eligible if max(failed[v]) <= FAILED_FLOOR]
    pool = meets_failed or eligible
    choice = None
    for v in pool:                       # VARIANTS order: simpler first
        if choice is None or mean_all[v] < mean_all[choice] - TIE_PX:
            choice = v
    return dict(rule=rule, sets=list(records), mean_epe_all=mean_all, no_harm_ratios=no_harm,
                failed_vs_aligned_ls_ratios=failed, eligible=eligible,
                meeting_failed_floor=meets_failed, failed_floor_met_on_validation=bool(meets_failed),
                choice=choice)


# --- output -----------------------------------------------------------------------------------

def table(rec: dict, methods) -> str:
    """Markdown: EPE [95 % interval] per method and region, and each variant's floors."""
    lines = [f"### `{rec['set']}` ({rec['frames']} frames, {rec['sequences']} sequences)", "",
             "| method | all | consistent | failed | no-harm | failed / aligned LS | below fuse robust |",
             "|---|---|---|---|---|---|---|"]
    for m in methods:
        cells = [f"{rec['results'][m][r]['epe']:.3f} [{rec['results'][m][r]['ci95'][0]:.3f}, "
                 f"{rec['results'][m][r]['ci95'][1]:.3f}]" for r in REGIONS_SHOWN]
        f = rec["floors"].get(m)
        extra = ["", "", ""] if f is None else [
            f"{f['no_harm_ratio']['ratio']:.3f}", f"{f['failed_vs_aligned_ls_ratio']['ratio']:.3f}",
            "yes" if f["floors"]["below_fuse_robust"] else "no"]
        lines.append(f"| {m} | " + " | ".join(cells + extra) + " |")
    return "\n".join(lines)


def weights_record(path) -> dict:
    return dict(path=str(Path(path).resolve().relative_to(ROOT)) if Path(path).resolve()
                .is_relative_to(ROOT) else str(path), sha256=baselines.sha256_file(path))


def stage(sets, weights, variants, threads: int) -> tuple[dict, dict]:
    torch.set_num_threads(threads)
    model, meta = load(weights)
    info = parse_metadata(meta)
    records = {}
    for p in sets:
        rec = run_set(p, model, info["image_mean"], info["image_std"], variants)
        records[rec["set"]] = rec
        print(table(rec, [*variants, "aligned LS", "fuse robust", "coarse"]) +
              f"\n\n({rec['seconds']} s)\n", flush=True)
    return records, dict(weights_record(weights), metadata={k: v for k, v in meta.items()
                                                            if k.startswith("dgornet.")})


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("stage", choices=("validate", "report"))
    p.add_argument("--set", action="append", required=True, help="a set folder (repeatable)")
    p.add_argument("--weights", default=str(DEFAULT_WEIGHTS))
    p.add_argument("--json", required=True)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--round", choices=tuple(ROUNDS), default="refit",
                   help="which round's candidates and rule (default: refit, the first)")
    a = p.parse_args(argv)
    round_variants, rule = ROUNDS[a.round]
    out = Path(a.json)
    t0 = time.time()
    if a.stage == "validate":
        records, w = stage(a.set, a.weights, round_variants, a.threads)
        choice = choose(records, rule)
        doc = dict(format=FORMAT, study=__doc__.split("\n\n")[0], round=a.round, weights=w,
                   environment=baselines.environment(),
                   variants={v: VARIANTS[v] for v in round_variants}, dense_fraction=DENSE_FRACTION,
                   alternate_rounds=ALTERNATE_ROUNDS,
                   bootstrap=dict(reps=baselines.REPS, seed=baselines.BOOTSTRAP_SEED,
                                  unit="sequence (cluster)", interval="percentile 2.5-97.5"),
                   validation_sets=list(records), choice=choice, validation=records,
                   validation_seconds=round(time.time() - t0, 1))
        print(f"choice: {choice['choice']} (mean EPE all {choice['mean_epe_all']})")
    else:
        doc = json.loads(out.read_text())
        if "reported" in doc:
            raise SystemExit(f"{out} already has a 'reported' section: the reported sets are "
                             "evaluated once")
        sha = baselines.sha256_file(a.weights)
        if sha != doc["weights"]["sha256"]:
            raise SystemExit("weights differ from the validation stage's")
        variants = tuple(dict.fromkeys((SHIPPED, doc["choice"]["choice"])))
        records, _ = stage(a.set, a.weights, variants, a.threads)
        doc.update(reported_sets=list(records), reported_variants=list(variants),
                   reported_environment=baselines.environment(), reported=records,
                   reported_seconds=round(time.time() - t0, 1))
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(doc, indent=1) + "\n")


if __name__ == "__main__":
    main()
