"""The DGORNet network (docs/MODEL.md §3, §4, §7): module layout, state_dict key names and the
canvas forward pass including the fusion of §4.3.

Everything here works on already preprocessed, padded canvases `[B, C, Hp, Wp]` with
`Hp`, `Wp` divisible by 4; preprocessing and cropping live in `preprocess.py`.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

NEGATIVE_SLOPE = 0.1
BN_EPS = 1e-5


class ConvBnLRelu(nn.Module):
    """CBL: 3×3 conv (no bias, zero padding 1) → BatchNorm → LeakyReLU(0.1)."""

    def __init__(self, cin: int, cout: int, stride: int = 1):
        super().__init__()
        self.conv = nn.Conv2d(cin, cout, 3, stride, 1, bias=False)
        self.bn = nn.BatchNorm2d(cout, eps=BN_EPS)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.leaky_relu(self.bn(self.conv(x)), NEGATIVE_SLOPE)


class DeconvBn(nn.Module):
    """DBN: 4×4 stride-2 transposed conv (no bias, padding 1) → BatchNorm; doubles H and W.

    No activation here: the DRM adds its skip between the BatchNorm and the LeakyReLU.
    """

    def __init__(self, cin: int, cout: int):
        super().__init__()
        self.deconv = nn.ConvTranspose2d(cin, cout, 4, 2, 1, bias=False)
        self.bn = nn.BatchNorm2d(cout, eps=BN_EPS)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.bn(self.deconv(x))


class OcclusionMaskPrediction(nn.Module):
    """OPM (§4.1): six CBLs at full canvas resolution and a 1-channel logit head."""

    def __init__(self, cin: int):
        super().__init__()
        widths = [cin, 64, 128, 128, 64, 32, 16]
        self.blocks = nn.Sequential(
            *(ConvBnLRelu(a, b) for a, b in zip(widths[:-1], widths[1:]))
        )
        self.head = nn.Conv2d(16, 1, 3, 1, 1, bias=True)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.head(self.blocks(x))


class DisparityRefinement(nn.Module):
    """DRM (§4.2): MSDESIS's hourglass2D with 6 input planes, producing K and B."""

    def __init__(self):
        super().__init__()
        self.conv1 = ConvBnLRelu(6, 12, 2)
        self.conv2 = ConvBnLRelu(12, 12)
        self.conv3 = ConvBnLRelu(12, 12, 2)
        self.conv4 = ConvBnLRelu(12, 12)
        self.conv5 = DeconvBn(12, 12)
        self.conv6 = DeconvBn(12, 6)
        self.head = nn.Conv2d(6, 2, 3, 1, 1, bias=True)

    def forward_intermediates(self, x: torch.Tensor) -> dict[str, torch.Tensor]:
        pre = self.conv2(self.conv1(x))
        low = self.conv4(self.conv3(pre))
        # Skip joins after conv5's BatchNorm, before its activation (MODEL.md §4.2 Decision).
        post = F.leaky_relu(self.conv5(low) + pre, NEGATIVE_SLOPE)
        up = F.leaky_relu(self.conv6(post), NEGATIVE_SLOPE)
        kb = self.head(up)
        return {"drm_pre": pre, "drm_low": low, "drm_post": post, "drm_up": up, "kb": kb}

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.forward_intermediates(x)["kb"]


class DGORNet(nn.Module):
    """OPM + DRM + fusion. `position_channels_per_axis` is N of §2 step 5 (even, 0 disables)."""

    def __init__(self, position_channels_per_axis: int = 4, depth_alignment: str = "none",
                 fill_alignment: str = "none"):
        super().__init__()
        if depth_alignment not in ("none", "robust-affine"):
            raise ValueError(f"depth_alignment must be 'none' or 'robust-affine', got {depth_alignment!r}")
        if fill_alignment not in ("none", "trusted-dense"):
            raise ValueError(f"fill_alignment must be 'none' or 'trusted-dense', got {fill_alignment!r}")
        # §2 step 3b, applied by the preprocessing (dgornet.preprocess), not by forward()
        self.depth_alignment = depth_alignment
        # §4.4, applied after forward() by dgornet.preprocess.refine (a per-frame global fit)
        self.fill_alignment = fill_alignment
        n = position_channels_per_axis
        if n < 0 or n % 2 != 0:
            raise ValueError(f"position_channels_per_axis must be even and >= 0, got {n}")
        self.position_channels_per_axis = n
        self.opm = OcclusionMaskPrediction(3 + 2 * n + 2)
        self.drm = DisparityRefinement()

    def forward_canvas(
        self, x: torch.Tensor, pos: torch.Tensor, d: torch.Tensor, s: torch.Tensor
    ) -> dict[str, torch.Tensor]:
        """Run the network on a canvas batch.

        x `[B, 3, Hp, Wp]` normalised image, pos `[B, 2N, Hp, Wp]` position map,
        d and s `[B, 1, Hp, Wp]` normalised inverse depth and disparity (0 where invalid).
        Returns every intermediate named as in MODEL.md §8; single-plane maps keep their
        channel axis (`[B, 1, Hp, Wp]`).
        """
        hp, wp = x.shape[-2:]
        if hp % 4 or wp % 4:
            raise ValueError(f"canvas {hp}x{wp} is not a multiple of 4 (pad first)")
        logit = self.opm(torch.cat([x, pos, d, s], dim=1))
        mask = torch.sigmoid(logit)
        out = self.drm.forward_intermediates(torch.cat([x, mask, d, s], dim=1))
        kb = out.pop("kb")
        scale, shift = kb[:, 0:1], kb[:, 1:2]
        inv = scale * d + shift
        # MODEL.md §4.3: a pixel without a stereo value (s = 0) is never trusted
        weight = torch.where(s > 0, mask, torch.zeros_like(mask))
        disp = weight * s + (1 - weight) * inv
        out.update(
            mask_logit=logit,
            mask=mask,
            stereo_weight=weight,
            scale=scale,
            shift=shift,
            refined_inverse_depth_normalized=inv,
            refined_disparity_normalized=disp,
        )
        return out

    def forward(self, x, pos, d, s):
        return self.forward_canvas(x, pos, d, s)


def count_trainable_parameters(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters() if p.requires_grad)
