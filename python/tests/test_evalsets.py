"""The evaluation sets: the sample generator reproduces samples/, the out-of-family scenes are
geometrically consistent, and the evaluation's "no harm" region is what it says."""

from pathlib import Path

import cv2
import numpy as np

from dgornet import evalsets, samplegen
from dgornet.evaluate import Accumulator

ROOT = Path(__file__).resolve().parents[2]


def test_sample_generator_reproduces_the_shipped_sample():
    fr = samplegen.make_frame(samplegen.SAMPLE_SEED)
    shipped = cv2.imread(str(ROOT / "samples" / "left.png"))[..., ::-1]
    assert np.array_equal(fr["left"], shipped)
    moved = samplegen.make_frame(samplegen.SAMPLE_SEED, vary=True)
    assert not np.array_equal(moved["tool"], fr["tool"])


def test_layered_frame_geometry():
    fr = evalsets.layered_frame(np.random.default_rng(7), 64, 96)
    h, w = fr["gt"].shape
    assert (h, w) == (64, 96) and fr["left"].shape == (64, 96, 3)
    assert fr["occlusion"][:, 0].all()                    # the left border leaves the right view
    assert (fr["coarse"] >= 0).all() and (fr["coarse"] == 0).any()   # holes, as matched
    assert not (fr["lrc"] & (fr["coarse"] == 0)).any()     # a hole is never consistent
    assert (fr["coarse_filled"] > 0).all() and (fr["mono"] > 0).all()
    a = evalsets.layered_frame(np.random.default_rng(7), 64, 96)
    assert np.array_equal(a["left"], fr["left"])           # deterministic by seed


def test_set_round_trip(tmp_path):
    arrays, info = evalsets.samples_set([1, 2])
    evalsets.save(tmp_path / "s", arrays, info)
    s = evalsets.load(tmp_path / "s")
    assert len(s) == 2 and s.name == "samples"
    assert np.array_equal(s.lrc, np.isfinite(s.coarse) & (s.coarse > 0))


def test_no_harm_region_is_the_consistent_pixels():
    acc = Accumulator(fb=1500.0)
    gt = np.full((2, 3), 10.0)
    pred = gt + np.array([[1.0, 0, 0], [0, 0, 4.0]])
    lrc = np.array([[True, True, False], [False, True, True]])
    acc.add(pred, gt, np.ones((2, 3), bool), np.zeros((2, 3), bool), lrc)
    r = acc.result()
    assert np.isclose(r["lrc_consistent"]["epe"], 5.0 / 4)
    assert np.isclose(r["lrc_inconsistent"]["epe"], 0.0)
    assert r["lrc_consistent"]["pixels"] == 4
