"""Preprocessing and postprocessing against docs/MODEL.md §2 and §5."""

import math

import numpy as np
import pytest
import torch

from dgornet import preprocess as pp
from dgornet.model import DGORNet


@pytest.mark.parametrize("n", [2, 4, 8])
def test_position_map_closed_form(n):
    hp, wp = 12, 20
    p = pp.position_map(hp, wp, n)
    assert p.shape == (2 * n, hp, wp)
    for i, j in [(0, 0), (5, 13), (11, 19), (3, 0)]:
        yh, xh = (i + 1) / hp * 2 * math.pi, (j + 1) / wp * 2 * math.pi
        for k in range(n // 2):
            t = 10000 ** (2 * k / n)
            assert p[2 * k, i, j] == pytest.approx(math.sin(yh / t), abs=1e-15)
            assert p[2 * k + 1, i, j] == pytest.approx(math.cos(yh / t), abs=1e-15)
            assert p[n + 2 * k, i, j] == pytest.approx(math.sin(xh / t), abs=1e-15)
            assert p[n + 2 * k + 1, i, j] == pytest.approx(math.cos(xh / t), abs=1e-15)


def test_position_map_n4_channels():
    p = pp.position_map(4, 8, 4)
    yh = 3 / 4 * 2 * math.pi  # row 2
    xh = 6 / 8 * 2 * math.pi  # column 5
    want = [math.sin(yh), math.cos(yh), math.sin(yh / 100), math.cos(yh / 100),
            math.sin(xh), math.cos(xh), math.sin(xh / 100), math.cos(xh / 100)]
    np.testing.assert_allclose(p[:, 2, 5], want, atol=1e-15)
    assert pp.position_map(4, 8, 0).shape == (0, 4, 8)


@pytest.mark.parametrize("h,w,hp,wp", [(1, 1, 4, 4), (4, 8, 4, 8), (13, 7, 16, 8), (37, 50, 40, 52)])
def test_canvas_size(h, w, hp, wp):
    assert pp.canvas_size(h, w) == (hp, wp)


def test_pad_replicate_bottom_right_only():
    h, w = 5, 3
    a = np.arange(2 * h * w, dtype=np.float64).reshape(2, h, w)
    p = pp.pad_replicate(a, 8, 4)
    assert p.shape == (2, 8, 4)
    for i in range(8):
        for j in range(4):
            assert (p[:, i, j] == a[:, min(i, h - 1), min(j, w - 1)]).all()
    np.testing.assert_array_equal(pp.crop(p, h, w), a)


def test_valid_mask_and_normalisation():
    a = np.array([[2.0, np.nan, np.inf], [-np.inf, 0.0, -3.0], [4.0, 6.0, 1e-30]])
    valid = pp.valid_mask(a)
    np.testing.assert_array_equal(valid, [[1, 0, 0], [0, 0, 0], [1, 1, 1]])
    s, mu = pp.normalise_by_mean(a, "x")
    assert mu == (2.0 + 4.0 + 6.0 + 1e-30) / 4
    assert (s[~valid] == 0).all()
    np.testing.assert_allclose(s[valid], a[valid] / mu)


def test_inverse_depth_kinds():
    depth = np.array([[2.0, 0.0], [np.nan, 4.0]])
    inv = pp.inverse_depth(depth, "depth")
    np.testing.assert_array_equal(inv[[0, 1], [0, 1]], [0.5, 0.25])
    assert np.isnan(inv[0, 1]) and np.isnan(inv[1, 0])
    np.testing.assert_array_equal(pp.inverse_depth(depth, "inverse")[[0, 1], [0, 1]], [2, 4])
    with pytest.raises(ValueError):
        pp.inverse_depth(depth, "disparity")


def test_preprocess_pads_zeroed_invalid_pixels():
    rgb = np.full((3, 2, 3), 0.5)
    disp = np.array([[10.0, 20.0], [30.0, np.nan], [0.0, 40.0]])
    depth = np.ones((3, 2))
    pre = pp.preprocess(rgb, disp, depth)
    assert pre["s"].shape == (4, 4)
    assert pre["mu_s"][0] == 25.0
    # Row 2 (last) is replicated into row 3, column 1 (last) into columns 2, 3.
    np.testing.assert_array_equal(pre["s"][3], [0.0, 1.6, 1.6, 1.6])
    np.testing.assert_array_equal(pre["s"][1], [1.2, 0.0, 0.0, 0.0])
    np.testing.assert_array_equal(pre["d"], np.ones((4, 4)))
    want = (0.5 - np.array(pp.DEFAULT_IMAGE_MEAN)) / np.array(pp.DEFAULT_IMAGE_STD)
    np.testing.assert_allclose(pre["image_normalized"][:, 3, 3], want)


@pytest.fixture(scope="module")
def model():
    torch.manual_seed(0)
    return DGORNet().double().eval()


def test_refine_crops_outputs(model):
    rng = np.random.default_rng(0)
    h, w = 6, 9
    rgb = rng.uniform(size=(h, w, 3))
    disp = rng.uniform(5, 60, size=(h, w))
    depth = rng.uniform(40, 150, size=(h, w))
    res = pp.refine(model, rgb, disp, depth)
    assert res["mask"].shape == (8, 12)
    assert res["drm_pre"].shape == (12, 4, 6)
    mu_s = res["mu_s"][0]
    np.testing.assert_allclose(res["refined_disparity"],
                               mu_s * res["refined_disparity_normalized"][:h, :w])
    np.testing.assert_allclose(res["refined_inverse_depth"],
                               mu_s * res["refined_inverse_depth_normalized"][:h, :w])
    np.testing.assert_allclose(res["occlusion"], 1 - res["mask"][:h, :w])  # every s valid
    disp[2, 3] = np.nan                                   # a hole: never trusted (§4.3)
    res = pp.refine(model, rgb, disp, depth)
    assert res["occlusion"][2, 3] == 1.0 and res["mask"][2, 3] < 1.0
    assert res["refined_disparity"][2, 3] == pytest.approx(res["refined_inverse_depth"][2, 3])
    assert res["mu_d"][0] == pytest.approx(np.mean(1 / depth))


@pytest.mark.parametrize("which", ["disparity", "depth"])
def test_refine_without_valid_pixel_raises(model, which):
    h, w = 3, 5
    inputs = {"disparity": np.full((h, w), 10.0), "depth": np.full((h, w), 50.0)}
    inputs[which] = np.array([np.nan, np.inf, -np.inf, 0.0, -1.0] * 3).reshape(h, w)
    with pytest.raises(ValueError, match="no valid pixel"):
        pp.refine(model, np.zeros((h, w, 3)), inputs["disparity"], inputs["depth"])


def test_robust_alignment_recovers_the_affine_map_despite_outliers():
    rng = np.random.default_rng(3)
    d = rng.uniform(0.5, 1.5, (64, 80))
    s = 1.7 * d - 0.6 + rng.normal(0, 0.005, d.shape)
    out = rng.random(d.shape) < 0.25
    s[out] = rng.uniform(0.2, 2.2, out.sum())
    s[:3] = 0.0     # holes do not count
    a, c = pp.align_depth_to_stereo(s, d)
    assert abs(a - 1.7) < 0.02 and abs(c + 0.6) < 0.02
    # the plain least-squares fit is pulled off by the outliers
    a1, c1 = pp.align_depth_to_stereo(s, d, passes=1)
    assert abs(a1 - 1.7) > 0.1


def test_alignment_falls_back_to_the_identity():
    d = np.linspace(0.5, 1.5, 100).reshape(10, 10)
    assert pp.align_depth_to_stereo(np.ones((3, 5)), np.ones((3, 5))) == (1.0, 0.0)
    assert pp.align_depth_to_stereo(d, np.ones_like(d)) == (1.0, 0.0)       # flat depth
    assert pp.align_depth_to_stereo(2.0 - d, d) == (1.0, 0.0)               # falling fit
    aligned, a, c = pp.align_depth(2 * d - 0.5, np.where(d > 1.4, 0.0, d), "robust-affine")
    assert abs(a - 2) < 1e-9 and abs(c + 0.5) < 1e-9
    assert np.all(aligned[d > 1.4] == 0)          # invalid depth stays 0
