"""python/tools/fill_study.py: the weighted refit recovers a known scale and shift from the pixels
its weights select and ignores the pixels weighted 0; with unit weights it is MODEL.md §2 step
3b's fit; the choice rule follows its text; one tiny frame runs end to end."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from dgornet.preprocess import align_depth_to_stereo

ROOT = Path(__file__).resolve().parents[2]
SPEC = importlib.util.spec_from_file_location("fill_study", ROOT / "python" / "tools" / "fill_study.py")
fill_study = importlib.util.module_from_spec(SPEC)
SPEC.loader.exec_module(fill_study)

A, C = 1.7, -0.4


def _case(seed=0, n=(24, 32)):
    """d near 1; s = A·d + C on the selected pixels, garbage elsewhere."""
    rng = np.random.default_rng(seed)
    d = rng.uniform(0.5, 1.5, n)
    sel = rng.random(n) < 0.6
    s = np.where(sel, A * d + C, rng.uniform(0.2, 3.0, n))
    return s, d, sel


@pytest.mark.parametrize("passes", [1, 4])
def test_refit_recovers_scale_and_shift_from_selected_pixels(passes):
    s, d, sel = _case()
    a, c = fill_study.weighted_affine_fit(s, d, sel.astype(float), passes)
    assert a == pytest.approx(A, abs=1e-9) and c == pytest.approx(C, abs=1e-9)
    # unselected pixels are outliers: without the weights the fit is off
    a0, c0 = fill_study.weighted_affine_fit(s, d, np.ones_like(s), passes)
    assert abs(a0 - A) > 1e-2


@pytest.mark.parametrize("passes", [1, 4])
def test_pixels_weighted_zero_are_ignored(passes):
    s, d, sel = _case(1)
    rng = np.random.default_rng(5)
    w = np.where(sel, rng.uniform(0.2, 1.0, s.shape), 0.0)
    noisy = s + np.where(sel, rng.normal(0, 0.05, s.shape), 0.0)
    fit = fill_study.weighted_affine_fit(noisy, d, w, passes)
    other = np.where(sel, noisy, rng.uniform(0.2, 3.0, s.shape))   # change only weight-0 pixels
    assert fill_study.weighted_affine_fit(other, d, w, passes) == fit
    # the same fit as on the selected pixels alone
    assert fill_study.weighted_affine_fit(noisy[sel], d[sel], w[sel], passes) == pytest.approx(fit, abs=1e-12)


def test_unit_weights_are_the_shipped_fit_and_degenerate_cases_fall_back():
    rng = np.random.default_rng(2)
    d = rng.uniform(0.5, 1.5, (20, 20))
    s = np.where(rng.random(d.shape) < 0.2, rng.uniform(0.2, 3, d.shape), 0.9 * d + 0.1)
    s[:2] = 0.0                                            # holes: never used
    assert fill_study.weighted_affine_fit(s, d, np.ones_like(s)) == \
        pytest.approx(align_depth_to_stereo(s, d), abs=1e-12)
    few = np.zeros_like(s)
    few[0, :10] = 1.0
    assert fill_study.weighted_affine_fit(s, d, few) == (1.0, 0.0)     # < 16 pixels
    assert fill_study.weighted_affine_fit(s, np.ones_like(d), np.ones_like(s)) == (1.0, 0.0)
    fill, a, c = fill_study.refit_fill(s, np.where(d > 1.4, 0.0, d), np.ones_like(s), robust=False)
    assert np.all(fill[d > 1.4] == 0.0)                    # invalid depth stays invalid


def _rec(no_harm, failed, epe):
    return dict(floors={v: dict(no_harm_ratio=dict(ratio=no_harm[v]),
                                failed_vs_aligned_ls_ratio=dict(ratio=failed[v]))
                        for v in no_harm},
                results={v: dict(all=dict(epe=epe[v])) for v in no_harm})


def test_choice_rule():
    v = list(fill_study.VARIANTS)
    base = {k: 1.0 for k in v}
    recs = {"a": _rec(base, {**base, v[1]: 1.2}, {**base, v[1]: 0.5, v[2]: 0.8, v[3]: 0.7995}),
            "b": _rec({**base, v[4]: 1.03}, base, {**base, v[4]: 0.1})}
    ch = fill_study.choose(recs)
    # v[4] harms on "b", v[1] fails the failed floor on "a"; v[3] ties v[2] within 0.001 px
    assert v[4] not in ch["eligible"] and v[1] not in ch["meeting_failed_floor"]
    assert ch["choice"] == v[2]
    # nothing meets the failed floor: the eligible are kept and it says so
    worse = {k: 1.2 for k in v}
    ch = fill_study.choose({"a": _rec(base, worse, {**base, v[1]: 0.5})})
    assert ch["choice"] == v[1] and not ch["failed_floor_met_on_validation"]


def test_one_frame_end_to_end():
    from dgornet.export import load

    model, _ = load(ROOT / "weights" / "dgornet-synthetic.safetensors")
    rng = np.random.default_rng(3)
    h, w = 18, 22
    gt = rng.uniform(10, 20, (h, w))
    coarse = np.where(rng.random((h, w)) < 0.8, gt, 0.0)
    maps, fits = fill_study.frame_variants(model, rng.random((h, w, 3)), coarse, 100.0 / gt,
                                           (0.5339, 0.3666, 0.4537), (0.2006, 0.1978, 0.2128))
    assert set(maps) == set(fill_study.VARIANTS)
    for m in maps.values():
        assert m.shape == (h, w) and np.all(np.isfinite(m))
    # exact stereo and exact inverse depth: every refit is (close to) the identity
    for v, (a, c) in fits.items():
        assert a == pytest.approx(1.0, abs=1e-6) and c == pytest.approx(0.0, abs=1e-6), v


def test_dense_gate():
    c = np.ones((10, 10))
    assert fill_study.is_dense(c)
    c[0, :3] = 0.0                      # 97 % valid: below DENSE_FRACTION
    assert not fill_study.is_dense(c)
    c[0, :3] = 1.0
    c[0, 0] = np.nan                    # 99 % valid
    assert fill_study.is_dense(c)
    assert fill_study.ROUNDS["dense"][0] == (fill_study.SHIPPED, *fill_study.DENSE_ROUND)
    assert not set(fill_study.DENSE_ROUND) & set(fill_study.ROUNDS["refit"][0])


def test_dense_gated_variants_follow_the_gate():
    from dgornet.export import load

    model, _ = load(ROOT / "weights" / "dgornet-synthetic.safetensors")
    rng = np.random.default_rng(4)
    h, w = 18, 22
    gt = rng.uniform(10, 20, (h, w))
    mono = 100.0 / gt * (1 + 0.2 * rng.standard_normal((h, w)))
    args = (rng.random((h, w, 3)), (0.5339, 0.3666, 0.4537), (0.2006, 0.1978, 0.2128))
    holed = np.where(rng.random((h, w)) < 0.8, gt, 0.0)
    maps, fits = fill_study.frame_variants(model, args[0], holed, mono, *args[1:])
    for v in fill_study.DENSE_ROUND:    # holes: the shipped map, no refit
        assert np.array_equal(maps[v], maps[fill_study.SHIPPED]) and fits[v] == [1.0, 0.0]
    maps, fits = fill_study.frame_variants(model, args[0], gt, mono, *args[1:])
    assert np.array_equal(maps["dense-gated refit robust (W>0.5)"], maps["refit robust (W>0.5)"])
    assert fits["dense-gated refit robust (W)"] == fits["refit robust (W)"] != [1.0, 0.0]
