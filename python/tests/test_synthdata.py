"""The synthetic generator: determinism, geometry of the rendered pair, split separation."""

import numpy as np
import pytest

from dgornet import synthdata as sd


@pytest.fixture(scope="module")
def seq():
    # seed 6: no defocus or haze, so a wrong disparity shows in the warp error
    return sd.generate_sequence(6, 2, 64, 96, "train", 0.0)


def test_deterministic_by_seed(seq):
    again, info = sd.generate_sequence(6, 2, 64, 96, "train", 0.0)
    for k, v in seq[0].items():
        assert np.array_equal(v, again[k]), k
    other, _ = sd.generate_sequence(7, 2, 64, 96, "train", 0.0)
    assert not np.array_equal(seq[0]["left"], other["left"])


def test_arrays_and_ranges(seq):
    a, info = seq
    assert set(a) == set(sd.SEQ_KEYS)
    f, b = info["focal_px"], info["baseline_mm"]
    f_ref, _ = sd.camera(96)
    assert sd.FOCAL_SCALE[0] <= f / f_ref <= sd.FOCAL_SCALE[1]
    assert sd.BASELINE_RANGE_MM[0] <= b <= sd.BASELINE_RANGE_MM[1]
    g = a["gt_disparity"][a["gt_valid"]]
    assert g.min() >= f * b / 150.0 - 1e-3              # tissue no farther than 150 mm
    assert g.max() <= f * b / sd.NEAREST_MM              # nothing nearer than NEAREST_MM
    assert (a["coarse"] > 0).all() and (a["mono"] > 0).all()
    # the matcher's own output: holes are 0, kept pixels equal the filled map
    holes = a["coarse_holes"]
    assert (holes >= 0).all() and (holes == 0).any()
    kept = holes > 0
    assert np.array_equal(holes[kept], a["coarse"][kept])
    assert a["occlusion"][:, :, 0].all()                 # left border sees out of the right view
    assert np.abs(a["flow_left"][0]).max() == 0          # no flow into the first frame


def test_right_view_matches_left_through_gt_disparity(seq):
    """Warping the right image by the GT disparity reproduces the left image on non-occluded
    pixels (up to view-dependent specularity, noise and 8-bit rounding)."""
    a, _ = seq
    h, w = a["gt_disparity"].shape[1:]
    left = a["left"][0].astype(float)
    right = a["right"][0].astype(float)
    rows = np.arange(h)[:, None]
    vis = ~a["occlusion"][0]

    def warp_error(offset):
        x = np.arange(w)[None, :] - (a["gt_disparity"][0] + offset)
        x0 = np.clip(np.floor(x).astype(int), 0, w - 2)
        fx = (x - x0)[..., None]
        warped = right[rows, x0] * (1 - fx) + right[rows, x0 + 1] * fx
        return np.abs(warped - left).mean(-1)[vis].mean()

    exact = warp_error(0.0)
    assert exact < 4.0                                   # 8-bit levels
    assert exact < 0.6 * min(warp_error(-2.0), warp_error(2.0))
