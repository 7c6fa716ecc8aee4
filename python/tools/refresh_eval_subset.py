"""Recompute the engine's evaluation subset (tests/data/synthetic_eval) for new weights.

`python -m dgornet.evaluate --eval-subset DIR` cuts the subset's crops from the `synthetic`
test split and stores, with each crop, the PyTorch float32 output and EPE the Rust test
(tests/synthetic_eval.rs) must reproduce. When only the weights change (a new checkpoint, or the
same tensors with new metadata such as MODEL.md §4.4's fill alignment), this reruns
`dgornet.refine` on the crops' stored inputs, so the inputs stay byte for byte what they were,
and rewrites each frame's `refined_disparity`, the manifest's EPE and the weights' sha256:

    PYTHONPATH=python python python/tools/refresh_eval_subset.py tests/data/synthetic_eval \
        --weights weights/dgornet-synthetic.safetensors
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

import numpy as np
import torch
from safetensors import safe_open
from safetensors.numpy import load_file, save_file

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT / "python") not in sys.path:
    sys.path.insert(0, str(ROOT / "python"))

from dgornet.evaluate import subset_epe  # noqa: E402
from dgornet.export import load, sort_header_metadata  # noqa: E402
from dgornet.preprocess import refine  # noqa: E402

REGIONS = ("all", "occluded", "non_occluded")


def refresh(out_dir: Path, weights: Path) -> dict:
    """Rewrite the subset in `out_dir` for `weights`; returns the new manifest."""
    torch.set_num_threads(1)
    model, _ = load(weights)
    manifest = json.loads((out_dir / "manifest.json").read_text())
    sums = {r: [0.0, 0] for r in REGIONS}
    for entry in manifest["frames"]:
        path = out_dir / entry["file"]
        with safe_open(str(path), framework="numpy") as f:
            metadata = f.metadata()
        tensors = load_file(str(path))
        res = refine(model, tensors["rgb"], tensors["disparity"], tensors["depth"],
                     manifest["depth_kind"])
        tensors["refined_disparity"] = res["refined_disparity"].astype(np.float32)
        epe, frame_sums = subset_epe(tensors["refined_disparity"], tensors["gt_disparity"],
                                     tensors["occlusion"])
        for r, (s, n) in frame_sums.items():
            sums[r][0] += s
            sums[r][1] += n
        entry["refined_epe"] = epe
        save_file(tensors, str(path), metadata=metadata)
        sort_header_metadata(path)  # the same bytes on every run
    manifest["weights_sha256"] = hashlib.sha256(weights.read_bytes()).hexdigest()
    manifest["pooled"] = {"refined_epe": {r: s / max(n, 1) for r, (s, n) in sums.items()}}
    (out_dir / "manifest.json").write_text(json.dumps(manifest, indent=1))
    return manifest


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("subset", type=Path, help="the subset folder (its manifest.json and frames)")
    p.add_argument("--weights", type=Path, default=ROOT / "weights" / "dgornet-synthetic.safetensors")
    a = p.parse_args(argv)
    manifest = refresh(a.subset, a.weights)
    print(json.dumps(manifest["pooled"]))


if __name__ == "__main__":
    main()
