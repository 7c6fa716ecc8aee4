"""DGORNet as an ONNX graph, for ONNX Runtime: what a CPU user could run instead of dgor-gpu.

`export_onnx` writes the network and the fusion on a fixed `Hp×Wp` canvas (docs/MODEL.md §4,
the part `DGORNet.forward_canvas` computes) with the inputs `x`, `pos`, `d`, `s` of that method
and three outputs: `refined_disparity_normalized`, `stereo_weight` and
`refined_inverse_depth_normalized`, each `[1, 1, Hp, Wp]`. The preprocessing (§2) and the crop
stay outside the graph, as they do for the PyTorch reference. BatchNorm is exported as is; ONNX
Runtime folds it into the convolutions when it optimises the graph.

`session` opens a graph on ONNX Runtime's CPU provider with a fixed number of threads, as
python/bench_torch.py times it next to PyTorch and dgor-gpu.

Usage, from the repository root (needs the `onnx` and `onnxruntime` packages):
    PYTHONPATH=python python -m dgornet.onnx_export weights/dgornet-synthetic.safetensors OUT.onnx --size 641x480
"""

from __future__ import annotations

import argparse
from pathlib import Path

import torch
from torch import nn

from .model import DGORNet

OUTPUTS = ("refined_disparity_normalized", "stereo_weight", "refined_inverse_depth_normalized")
INPUTS = ("x", "pos", "d", "s")
OPSET = 17


class RefinedMaps(nn.Module):
    """`forward_canvas` reduced to the three maps dgor-gpu returns, in `OUTPUTS` order."""

    def __init__(self, model: DGORNet):
        super().__init__()
        self.model = model

    def forward(self, x, pos, d, s):
        out = self.model.forward_canvas(x, pos, d, s)
        return tuple(out[name] for name in OUTPUTS)


def canvas_inputs(model: DGORNet, height: int, width: int, seed: int = 0) -> tuple[torch.Tensor, ...]:
    """Random inputs on the `height×width` canvas (each a multiple of 4), `INPUTS` order."""
    if height % 4 or width % 4:
        raise ValueError(f"canvas {height}x{width} is not a multiple of 4 (pad first)")
    gen = torch.Generator().manual_seed(seed)
    n = model.position_channels_per_axis

    def plane(channels: int) -> torch.Tensor:
        return torch.rand(1, channels, height, width, generator=gen)

    return plane(3), plane(2 * n), plane(1) + 0.5, plane(1) + 0.5


def export_onnx(model: DGORNet, height: int, width: int, path: Path) -> Path:
    """Writes `model` in eval mode (BatchNorm with its running statistics) on a `height×width`
    canvas to `path` as ONNX; returns `path`. The model's own mode is left as it was."""
    args = canvas_inputs(model, height, width)
    was_training = model.training
    # The exporter puts the module it is given back into that module's mode afterwards, so the
    # wrapper is in eval mode too (a training-mode wrapper would switch `model` to training).
    wrapper = RefinedMaps(model).eval()
    try:
        with torch.no_grad():
            torch.onnx.export(
                wrapper,
                args,
                str(path),
                input_names=list(INPUTS),
                output_names=list(OUTPUTS),
                opset_version=OPSET,
                dynamo=False,
            )
    finally:
        model.train(was_training)
    return path


def session(path: Path, threads: int):
    """An ONNX Runtime session on the CPU provider with `threads` intra-op threads, no
    inter-op parallelism, every graph optimisation on."""
    import onnxruntime as ort

    options = ort.SessionOptions()
    options.intra_op_num_threads = threads
    options.inter_op_num_threads = 1
    options.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    options.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    return ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])


def run(sess, inputs: tuple[torch.Tensor, ...]) -> list:
    """The session's outputs (numpy arrays, `OUTPUTS` order) for torch inputs in `INPUTS` order."""
    return sess.run(list(OUTPUTS), {name: t.numpy() for name, t in zip(INPUTS, inputs)})


def parse_frame_size(text: str) -> tuple[int, int]:
    """`WxH` → (width, height); `canvas_size` checks that both are positive."""
    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise ValueError(f"--size {text!r}: want WxH, for example 640x512") from None
    return width, height


def main() -> None:
    from .export import load
    from .preprocess import canvas_size

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("checkpoint", type=Path, help="a checkpoint of docs/MODEL.md §6")
    ap.add_argument("out", type=Path, help="the ONNX file to write (never overwritten)")
    ap.add_argument("--size", default="640x512",
                    help="the frame, WxH; the graph is for its canvas (each side rounded up to a "
                         "multiple of 4, MODEL.md §2 step 4)")
    args = ap.parse_args()
    try:
        width, height = parse_frame_size(args.size)
        canvas_h, canvas_w = canvas_size(height, width)
        if args.out.exists():
            raise ValueError(f"{args.out} exists; not overwriting it")
        model = load(args.checkpoint)[0]
        # Written next to the output and renamed into place, so a failed export leaves nothing.
        partial = args.out.with_name(args.out.name + ".partial")
        try:
            export_onnx(model, canvas_h, canvas_w, partial)
            partial.replace(args.out)
        finally:
            partial.unlink(missing_ok=True)
    except Exception as err:  # noqa: BLE001 - the command line's one error line, never a traceback
        raise SystemExit(f"error: {err}") from None
    print(f"wrote {args.out} ({canvas_w}x{canvas_h} canvas for {width}x{height} frames, opset {OPSET})")


if __name__ == "__main__":
    main()
