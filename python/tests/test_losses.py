"""The loss terms of dgornet.losses: OFDLoss (paper eqs. 3-5), Dice, WBCE and masked L1."""

import math

import torch

from dgornet.losses import dice_loss, masked_l1, ofd_loss, wbce_loss


def consistent_motion(h=24, w=32, tx=1.5, ty=-0.75, c=0.4):
    """Two frames of a slanted plane translating by (tx, ty) with disparity change c.

    d0(u, v) = 10 + 0.05 u + 0.02 v; frame k shows the same surface shifted, with every point's
    disparity increased by c: d1(u, v) = d0(u − tx, v − ty) + c. The left flow is (tx, ty); the
    right view of a point moves from u − d0 to u + tx − d0 − c, so the right flow is
    (tx − c, ty) everywhere. Then ΔF = (c, 0) equals Δ_xP exactly.
    """
    v, u = torch.meshgrid(torch.arange(h, dtype=torch.float64),
                          torch.arange(w, dtype=torch.float64), indexing="ij")
    d0 = 10 + 0.05 * u + 0.02 * v
    d1 = 10 + 0.05 * (u - tx) + 0.02 * (v - ty) + c
    fl = torch.stack([torch.full_like(u, tx), torch.full_like(u, ty)])[None]
    fr = torch.stack([torch.full_like(u, tx - c), torch.full_like(u, ty)])[None]
    return d0[None, None], d1[None, None], fl, fr


def test_ofd_zero_for_consistent_motion():
    d0, d1, fl, fr = consistent_motion()
    loss, t = ofd_loss(d0, d1, fl, fr, return_terms=True)
    assert t["valid"].float().mean() > 0.5
    assert float(loss) < 1e-9
    assert torch.allclose(t["weight"], torch.ones_like(t["weight"]))


def test_ofd_penalises_wrong_disparity_change():
    d0, d1, fl, fr = consistent_motion()
    loss = ofd_loss(d0, d1 + 0.7, fl, fr)
    assert math.isclose(float(loss), 0.7, rel_tol=1e-6)
    # a constant offset on both frames is invisible to OFDLoss (it only sees changes)
    assert float(ofd_loss(d0 + 3.0, d1 + 3.0, fl, fr)) < 1e-9


def test_ofd_weight_from_vertical_flow_difference():
    d0, d1, fl, fr = consistent_motion()
    fr2 = fr.clone()
    fr2[:, 1] += 0.5                       # Δ_y F = −0.5 → w = 0.75
    _, t = ofd_loss(d0, d1 + 1.0, fl, fr2, return_terms=True)
    assert torch.allclose(t["weight"], torch.full_like(t["weight"], 0.75))
    fr2[:, 1] += 1.5                       # |Δ_y F| = 2 → w clamps to 0
    assert float(ofd_loss(d0, d1 + 1.0, fl, fr2)) == 0.0


def test_ofd_gradient_reaches_both_frames_and_offset_reads_full_frame():
    d0, d1, fl, fr = consistent_motion(h=24, w=32)
    big = torch.nn.functional.pad(fr, (8, 8, 4, 4), mode="replicate")  # full frame around crop
    d0 = d0.clone().requires_grad_(True)
    d1 = (d1 + 0.3).requires_grad_(True)
    loss = ofd_loss(d0, d1, fl, big, offset=torch.tensor([[8.0, 4.0]], dtype=torch.float64))
    assert math.isclose(float(loss.detach()), 0.3, rel_tol=1e-6)
    loss.backward()
    assert d0.grad.abs().sum() > 0 and d1.grad.abs().sum() > 0


def test_dice_and_wbce_sanity():
    torch.manual_seed(0)
    lrc = (torch.rand(2, 1, 16, 16) > 0.3).float()
    perfect = torch.where(lrc > 0.5, 12.0, -12.0)
    wrong = -perfect
    assert float(dice_loss(torch.sigmoid(perfect), lrc)) < 1e-3
    assert float(dice_loss(torch.sigmoid(wrong), lrc)) > 0.99
    assert float(wbce_loss(perfect, lrc)) < 1e-4
    assert float(wbce_loss(wrong, lrc)) > 10
    # class balance: predicting the majority class everywhere costs as much on the minority
    # class as a mirror-image mistake would
    half = torch.zeros_like(lrc)
    assert math.isclose(float(wbce_loss(half, lrc)), math.log(2), rel_tol=1e-5)


def test_masked_l1_ignores_invalid():
    pred = torch.tensor([[1.0, 5.0, 100.0]])
    gt = torch.tensor([[2.0, 5.0, 0.0]])
    valid = torch.tensor([[True, True, False]])
    assert float(masked_l1(pred, gt, valid)) == 0.5
    assert float(masked_l1(pred, gt, torch.zeros_like(valid))) == 0.0


def _fusion_batch():
    torch.manual_seed(0)
    b, h, w = 2, 4, 5
    logit = torch.randn(2 * b, 1, h, w, requires_grad=True)
    inv = torch.rand(2 * b, 1, h, w, requires_grad=True)
    s = torch.rand(2 * b, 1, h, w)
    m = torch.sigmoid(logit)
    out = {"mask_logit": logit, "mask": m, "stereo_weight": m,
           "refined_inverse_depth_normalized": inv,
           "refined_disparity_normalized": m * s + (1 - m) * inv}
    batch = {"mu_s": torch.full((2 * b,), 10.0), "gt": 10 * torch.rand(2 * b, 1, h, w),
             "gt_valid": torch.ones(2 * b, 1, h, w, dtype=torch.bool), "s": s,
             "lrc": torch.rand(2 * b, 1, h, w), "flow_left": torch.zeros(b, 2, h, w),
             "flow_right": torch.zeros(b, 2, h, w), "offset": torch.zeros(b, 2),
             "has_flow": torch.ones(b)}
    return logit, inv, out, batch


def test_mask_from_bce_only_keeps_disparity_gradients_off_the_mask():
    """With the BCE weight at 0, M's gradient is exactly Dice's when the disparity terms are
    kept off it, and differs otherwise; the DRM's output is trained either way."""
    from dgornet.losses import semi_supervised_loss

    logit, inv, out, batch = _fusion_batch()
    g_dice = torch.autograd.grad(0.25 * dice_loss(out["mask"], batch["lrc"]), logit)[0]
    for only in (True, False):
        logit, inv, out, batch = _fusion_batch()
        total, _ = semi_supervised_loss(out, batch, mask_from_bce_only=only, mask_weight=0.0)
        g_logit, g_inv = torch.autograd.grad(total, [logit, inv])
        assert g_inv.abs().sum() > 0
        same = torch.allclose(g_logit, g_dice, atol=1e-7)
        assert same == only, (only, (g_logit - g_dice).abs().max())


def test_wbce_pos_weight_weights_the_trust_class():
    logit = torch.zeros(1, 1, 2, 2)
    ones, zeros = torch.ones(1, 1, 2, 2), torch.zeros(1, 1, 2, 2)
    base = float(wbce_loss(logit, ones, balanced=False))
    assert math.isclose(float(wbce_loss(logit, ones, balanced=False, pos_weight=2.0)), 2 * base,
                        rel_tol=1e-6)
    assert math.isclose(float(wbce_loss(logit, zeros, balanced=False, pos_weight=2.0)), base,
                        rel_tol=1e-6)
