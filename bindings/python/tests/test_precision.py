"""``precision="f16"``: what runs is reported (``precision``, ``precision_fallback``), and the
f16 result stays within its tolerance of f32 on the README's sample and of the PyTorch
reference on the golden fixtures (docs/MODEL.md §8; the engine's own checks are
tests/precision_f16.rs)."""

import numpy as np
import pytest
from safetensors import safe_open

import dgor_gpu

# f16's tolerances (tests/precision_f16.rs): max and mean |Δ| on refined disparity and refined
# inverse depth (px, disparity units), max |Δ| on occlusion (1 - W, in [0, 1]).
DISPARITY_MAX, DISPARITY_MEAN = 0.1, 0.01
OCCLUSION_MAX = 5e-3
MAPS = ["disparity", "occlusion", "inverse_depth"]


def errors(ours, theirs):
    """Max and mean |ours - theirs| where both are finite, and whether the bits are the same."""
    both = np.isfinite(ours) & np.isfinite(theirs)
    delta = np.abs(ours[both].astype(np.float64) - theirs[both])
    same_bits = np.array_equal(ours.view(np.uint32), theirs.view(np.uint32))
    return delta.max(), delta.mean(), same_bits


def check_within_tolerance(what, ours, theirs):
    for name in MAPS:
        a, b = getattr(ours, name), theirs[name]
        assert a.dtype == np.float32 and a.shape == b.shape, name
        assert np.array_equal(np.isfinite(a), np.isfinite(b)), f"{what} {name}: finite pixels"
        worst, mean, _ = errors(a, b)
        tol_max, tol_mean = (
            (OCCLUSION_MAX, OCCLUSION_MAX / 10) if name == "occlusion"
            else (DISPARITY_MAX, DISPARITY_MEAN)
        )
        assert worst <= tol_max and mean <= tol_mean, (
            f"{what} {name}: max |Δ| {worst:.2e} mean {mean:.2e} > {tol_max:.0e} / {tol_mean:.0e}"
        )


def test_the_default_runs_f32_and_says_so(refiner):
    assert refiner.precision == "f32"
    assert refiner.precision_fallback is None
    assert 'precision="f32"' in repr(refiner)


def test_f16_reports_what_runs(f16_refiner):
    if f16_refiner.precision == "f16":
        assert f16_refiner.precision_fallback is None
    else:
        # This adapter cannot run f16 (e.g. subgroups under 8 lanes): f32 runs, with a reason.
        assert f16_refiner.precision == "f32"
        why = f16_refiner.precision_fallback
        assert isinstance(why, str) and why and "\n" not in why, why
    assert f'precision="{f16_refiner.precision}"' in repr(f16_refiner)


def test_precision_and_its_fallback_are_read_only(f16_refiner):
    with pytest.raises(AttributeError):
        f16_refiner.precision = "f32"
    with pytest.raises(AttributeError):
        f16_refiner.precision_fallback = "because"


def test_f16_is_close_to_f32_on_the_sample(refiner, f16_refiner, sample):
    f32 = refiner.refine(*sample)
    f16 = f16_refiner.refine(*sample)
    theirs = {name: getattr(f32, name) for name in MAPS}
    check_within_tolerance("sample", f16, theirs)
    if f16_refiner.precision == "f16":
        assert not errors(f16.disparity, f32.disparity)[2], "the f16 run gave f32's bits"
    else:
        same_bits = [errors(getattr(f16, n), theirs[n])[2] for n in MAPS]
        assert all(same_bits), "a Refiner that fell back to f32 gives f32's bits"


def test_f16_is_close_to_the_pytorch_reference_on_the_golden_fixtures(fixture_f16_refiner, repo):
    cases = sorted((repo / "tests" / "fixtures").glob("case_*.safetensors"))
    assert len(cases) >= 5
    for path in cases:
        with safe_open(str(path), "np") as f:
            kind = f.metadata()["depth_kind"]
            t = {k: f.get_tensor(k) for k in f.keys()}
        out = fixture_f16_refiner.refine(
            t["rgb"], t["disparity"], t["depth"],
            depth_kind="inverse" if kind.startswith("inverse") else "depth",
        )
        golden = {
            "disparity": t["refined_disparity"],
            "occlusion": t["occlusion"],
            "inverse_depth": t["refined_inverse_depth"],
        }
        check_within_tolerance(path.name, out, golden)
