"""The module layout against docs/MODEL.md §4, §6.1 and §7."""

import pytest
import torch

from dgornet.model import DGORNet, count_trainable_parameters

OPM_WIDTHS = [64, 128, 128, 64, 32, 16]


def expected_shapes(n=4):
    cin = 3 + 2 * n + 2
    shapes = {}

    def bn(prefix, c):
        for k in ("weight", "bias", "running_mean", "running_var"):
            shapes[f"{prefix}.bn.{k}"] = (c,)
        shapes[f"{prefix}.bn.num_batches_tracked"] = ()

    for b, (a, c) in enumerate(zip([cin] + OPM_WIDTHS[:-1], OPM_WIDTHS)):
        shapes[f"opm.blocks.{b}.conv.weight"] = (c, a, 3, 3)
        bn(f"opm.blocks.{b}", c)
    shapes["opm.head.weight"] = (1, 16, 3, 3)
    shapes["opm.head.bias"] = (1,)
    shapes["drm.conv1.conv.weight"] = (12, 6, 3, 3)
    for i in (2, 3, 4):
        shapes[f"drm.conv{i}.conv.weight"] = (12, 12, 3, 3)
    for i in (1, 2, 3, 4, 5):
        bn(f"drm.conv{i}", 12)
    shapes["drm.conv5.deconv.weight"] = (12, 12, 4, 4)
    shapes["drm.conv6.deconv.weight"] = (12, 6, 4, 4)
    bn("drm.conv6", 6)
    shapes["drm.head.weight"] = (2, 6, 3, 3)
    shapes["drm.head.bias"] = (2,)
    return shapes


def test_parameter_count():
    assert count_trainable_parameters(DGORNet()) == 334_683


def test_state_dict_keys_and_shapes():
    state = DGORNet().state_dict()
    assert {k: tuple(v.shape) for k, v in state.items()} == expected_shapes()
    counters = [k for k in state if k.endswith("num_batches_tracked")]
    assert len(counters) == 12
    assert all(state[k].dtype == torch.int64 for k in counters)
    buffers = sum(v.numel() for k, v in state.items() if "running_" in k)
    assert buffers == 996


@pytest.mark.parametrize("n", [0, 2, 8])
def test_position_channels_change_only_the_first_layer(n):
    assert {k: tuple(v.shape) for k, v in DGORNet(n).state_dict().items()} == expected_shapes(n)


@pytest.mark.parametrize("n", [-2, 3])
def test_odd_or_negative_position_channels_rejected(n):
    with pytest.raises(ValueError):
        DGORNet(n)


def test_forward_canvas_shapes_and_fusion():
    torch.manual_seed(0)
    model = DGORNet().double().eval()
    b, hp, wp = 2, 8, 12
    x = torch.randn(b, 3, hp, wp, dtype=torch.float64)
    pos = torch.randn(b, 8, hp, wp, dtype=torch.float64)
    d = torch.rand(b, 1, hp, wp, dtype=torch.float64)
    s = torch.rand(b, 1, hp, wp, dtype=torch.float64)
    s[:, :, 0, :] = 0.0  # a row of holes: the fusion must take d̂ alone there (§4.3)
    with torch.no_grad():
        out = model.forward_canvas(x, pos, d, s)
    shapes = {k: tuple(v.shape) for k, v in out.items()}
    assert shapes == {
        "mask_logit": (b, 1, hp, wp), "mask": (b, 1, hp, wp), "stereo_weight": (b, 1, hp, wp),
        "drm_pre": (b, 12, hp // 2, wp // 2), "drm_low": (b, 12, hp // 4, wp // 4),
        "drm_post": (b, 12, hp // 2, wp // 2), "drm_up": (b, 6, hp, wp),
        "scale": (b, 1, hp, wp), "shift": (b, 1, hp, wp),
        "refined_inverse_depth_normalized": (b, 1, hp, wp),
        "refined_disparity_normalized": (b, 1, hp, wp),
    }
    m, k, bb = out["mask"], out["scale"], out["shift"]
    w = torch.where(s > 0, m, torch.zeros_like(m))
    torch.testing.assert_close(out["stereo_weight"], w)
    assert (out["stereo_weight"][:, :, 0, :] == 0).all() and (m[:, :, 0, :] > 0).all()
    torch.testing.assert_close(out["refined_inverse_depth_normalized"], k * d + bb)
    torch.testing.assert_close(out["refined_disparity_normalized"],
                               w * s + (1 - w) * (k * d + bb))
    torch.testing.assert_close(out["refined_disparity_normalized"][:, :, 0, :],
                               (k * d + bb)[:, :, 0, :])


def test_forward_canvas_rejects_unpadded():
    model = DGORNet().eval()
    z = torch.zeros(1, 1, 6, 8)
    with pytest.raises(ValueError):
        model.forward_canvas(torch.zeros(1, 3, 6, 8), torch.zeros(1, 8, 6, 8), z, z)


def test_deconv_matches_explicit_formula():
    """§3 DBN: out[o,y,x] = Σ in[c,iy,ix]·Wt[c,o,ky,kx] with y = 2iy−1+ky, x = 2ix−1+kx."""
    torch.manual_seed(1)
    cin, cout, n = 3, 2, 3
    v = torch.randn(1, cin, n, n, dtype=torch.float64)
    wt = torch.randn(cin, cout, 4, 4, dtype=torch.float64)
    got = torch.nn.functional.conv_transpose2d(v, wt, None, 2, 1)[0]
    want = torch.zeros(cout, 2 * n, 2 * n, dtype=torch.float64)
    for iy in range(n):
        for ix in range(n):
            for ky in range(4):
                for kx in range(4):
                    y, x = 2 * iy - 1 + ky, 2 * ix - 1 + kx
                    if 0 <= y < 2 * n and 0 <= x < 2 * n:
                        want[:, y, x] += (v[0, :, iy, ix, None] * wt[:, :, ky, kx]).sum(0)
    torch.testing.assert_close(got, want, rtol=0, atol=1e-12)


def test_stride2_conv_reads_rows_2y_minus_1_to_2y_plus_1():
    torch.manual_seed(2)
    v = torch.randn(1, 1, 8, 8, dtype=torch.float64)
    w = torch.randn(1, 1, 3, 3, dtype=torch.float64)
    got = torch.nn.functional.conv2d(v, w, None, 2, 1)[0, 0]
    padded = torch.nn.functional.pad(v, (1, 1, 1, 1))[0, 0]  # padded[r] = v[r − 1]
    for y in range(4):
        for x in range(4):
            # Rows 2y−1 … 2y+1 of v are rows 2y … 2y+2 of padded.
            want = (padded[2 * y:2 * y + 3, 2 * x:2 * x + 3] * w[0, 0]).sum()
            assert abs(float(got[y, x] - want)) < 1e-12
