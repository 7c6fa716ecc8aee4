"""The baselines module: the fuses keep the consistent stereo, the bootstrap resamples whole
sequences, and frames are grouped by the sequence they come from."""

import numpy as np

from dgornet import baselines
from dgornet.evalsets import EvalSet


def _store(n=4, h=8, w=12, meta=None):
    rng = np.random.default_rng(0)
    gt = rng.uniform(10, 20, (n, h, w)).astype(np.float32)
    lrc = rng.random((n, h, w)) < 0.7
    coarse = np.where(lrc, gt + rng.normal(0, 0.3, gt.shape), 0).astype(np.float32)
    arrays = dict(left=rng.integers(0, 255, (n, h, w, 3), dtype=np.uint8), coarse=coarse,
                  coarse_filled=np.where(lrc, coarse, 15).astype(np.float32),
                  mono=(100.0 / gt).astype(np.float32), gt=gt, gt_valid=np.ones_like(lrc),
                  occlusion=np.zeros_like(lrc), lrc=lrc, fb=np.full(n, 1500.0))
    return EvalSet(arrays, dict(name="toy", **(meta or {})))


def test_fuses_keep_the_consistent_stereo():
    st = _store()
    maps = baselines.baseline_maps(st, 0)
    lrc = st.lrc[0]
    for m in ("fuse LS", "fuse robust", "fuse robust, consistent"):
        assert np.array_equal(maps[m][lrc], st.coarse_filled[0][lrc].astype(np.float64))
    # mono is exact inverse disparity up to scale: both fits recover the disparity
    assert np.abs(maps["aligned LS"] - st.gt[0]).max() < 0.5
    assert np.abs(maps["aligned robust"] - st.gt[0]).max() < 0.5


def test_clusters_follow_sequences():
    assert baselines.clusters(_store(meta=dict(frame_sequence=[3, 3, 5, 5]))) == [3, 3, 5, 5]
    st = _store(meta=dict(frame_names=["seq_0001.npz:0", "seq_0001.npz:1", "seq_0004.npz:0",
                                       "seq_0004.npz:1"]))
    assert baselines.clusters(st) == [0, 0, 1, 1]
    assert baselines.clusters(_store()) == [0, 1, 2, 3]


def test_bootstrap_draws_whole_sequences():
    boot = baselines.Bootstrap([0, 0, 1, 1, 1, 2], reps=200)
    assert boot.clusters == 3
    w = boot.weights
    assert np.all(w[:, 0] == w[:, 1]) and np.all(w[:, 2] == w[:, 3]) and np.all(w[:, 3] == w[:, 4])
    assert np.all(w[:, [0, 2, 5]].sum(1) == 3)   # three sequences drawn per replicate
    sums = np.array([[10, 5.0, 0], [10, 5.0, 0], [10, 20.0, 0], [10, 20.0, 0], [10, 20.0, 0],
                     [10, 1.0, 0]])
    point, reps = boot.epe(sums)
    assert np.isclose(point, 71.0 / 60)
    assert reps.min() >= 0.1 - 1e-12 and reps.max() <= 2.0 + 1e-12
