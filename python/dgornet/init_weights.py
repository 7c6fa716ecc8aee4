"""Seeded, untrained weights that still exercise every part of the network: He-style random
init, BatchNorm statistics calibrated on synthetic frames, optional random perturbation of
the BatchNorm parameters (so folding is non-trivial), and head rescaling so the stereo weight
M is spread inside (0, 1) and K, B are O(1). Used by the fixtures and the placeholder
checkpoint; never a substitute for training.
"""

from __future__ import annotations

import math

import numpy as np
import torch
from torch import nn

from . import synthetic
from .model import NEGATIVE_SLOPE, DGORNet
from .preprocess import preprocess

# Target statistics of the head outputs over the calibration frames.
LOGIT_MEAN, LOGIT_STD = 0.3, 1.2
SCALE_MEAN, SCALE_STD = 1.0, 0.25
SHIFT_MEAN, SHIFT_STD = 0.0, 0.25


def canvas_batch(frames: list[dict], n: int, dtype=torch.float64):
    """Stack preprocessed same-size frames into `forward_canvas` arguments."""
    pres = [preprocess(f["rgb"], f["disparity"], f["depth"], f.get("depth_kind", "depth"), n=n)
            for f in frames]

    def stack(key, plane=False):
        a = np.stack([p[key] for p in pres])
        return torch.from_numpy(a[:, None] if plane else a).to(dtype)

    return (stack("image_normalized"), stack("position_map"), stack("d", True),
            stack("s", True))


def calibration_batches(rng: np.random.Generator, n: int, count: int = 6, size=(32, 48)):
    return [canvas_batch([synthetic.frame(rng, *size) for _ in range(2)], n)
            for _ in range(count)]


@torch.no_grad()
def random_init(model: DGORNet, rng: np.random.Generator) -> None:
    """He-normal for LeakyReLU(0.1) on every conv weight; BN γ=1, β=0; head biases 0."""
    gain = math.sqrt(2.0 / (1.0 + NEGATIVE_SLOPE**2))
    for module in model.modules():
        if isinstance(module, nn.ConvTranspose2d):
            # Stride 2 with a 4×4 kernel: each output reads 2×2 taps per input channel.
            fan_in = module.in_channels * 4
        elif isinstance(module, nn.Conv2d):
            fan_in = module.in_channels * module.kernel_size[0] * module.kernel_size[1]
        else:
            continue
        w = rng.standard_normal(tuple(module.weight.shape)) * gain / math.sqrt(fan_in)
        module.weight.copy_(torch.from_numpy(w))
        if module.bias is not None:
            module.bias.zero_()
    for bn in batchnorms(model):
        bn.reset_parameters()


def batchnorms(model: nn.Module) -> list[nn.BatchNorm2d]:
    return [m for m in model.modules() if isinstance(m, nn.BatchNorm2d)]


@torch.no_grad()
def calibrate_bn(model: DGORNet, batches) -> None:
    """Running statistics = cumulative average of train-mode batch statistics."""
    for bn in batchnorms(model):
        bn.reset_running_stats()
        bn.momentum = None
    model.train()
    for batch in batches:
        model.forward_canvas(*batch)
    for bn in batchnorms(model):
        bn.momentum = 0.1  # back to PyTorch's default for whoever trains from here
    model.eval()


@torch.no_grad()
def perturb_bn(model: DGORNet, rng: np.random.Generator, counter: int) -> None:
    """Move γ, β, mean and var off their calibrated values so folding is exercised."""
    for bn in batchnorms(model):
        c = bn.num_features
        std = torch.sqrt(bn.running_var)

        def r(f):
            return torch.from_numpy(f(c)).to(bn.weight.dtype)

        bn.weight.mul_(r(lambda k: rng.uniform(0.7, 1.3, k)))
        bn.bias.add_(r(lambda k: rng.normal(0.0, 0.1, k)))
        bn.running_mean.add_(std * r(lambda k: rng.normal(0.0, 0.2, k)))
        bn.running_var.mul_(r(lambda k: rng.uniform(0.7, 1.4, k)))
        bn.num_batches_tracked.fill_(counter)


def _rescale_channel(conv: nn.Conv2d, ch: int, values: torch.Tensor, mean: float, std: float):
    """`values` are this channel's outputs `w·u + b`; afterwards it outputs
    `mean + a·(values − mean(values))` with `a = std / std(values)`."""
    a = std / float(values.std())
    conv.weight[ch].mul_(a)
    conv.bias[ch] = mean + a * (conv.bias[ch] - float(values.mean()))


@torch.no_grad()
def tune_heads(model: DGORNet, batches) -> None:
    """Affinely rescale each head output channel to the target mean/std on `batches`."""
    model.eval()

    def collect(key):
        return torch.cat([model.forward_canvas(*b)[key].flatten() for b in batches])

    _rescale_channel(model.opm.head, 0, collect("mask_logit"), LOGIT_MEAN, LOGIT_STD)
    # K and B depend on M, so they are measured after the OPM head is final.
    _rescale_channel(model.drm.head, 0, collect("scale"), SCALE_MEAN, SCALE_STD)
    _rescale_channel(model.drm.head, 1, collect("shift"), SHIFT_MEAN, SHIFT_STD)


@torch.no_grad()
def round_to_float32(model: nn.Module) -> None:
    """Make every float tensor exactly representable in float32 (what checkpoints store)."""
    for t in model.state_dict().values():
        if t.is_floating_point():
            t.copy_(t.float().to(t.dtype))


def seeded_model(seed: int, n: int = 4, perturb: bool = False) -> DGORNet:
    """A float64 DGORNet from `seed`, float32-exact, in eval mode."""
    rng = np.random.default_rng(seed)
    model = DGORNet(n).double()
    random_init(model, rng)
    batches = calibration_batches(rng, n)
    calibrate_bn(model, batches)
    if perturb:
        perturb_bn(model, rng, counter=int(rng.integers(100, 10_000)))
    tune_heads(model, batches)
    round_to_float32(model)
    return model.eval()
