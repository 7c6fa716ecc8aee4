"""The engine (the `dgor-gpu` CLI) on whole evaluation sets at each precision, beside the PyTorch
reference: per set and region (all, consistent, failed), the EPE of PyTorch float32, of the engine
at f32 and at f16, and f16's EPE relative to the engine's f32 (docs/MODEL.md §8.1: within 0.5 %).

    PYTHONPATH=python python3 python/tools/engine_eval.py --cli target/release/dgor-gpu \
        --data DIR/eval/synthetic --data DIR/eval/independent --json OUT.json

Each set's frames are written as PNG and .npy files into a temporary folder and refined by one
`dgor-gpu refine --left-dir … --precision P` per precision (one process: the pipelines compile
once), with the shipped weights unless `--weights` says otherwise. Regions as
`dgornet.baselines` defines them.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import OpenEXR
import torch
from PIL import Image

from dgornet.baselines import region_masks, sha256_file
from dgornet.evaluate import load_eval_data
from dgornet.export import load
from dgornet.preprocess import refine

REGIONS = ("all", "consistent", "failed")


def write_inputs(store, folder: Path) -> list[str]:
    """Each frame's left image, coarse disparity and monocular depth under one stem."""
    stems = []
    for sub in ("left", "disp", "depth", "out"):
        (folder / sub).mkdir(parents=True)
    for i in range(len(store)):
        stem = f"f{i:04d}"
        Image.fromarray(np.asarray(store.left[i], np.uint8)).save(folder / "left" / f"{stem}.png")
        np.save(folder / "disp" / f"{stem}.npy", np.asarray(store.coarse[i], np.float32))
        np.save(folder / "depth" / f"{stem}.npy", np.asarray(store.mono[i], np.float32))
        stems.append(stem)
    return stems


def read_exr(path: Path) -> np.ndarray:
    with OpenEXR.File(str(path)) as f:
        return np.array(f.channels()["Y"].pixels, np.float64)


def engine(cli: str, weights: str | None, folder: Path, precision: str, stems: list[str]) -> list:
    out = folder / "out"
    for old in out.iterdir():
        old.unlink()
    cmd = [cli, "refine", "--left-dir", str(folder / "left"), "--disp-dir", str(folder / "disp"),
           "--depth-dir", str(folder / "depth"), "--out-dir", str(out), "--precision", precision]
    if weights:
        cmd += ["--weights", weights]
    r = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)}: {r.stderr[-2000:]}")
    if "runs as f32" in r.stderr:
        raise SystemExit(f"--precision {precision} fell back: {r.stderr.strip()[-500:]}")
    return [read_exr(out / f"{s}.refined.exr") for s in stems]


def epe(maps: list, store) -> dict:
    sums = {r: [0.0, 0] for r in REGIONS}
    for i, pred in enumerate(maps):
        masks = region_masks(store, i)
        err = np.abs(pred - store.gt[i].astype(np.float64))
        for r in REGIONS:
            sums[r][0] += float(err[masks[r]].sum())
            sums[r][1] += int(masks[r].sum())
    return {r: s / max(n, 1) for r, (s, n) in sums.items()}


def evaluate_set(path: str, cli: str, weights: str) -> dict:
    store = load_eval_data(path)
    model, _ = load(weights)
    torch_maps = [refine(model, store.left[i] / 255.0, store.coarse[i], store.mono[i],
                         "depth")["refined_disparity"] for i in range(len(store))]
    row = {"set": store.name, "frames": len(store), "pytorch_f32": epe(torch_maps, store)}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        stems = write_inputs(store, folder)
        for p in ("f32", "f16"):
            row[f"engine_{p}"] = epe(engine(cli, weights, folder, p, stems), store)
    row["f16_vs_f32_relative"] = {r: (row["engine_f16"][r] - row["engine_f32"][r])
                                  / row["engine_f32"][r] for r in REGIONS}
    row["f16_within_half_percent"] = all(abs(v) <= 0.005 for v in row["f16_vs_f32_relative"].values())
    return row


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cli", required=True)
    ap.add_argument("--data", action="append", required=True, help="an evaluation set folder")
    ap.add_argument("--weights", default="weights/dgornet-synthetic.safetensors")
    ap.add_argument("--json")
    a = ap.parse_args()
    torch.set_num_threads(1)
    rows = [evaluate_set(d, a.cli, a.weights) for d in a.data]
    print("| set | frames | region | PyTorch f32 | engine f32 | engine f16 | f16 vs f32 |")
    print("|---|---|---|---|---|---|---|")
    for row in rows:
        for r in REGIONS:
            print(f"| `{row['set']}` | {row['frames']} | {r} | {row['pytorch_f32'][r]:.4f} | "
                  f"{row['engine_f32'][r]:.4f} | {row['engine_f16'][r]:.4f} | "
                  f"{100 * row['f16_vs_f32_relative'][r]:+.3f} % |")
    if a.json:
        Path(a.json).write_text(json.dumps({
            "tool": "python/tools/engine_eval.py", "weights": a.weights,
            "weights_sha256": sha256_file(a.weights), "sets": rows}, indent=1) + "\n")
    return 0 if all(r["f16_within_half_percent"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
