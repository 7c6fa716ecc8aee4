"""The committed golden fixtures (tests/fixtures) are current, reproducible and meaningful."""

import hashlib

import numpy as np
import pytest
import torch
from safetensors import safe_open
from safetensors.numpy import load_file

from dgornet import fixtures
from dgornet.export import load
from dgornet.preprocess import refine

CASE_NAMES = [c[0] for c in fixtures.CASES]


@pytest.fixture(scope="module")
def regenerated(tmp_path_factory):
    out = tmp_path_factory.mktemp("fixtures")
    fixtures.generate(out)
    return out


def test_regeneration_is_byte_identical(regenerated, fixtures_dir):
    names = sorted(p.name for p in regenerated.iterdir())
    assert names == sorted(p.name for p in fixtures_dir.iterdir())
    for name in names:
        new, old = (regenerated / name).read_bytes(), (fixtures_dir / name).read_bytes()
        assert hashlib.sha256(new).hexdigest() == hashlib.sha256(old).hexdigest(), name


def test_fixtures_are_small(fixtures_dir):
    assert sum(p.stat().st_size for p in fixtures_dir.iterdir()) < 2_100_000


@pytest.fixture(scope="module")
def model64(fixtures_dir):
    model, _ = load(fixtures_dir / "weights.safetensors")
    return model.double()


@pytest.mark.parametrize("name", CASE_NAMES)
def test_stored_outputs_follow_from_stored_inputs(fixtures_dir, model64, name):
    """What a loader of the float32 files computes in float64 matches the stored outputs."""
    path = fixtures_dir / f"case_{name}.safetensors"
    with safe_open(str(path), framework="np") as f:
        kind = f.metadata()["depth_kind"]
    case = load_file(str(path))
    assert all(v.dtype == np.float32 for v in case.values())
    assert set(case) == {"rgb", "disparity", "depth", *fixtures.OUTPUT_KEYS}
    res = refine(model64, case["rgb"], case["disparity"], case["depth"], kind)
    for key in fixtures.OUTPUT_KEYS:
        want = res[key].astype(np.float32)
        assert case[key].shape == want.shape, key
        np.testing.assert_array_equal(case[key], want, err_msg=key)


@pytest.mark.parametrize("name", CASE_NAMES)
def test_cases_are_not_degenerate(fixtures_dir, name):
    case = load_file(str(fixtures_dir / f"case_{name}.safetensors"))
    m, k, b = case["mask"], case["scale"], case["shift"]
    assert np.mean((m > 0.05) & (m < 0.95)) > 0.8
    assert 0.3 < k.mean() < 2.0 and k.std() < 1.0
    assert abs(b.mean()) < 0.5 and b.std() < 1.0
    if name != "1x1":
        for key in ("disparity", "depth"):
            a = case[key]
            assert np.isnan(a).any() and np.isposinf(a).any() and np.isneginf(a).any()
            assert (a == 0).any() and (np.isfinite(a) & (a < 0)).any()


def test_weights_have_nontrivial_batchnorm(model64):
    for bn in (m for m in model64.modules() if isinstance(m, torch.nn.BatchNorm2d)):
        assert int(bn.num_batches_tracked) > 0
        assert (bn.running_mean != 0).all() and (bn.running_var != 1).all()
        assert (bn.running_var > 0).all()
        assert (bn.weight != 1).all() and (bn.bias != 0).all()
