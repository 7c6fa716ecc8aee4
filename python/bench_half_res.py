"""Accuracy cost of dgor-gpu's half-resolution mode (RefinerOptions::scale = 2) on a synthetic
held-out set, with the PyTorch reference running the same definition as shaders/resample.wgsl
(ARCHITECTURE.md "Half-resolution mode").

    PYTHONPATH=python /opt/dgorpy/bin/python python/bench_half_res.py \
        --data /tmp/dgor/test --weights weights/dgornet-synthetic.safetensors
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import torch
import torch.nn.functional as F

sys.path.insert(0, str(Path(__file__).resolve().parent))

from dgornet.data import load_synthetic  # noqa: E402
from dgornet.evaluate import compact_table, evaluate  # noqa: E402
from dgornet.export import load  # noqa: E402
from dgornet.preprocess import position_map  # noqa: E402


class HalfResolution(torch.nn.Module):
    """Box-filter the canvas 2×2, run the network, upsample M, K, B bilinearly, fuse at full
    resolution."""

    def __init__(self, model):
        super().__init__()
        self.model = model
        self.position_channels_per_axis = model.position_channels_per_axis

    def forward_canvas(self, x, pos, d, s):
        hp, wp = x.shape[-2:]
        h2, w2 = hp // 2, wp // 2
        nh, nw = 4 * -(-h2 // 4), 4 * -(-w2 // 4)

        def down(t):
            t = F.avg_pool2d(t, 2)
            return F.pad(t, (0, nw - w2, 0, nh - h2), mode="replicate")

        p = torch.from_numpy(position_map(nh, nw, self.position_channels_per_axis)).to(x)[None]
        out = self.model.forward_canvas(down(x), p, down(d), down(s))

        def up(t):
            return F.interpolate(t[..., :h2, :w2], scale_factor=2, mode="bilinear",
                                 align_corners=False)

        m, k, b = up(out["mask"]), up(out["scale"]), up(out["shift"])
        inv = k * d + b
        return dict(mask=m, scale=k, shift=b, refined_inverse_depth_normalized=inv,
                    refined_disparity_normalized=m * s + (1 - m) * inv)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", required=True)
    ap.add_argument("--weights", required=True)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    store = load_synthetic(a.data)
    meta = json.loads((Path(a.data) / "dataset.json").read_text())
    fb = meta["focal_px"] * meta["baseline_mm"]
    model, _ = load(a.weights)
    model.eval()
    models = {"full resolution": model, "half resolution (scale 2)": HalfResolution(model).eval()}
    results, _, _ = evaluate(store, models, fb)
    methods = ["coarse", "full resolution", "half resolution (scale 2)"]
    print(compact_table(results, methods))
    if a.json:
        Path(a.json).write_text(json.dumps({m: results[m] for m in methods}, indent=1))


if __name__ == "__main__":
    main()
