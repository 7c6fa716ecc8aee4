"""The shipped weights and the committed evaluation subset (tests/data/synthetic_eval) agree:
re-running the PyTorch reference on the subset reproduces the EPE in its manifest. The Rust
engine is checked against the same numbers (to 0.01 px)."""

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest
from safetensors.numpy import load_file

from dgornet.export import load
from dgornet.preprocess import refine

ROOT = Path(__file__).resolve().parents[2]
SUBSET = ROOT / "tests" / "data" / "synthetic_eval"
WEIGHTS = ROOT / "weights" / "dgornet-synthetic.safetensors"

pytestmark = pytest.mark.skipif(not (SUBSET / "manifest.json").exists() or not WEIGHTS.exists(),
                                reason="trained weights or evaluation subset not present")


def test_weights_are_trained_and_documented():
    _, meta = load(WEIGHTS)
    assert meta["dgornet.placeholder"] == "false"
    for k in ("description", "training_data", "commit", "final_losses"):
        assert meta["dgornet." + k]


def test_subset_reproduces_manifest_epe():
    man = json.loads((SUBSET / "manifest.json").read_text())
    assert man["weights_sha256"] == hashlib.sha256(WEIGHTS.read_bytes()).hexdigest()
    model, _ = load(WEIGHTS)
    for fr in man["frames"]:
        t = load_file(str(SUBSET / fr["file"]))
        res = refine(model, t["rgb"], t["disparity"], t["depth"], man["depth_kind"])
        ref = res["refined_disparity"].astype(np.float32)
        assert np.abs(ref - t["refined_disparity"]).max() < 1e-3
        gt, occ = t["gt_disparity"].astype(np.float64), t["occlusion"]
        v = gt > 0
        err = np.abs(ref.astype(np.float64) - gt)
        for region, m in (("all", v), ("occluded", v & (occ == 1)), ("non_occluded", v & (occ == 0))):
            assert abs(err[m].mean() - fr["refined_epe"][region]) < 1e-4, (fr["file"], region)
