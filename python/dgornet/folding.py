"""BatchNorm folding of docs/MODEL.md §6.3 and a functional forward pass on folded weights,
mirroring what dgor-gpu does at load. Used to check that folding is exact up to rounding.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from .model import NEGATIVE_SLOPE, ConvBnLRelu, DeconvBn, DGORNet


def fold_bn(weight: torch.Tensor, bn: torch.nn.BatchNorm2d, transposed: bool = False):
    """`(W', b')` with `a_o = γ_o / sqrt(var_o + eps)`; output channels are axis 1 of a
    ConvTranspose2d weight, axis 0 of a Conv2d weight."""
    a = bn.weight / torch.sqrt(bn.running_var + bn.eps)
    shape = (1, -1, 1, 1) if transposed else (-1, 1, 1, 1)
    return weight * a.reshape(shape), bn.bias - a * bn.running_mean


def fold_block(block) -> tuple[torch.Tensor, torch.Tensor]:
    if isinstance(block, ConvBnLRelu):
        return fold_bn(block.conv.weight, block.bn)
    if isinstance(block, DeconvBn):
        return fold_bn(block.deconv.weight, block.bn, transposed=True)
    raise TypeError(f"cannot fold {type(block).__name__}")


@torch.no_grad()
def folded_forward_canvas(model: DGORNet, x, pos, d, s) -> dict[str, torch.Tensor]:
    """Same contract as `DGORNet.forward_canvas`, computed with folded conv + bias."""

    def cbl(block, v):
        w, b = fold_block(block)
        return F.leaky_relu(F.conv2d(v, w, b, block.conv.stride, 1), NEGATIVE_SLOPE)

    def dbn(block, v):
        w, b = fold_block(block)
        return F.conv_transpose2d(v, w, b, 2, 1)

    h = torch.cat([x, pos, d, s], dim=1)
    for block in model.opm.blocks:
        h = cbl(block, h)
    logit = model.opm.head(h)
    mask = torch.sigmoid(logit)
    drm = model.drm
    pre = cbl(drm.conv2, cbl(drm.conv1, torch.cat([x, mask, d, s], dim=1)))
    low = cbl(drm.conv4, cbl(drm.conv3, pre))
    post = F.leaky_relu(dbn(drm.conv5, low) + pre, NEGATIVE_SLOPE)
    up = F.leaky_relu(dbn(drm.conv6, post), NEGATIVE_SLOPE)
    kb = drm.head(up)
    scale, shift = kb[:, 0:1], kb[:, 1:2]
    inv = scale * d + shift
    weight = torch.where(s > 0, mask, torch.zeros_like(mask))  # MODEL.md §4.3
    return {
        "mask_logit": logit, "mask": mask, "stereo_weight": weight, "drm_pre": pre,
        "drm_low": low, "drm_post": post, "drm_up": up, "scale": scale, "shift": shift,
        "refined_inverse_depth_normalized": inv,
        "refined_disparity_normalized": weight * s + (1 - weight) * inv,
    }
