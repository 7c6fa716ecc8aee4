"""BatchNorm folding (docs/MODEL.md §6.3) equals the unfolded module in float64."""

import numpy as np
import pytest
import torch

from dgornet.folding import fold_block, folded_forward_canvas
from dgornet.init_weights import calibration_batches, seeded_model


@pytest.fixture(scope="module")
def model():
    return seeded_model(3, perturb=True)


def test_fold_each_block(model):
    gen = torch.Generator().manual_seed(0)
    blocks = list(model.opm.blocks) + [getattr(model.drm, f"conv{i}") for i in range(1, 7)]
    for block in blocks:
        conv = getattr(block, "conv", None) or block.deconv
        v = torch.randn(1, conv.in_channels, 8, 8, generator=gen, dtype=torch.float64)
        w, b = fold_block(block)
        with torch.no_grad():
            ref = block.bn(conv(v))
            if hasattr(block, "conv"):
                got = torch.nn.functional.conv2d(v, w, b, conv.stride, 1)
            else:
                got = torch.nn.functional.conv_transpose2d(v, w, b, 2, 1)
        assert (got - ref).abs().max() < 1e-10


def test_folded_network_matches(model):
    (batch,) = calibration_batches(np.random.default_rng(1), 4, count=1, size=(20, 28))
    with torch.no_grad():
        ref = model.forward_canvas(*batch)
    got = folded_forward_canvas(model, *batch)
    assert ref.keys() == got.keys()
    for k in ref:
        assert (got[k] - ref[k]).abs().max() < 1e-10, k
