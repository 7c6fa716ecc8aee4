"""The paper's semi-supervised loss (DGORNet §"Loss Function" and eqs. 3-5):

    L = L1(Ŝ, S_gt) + L1(D̂inv, S_gt) + 0.5·L_flow(Ŝ) + 0.25·Dice(M, M_LRC) + 0.25·WBCE(M, M_LRC)

**Units: pixels.** Every disparity-valued term is computed on the network's outputs in pixel
units at the training resolution, i.e. Ŝ = μS·ŝ and D̂inv = μS·d̂ (docs/MODEL.md §5), against
ground-truth disparity in pixels; the optical flows are in pixels too. The mask terms are
unit-free.

- The supervised L1 terms average over pixels where the ground truth is valid only (sparse
  frames contribute only their labelled pixels; a batch without labels contributes 0).
- Dice and WBCE compare the stereo weight M (MODEL.md §4.3: 1 = trust stereo) with M_LRC
  (1 = left-right consistent), over every pixel: M_LRC needs no labels. Dice is taken on the
  *inconsistent* class (1−M vs 1−M_LRC), the minority class the paper's prose calls the
  occlusion mask; on the majority class it would be ≈0 from the start and carry no signal.
  WBCE weights each class by N / (2·N_class) so both classes count equally.
  With labelled data the target may instead be soft and ground-truth based
  (`data.stereo_weight_target(kind="gt")`); `mask_balance=False` then uses plain BCE, since
  class balancing would give the few wrong-stereo pixels half of the weight.
- OFDLoss (eqs. 3-5), see `ofd_loss`.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

WEIGHTS = {"l1_disparity": 1.0, "l1_inverse_depth": 1.0, "ofd": 0.5, "dice": 0.25, "wbce": 0.25}


def masked_l1(pred: torch.Tensor, target: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """Mean |pred − target| over `valid` pixels (0 when there is none)."""
    v = valid.to(pred.dtype)
    n = v.sum()
    return ((pred - target).abs() * v).sum() / n.clamp_min(1.0)


def dice_loss(stereo_weight: torch.Tensor, lrc: torch.Tensor, eps: float = 1.0) -> torch.Tensor:
    """Soft Dice loss on the inconsistent/occluded class: 1 − 2|A∩B| / (|A| + |B|),
    A = 1 − M, B = 1 − M_LRC."""
    a = 1.0 - stereo_weight
    b = 1.0 - lrc.to(stereo_weight.dtype)
    return 1.0 - (2.0 * (a * b).sum() + eps) / (a.sum() + b.sum() + eps)


def wbce_loss(mask_logit: torch.Tensor, lrc: torch.Tensor, balanced: bool = True,
              pos_weight: float = 1.0) -> torch.Tensor:
    """Class-balanced binary cross-entropy of σ(logit) = M against M_LRC (a soft target in
    [0, 1] works too); `balanced=False` is the plain mean BCE, its "trust" term weighted by
    `pos_weight`."""
    t = lrc.to(mask_logit.dtype)
    if not balanced:
        pw = torch.tensor(pos_weight, dtype=mask_logit.dtype, device=mask_logit.device)
        return F.binary_cross_entropy_with_logits(mask_logit, t, pos_weight=pw)
    n = t.numel()
    n_pos = t.sum().clamp(1.0, n - 1.0)
    w = torch.where(t > 0.5, n / (2.0 * n_pos), n / (2.0 * (n - n_pos)))
    return F.binary_cross_entropy_with_logits(mask_logit, t, weight=w)


def _sample(img: torch.Tensor, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """Bilinear sample `img [B,C,H,W]` at pixel coordinates x, y `[B,h,w]` (border clamp)."""
    h, w = img.shape[-2:]
    gx = 2.0 * x / max(w - 1, 1) - 1.0
    gy = 2.0 * y / max(h - 1, 1) - 1.0
    grid = torch.stack([gx, gy], dim=-1)
    return F.grid_sample(img, grid, mode="bilinear", padding_mode="border", align_corners=True)


def ofd_loss(disp_prev: torch.Tensor, disp_cur: torch.Tensor, flow_left: torch.Tensor,
             flow_right: torch.Tensor, offset: torch.Tensor | None = None,
             valid: torch.Tensor | None = None, return_terms: bool = False):
    """Optical Flow Difference Loss (paper eqs. 3-5), in pixels.

    For a left pixel p at frame k−1 (crop-local (j, i), full-frame (j+ox, i+oy)):
      ΔF   = F_L(p) − F_R(p − Ŝ^{k−1}(p))                       (eq. 3: left minus right flow
                                                               of the same scene point)
      Δ_xP = Ŝ^k(p + F_L(p)) − Ŝ^{k−1}(p)                       (change of predicted disparity
                                                               along the flow)
      L    = mean_p  w · |Δ_x F − Δ_x P|,  w = clamp(1 − (Δ_y F)², 0, 1)   (eqs. 4, 5)

    disp_prev, disp_cur: predicted disparity `[B,1,h,w]` at k−1 and k on the same crop (px).
    flow_left: left flow k−1→k `[B,2,h,w]` on the crop of frame k−1.
    flow_right: right flow k−1→k `[B,2,Hf,Wf]` on the *full* right frame k−1 (the right-view
      correspondence can leave the crop); `offset [B,2]` = (ox, oy) of the crop in that frame
      (default zeros: the crop is the frame).
    valid: optional `[B,1,h,w]` extra mask (e.g. pairs that have flow).
    Pixels whose flow leaves the crop, or whose right correspondence leaves the right frame,
    are ignored. The right-view location uses Ŝ^{k−1} detached (it picks where to read the
    flow; the gradient goes through Δ_xP only).
    """
    b, _, h, w = disp_prev.shape
    hf, wf = flow_right.shape[-2:]
    dev, dt = disp_prev.device, disp_prev.dtype
    if offset is None:
        offset = torch.zeros(b, 2, device=dev, dtype=dt)
    ii, jj = torch.meshgrid(torch.arange(h, device=dev, dtype=dt),
                            torch.arange(w, device=dev, dtype=dt), indexing="ij")
    ox = offset[:, 0].to(dt).view(b, 1, 1)
    oy = offset[:, 1].to(dt).view(b, 1, 1)
    d0 = disp_prev[:, 0]
    # eq. 3: flow of the same point in the right view, read at x_R = x_L − disparity
    xr = jj[None] + ox - d0.detach()
    yr = ii[None] + oy
    fr = _sample(flow_right, xr, yr.expand_as(xr))
    dfx = flow_left[:, 0] - fr[:, 0]
    dfy = flow_left[:, 1] - fr[:, 1]
    # change of predicted disparity along the left flow
    x1 = jj[None] + flow_left[:, 0]
    y1 = ii[None] + flow_left[:, 1]
    d1 = _sample(disp_cur, x1, y1)[:, 0]
    dpx = d1 - d0
    weight = (1.0 - dfy ** 2).clamp(0.0, 1.0)                    # eq. 5
    ok = (x1 >= 0) & (x1 <= w - 1) & (y1 >= 0) & (y1 <= h - 1) & (xr >= 0) & (xr <= wf - 1)
    ok = ok & (yr <= hf - 1)
    if valid is not None:
        ok = ok & (valid[:, 0] > 0.5)
    okf = ok.to(dt)
    loss = (weight * (dfx - dpx).abs() * okf).sum() / okf.sum().clamp_min(1.0)   # eq. 4
    if return_terms:
        return loss, dict(dfx=dfx, dfy=dfy, dpx=dpx, weight=weight, valid=ok)
    return loss


def semi_supervised_loss(out: dict, batch: dict, use_ofd: bool = True,
                         mask_balance: bool = True, mask_weight: float | None = None,
                         mask_from_bce_only: bool = False,
                         mask_pos_weight: float = 1.0) -> tuple[torch.Tensor, dict]:
    """The total loss for a training batch of frame pairs.

    `out`: DGORNet.forward_canvas outputs for a batch laid out as [k−1 frames | k frames]
    (2B crops). `batch`: tensors `mu_s [2B]`, `gt [2B,1,h,w]` (px), `gt_valid`, `lrc`
    `[2B,1,h,w]`, `flow_left [B,2,h,w]`, `flow_right [B,2,Hf,Wf]`, `offset [B,2]`,
    `has_flow [B]`. Returns (total, dict of float terms).
    """
    mu = batch["mu_s"].view(-1, 1, 1, 1)
    s_hat = mu * out["refined_disparity_normalized"]
    d_hat = mu * out["refined_inverse_depth_normalized"]
    if mask_from_bce_only:
        # M learns only "is the stereo right" from the mask terms; the disparity terms train
        # the DRM through (1 − M)·D̂ but cannot buy a lower L1 by averaging good stereo with D̂
        m = out["stereo_weight"].detach()
        s_hat = mu * (m * batch["s"] + (1 - m) * out["refined_inverse_depth_normalized"])
    terms = {
        "l1_disparity": masked_l1(s_hat, batch["gt"], batch["gt_valid"]),
        "l1_inverse_depth": masked_l1(d_hat, batch["gt"], batch["gt_valid"]),
        "dice": dice_loss(out["mask"], batch["lrc"]),
        "wbce": wbce_loss(out["mask_logit"], batch["lrc"], mask_balance, mask_pos_weight),
    }
    nb = batch["flow_left"].shape[0]
    has = batch["has_flow"].view(-1, 1, 1, 1).to(s_hat.dtype).expand_as(s_hat[:nb])
    terms["ofd"] = ofd_loss(s_hat[:nb], s_hat[nb:], batch["flow_left"], batch["flow_right"],
                            batch["offset"], valid=has)
    weights = dict(WEIGHTS)
    if mask_weight is not None:  # the BCE term's weight (the paper's is 0.25)
        weights["wbce"] = mask_weight
    total = sum(weights[k] * v for k, v in terms.items() if k != "ofd" or use_ofd)
    return total, {k: float(v.detach()) for k, v in terms.items()}
