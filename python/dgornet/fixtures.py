"""Golden test cases of docs/MODEL.md §8, written to tests/fixtures/.

Deterministic: fixed seeds, float64 throughout on one thread, weights and inputs rounded to
float32 *before* the reference outputs are computed, so anyone loading the stored float32
files can reproduce the stored outputs. Re-running rewrites the same bytes.

Usage, from the repository root: PYTHONPATH=python python -m dgornet.fixtures --out tests/fixtures
"""

from __future__ import annotations

import argparse
import hashlib
from pathlib import Path

import numpy as np
import torch
from safetensors.numpy import save_file

from . import synthetic
from .export import export
from .init_weights import seeded_model
from .preprocess import refine

WEIGHTS_SEED = 20240611
CASE_SEED = 7
# (name, H, W, depth_kind, with invalid pixels)
CASES = (
    ("1x1", 1, 1, "depth", False),
    ("13x7", 13, 7, "depth", True),
    ("24x32", 24, 32, "depth", True),
    ("37x50", 37, 50, "depth", True),
    ("9x16_inverse", 9, 16, "inverse", True),
)
# Cases for the tensors of weights.safetensors read as a version-2 checkpoint with
# `depth_alignment` = robust-affine (§2 step 3b; the tests rewrite the metadata rather than
# store a second 1.3 MB file), files `aligned_<name>.safetensors`; 3x5 has fewer than
# ALIGN_MIN_PIXELS pixels, so its fit is the identity.
ALIGNED_CASES = (
    ("16x24", 16, 24, "depth", True),
    ("9x13_inverse", 9, 13, "inverse", True),
    ("3x5", 3, 5, "depth", False),
)
ALIGNED_SEED = 8
# Cases for the same tensors read as a version-3 checkpoint that also aligns the fill
# (`fill_alignment` = trusted-dense, MODEL.md §4.4), files `filled_<name>.safetensors`: two
# dense inputs (the fit runs) and one with holes (fewer than 98 % valid: no refit).
FILLED_CASES = (
    ("16x20", 16, 20, "depth", False),
    ("10x8_inverse", 10, 8, "inverse", False),
    ("12x12_holes", 12, 12, "depth", True),
)
FILLED_SEED = 9
# Tensors of a case file (§8) in addition to the raw inputs.
OUTPUT_KEYS = (
    "mu_s", "mu_d", "image_normalized", "position_map", "s", "d", "mask_logit", "mask",
    "stereo_weight", "drm_pre", "drm_low", "drm_post", "drm_up", "scale", "shift",
    "refined_inverse_depth_normalized", "refined_disparity_normalized",
    "refined_disparity", "occlusion", "refined_inverse_depth",
)
WEIGHTS_DESCRIPTION = ("dgor-gpu test fixture: random untrained weights (seed "
                       f"{WEIGHTS_SEED}), BatchNorm calibrated on synthetic frames, then "
                       "perturbed. Not a trained model.")


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def case_stats(res: dict) -> dict[str, float]:
    m, k, b = res["mask"], res["scale"], res["shift"]
    return {
        "M_min": m.min(), "M_max": m.max(), "M_mean": m.mean(),
        "M_in_0.05_0.95": np.mean((m > 0.05) & (m < 0.95)),
        "K_min": k.min(), "K_max": k.max(), "K_mean": k.mean(), "K_std": k.std(),
        "B_min": b.min(), "B_max": b.max(), "B_mean": b.mean(), "B_std": b.std(),
    }


def write_cases(model, out: Path, cases, seed: int, file_prefix: str, stats_prefix: str,
                extra_keys: tuple[str, ...] = ()) -> dict[str, dict]:
    """Write `<file_prefix><name>.safetensors` for each case (inputs from numpy seed
    `[seed, case index]`, every §8 tensor and `extra_keys` as `model` computes them); return
    their statistics keyed `<stats_prefix><name>`."""
    stats = {}
    for index, (name, h, w, kind, with_invalid) in enumerate(cases):
        rng = np.random.default_rng([seed, index])
        inputs = synthetic.frame(rng, h, w, kind, with_invalid)
        res = refine(model, inputs["rgb"], inputs["disparity"], inputs["depth"], kind)
        tensors = dict(inputs)
        tensors.update({k: np.ascontiguousarray(res[k], dtype=np.float32)
                        for k in OUTPUT_KEYS + extra_keys})
        save_file(tensors, str(out / f"{file_prefix}{name}.safetensors"),
                  metadata={"depth_kind": kind})
        stats[f"{stats_prefix}{name}"] = case_stats(res)
    return stats


def generate(out: Path) -> dict[str, dict]:
    """Write weights, cases and README into `out`; return per-case statistics."""
    torch.set_num_threads(1)
    out.mkdir(parents=True, exist_ok=True)
    model = seeded_model(WEIGHTS_SEED, n=4, perturb=True)
    export(model, out / "weights.safetensors",
           {"placeholder": True, "description": WEIGHTS_DESCRIPTION, "training_data": "none"})
    stats = write_cases(model, out, CASES, CASE_SEED, "case_", "")
    model.depth_alignment = "robust-affine"
    stats |= write_cases(model, out, ALIGNED_CASES, ALIGNED_SEED, "aligned_", "aligned_",
                         ("depth_alignment",))
    model.fill_alignment = "trusted-dense"
    stats |= write_cases(model, out, FILLED_CASES, FILLED_SEED, "filled_", "filled_",
                         ("depth_alignment", "fill_alignment"))
    model.fill_alignment = "none"
    model.depth_alignment = "none"
    write_readme(out, stats)
    return stats


def write_readme(out: Path, stats: dict[str, dict]) -> None:
    files = (["weights.safetensors"] + [f"case_{c[0]}.safetensors" for c in CASES]
             + [f"aligned_{c[0]}.safetensors" for c in ALIGNED_CASES]
             + [f"filled_{c[0]}.safetensors" for c in FILLED_CASES])
    lines = [
        "# DGORNet golden fixtures",
        "",
        "Generated from the repository root by",
        "`PYTHONPATH=python python -m dgornet.fixtures --out tests/fixtures` with the versions",
        "pinned in `python/requirements.txt`; see `python/dgornet/fixtures.py`. Do not edit by",
        "hand: regenerating reproduces these files byte for byte (one torch thread, fixed",
        "seeds), and `python/tests/test_fixtures.py` checks that.",
        "",
        "- `weights.safetensors`: a checkpoint as in docs/MODEL.md §6, N = 4, labelled",
        "  `dgornet.placeholder = \"true\"`. He-normal random weights "
        f"(numpy seed {WEIGHTS_SEED}),",
        "  BatchNorm running statistics calibrated by train-mode passes over synthetic frames,",
        "  then gamma, beta, mean and var randomly perturbed (var kept positive) and",
        "  `num_batches_tracked` set to a nonzero count; the two heads are rescaled so M is",
        "  spread in (0, 1) and K ≈ 1 ± 0.25, B ≈ 0 ± 0.25 on synthetic frames.",
        "- `case_<name>.safetensors`: one frame each, tensors and metadata as in MODEL.md §8.",
        "- `aligned_<name>.safetensors`: cases for the tensors of `weights.safetensors` read as a",
        "  format-version-2 checkpoint with `dgornet.depth_alignment = \"robust-affine\"`",
        "  (MODEL.md §2 step 3b; the tests rewrite the metadata), numpy seed `[8, case index]`;",
        "  they also store the fit `depth_alignment` = `[a, c]` (`3x5` has too few pixels:",
        "  the identity).",
        "- `filled_<name>.safetensors`: the same tensors read as a format-version-3 checkpoint",
        "  that also sets `dgornet.fill_alignment = \"trusted-dense\"` (MODEL.md §4.4), numpy",
        f"  seed `[{FILLED_SEED}, case index]`; they store the fill fit `fill_alignment` = `[a, c]`",
        "  too (`12x12_holes` has holes, so its fill is not refitted: `[1, 0]`).",
        "  Inputs are smooth random images in [0, 1], disparity ≈ 5..60 px, depth ≈ 40..150",
        "  (inverse depth for `9x16_inverse`), with NaN, +Inf, −Inf, 0 and negative pixels",
        f"  in disparity and depth (except `1x1`); numpy seed `[{CASE_SEED}, case index]`.",
        "",
        "Weights and inputs are rounded to float32 first; every output is then computed in",
        "float64 from those exact values and stored as float32.",
        "",
        "| case | H×W | depth_kind | invalid pixels |",
        "|---|---|---|---|",
    ]
    lines += [f"| `{n}` | {h}×{w} | {k} | {'yes' if inv else 'no'} |" for n, h, w, k, inv in CASES]
    lines += [f"| `aligned_{n}` | {h}×{w} | {k} | {'yes' if inv else 'no'} |"
              for n, h, w, k, inv in ALIGNED_CASES]
    lines += [f"| `filled_{n}` | {h}×{w} | {k} | {'yes' if inv else 'no'} |"
              for n, h, w, k, inv in FILLED_CASES]
    lines += ["", "Statistics on the padded canvas:", "",
              "| case | M min | M max | M mean | M in (0.05, 0.95) | K min | K max | K mean "
              "| B min | B max | B mean |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, s in stats.items():
        lines.append(f"| `{name}` | " + " | ".join(
            f"{s[k]:.3f}" for k in ("M_min", "M_max", "M_mean", "M_in_0.05_0.95", "K_min",
                                    "K_max", "K_mean", "B_min", "B_max", "B_mean")) + " |")
    lines += ["", "| file | bytes | sha256 |", "|---|---|---|"]
    lines += [f"| `{f}` | {(out / f).stat().st_size} | `{sha256(out / f)}` |" for f in files]
    (out / "README.md").write_text("\n".join(lines) + "\n", encoding="utf-8")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(prog="python -m dgornet.fixtures", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=Path("tests/fixtures"))
    args = parser.parse_args(argv)
    stats = generate(args.out)
    for name, s in stats.items():
        print(f"{name:>14}: " + ", ".join(f"{k}={v:.3f}" for k, v in s.items()))
    total = 0
    for path in sorted(args.out.glob("*.safetensors")):
        total += path.stat().st_size
        print(f"{path.stat().st_size:>9}  {sha256(path)}  {path.name}")
    print(f"{total:>9}  total")


if __name__ == "__main__":
    main()
