"""Time the PyTorch reference (python/dgornet/model.py) next to dgor-gpu, interleaved.

    ~/.cache/dgor-gpu/venv/bin/python python/bench_torch.py                  # PyTorch only
    ~/.cache/dgor-gpu/venv/bin/python python/bench_torch.py --with-dgor      # both, interleaved

PyTorch runs `DGORNet.forward_canvas` (network + fusion on the padded canvas, eval mode,
inference_mode) on the CPU with `--threads` threads (default 2), in float32 and under
`torch.autocast("cpu", dtype=torch.bfloat16)`, and on CUDA when present. Where the `onnx` and
`onnxruntime` packages are installed (python/requirements.txt has them), the same network is
exported to ONNX for each size (python/dgornet/onnx_export.py) and ONNX Runtime runs it on its
CPU provider with the same threads, every graph optimisation on; its largest difference from
PyTorch fp32 on the refined disparity is printed once per size. dgor-gpu runs as
`dgor-gpu bench --json` (`--dgor-bin`, else `cargo run --release` builds it; lavapipe by default,
with `LP_NUM_THREADS=--threads`): `Refiner::refine` end to end (upload, GPU work, readback) and
the GPU-resident frame (`Refiner::encode` into the caller's encoder, no transfers), with the
built-in weights and `--run-constant-drm`, so that it runs the same network PyTorch does (the
shipped weights' DRM is constant and the engine otherwise skips it).

The machine a CPU benchmark runs on is noisy, so the sizes are measured in `--rounds` rounds
(default 5), each round dgor-gpu, then PyTorch float32, then PyTorch bf16, then ONNX Runtime, so
that every engine sees the same load; every round's numbers are printed, and the table gives the
medians over the rounds and the median of the per-round ratios (other engine's ms / dgor-gpu ms:
above 1 means dgor-gpu is faster). The load average is printed before and after each size.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "python"))


def parse_size(text: str) -> tuple[int, int]:
    w, h = text.lower().split("x")
    return int(w), int(h)


def time_torch(model, device: str, width: int, height: int, repeats: int, warmup: int,
               bf16: bool = False, fp16: bool = False) -> list[float]:
    """Wall ms of `repeats` forward passes after `warmup`: float32, or under autocast to bfloat16
    on the CPU (`bf16`) or to float16 on `device` (`fp16`, PyTorch CUDA's fast path)."""
    import contextlib

    import torch

    from dgornet.onnx_export import canvas_inputs
    from dgornet.preprocess import canvas_size

    x, pos, d, s = (t.to(device) for t in canvas_inputs(model, *canvas_size(height, width)))
    times = []
    if bf16:
        autocast = torch.autocast("cpu", dtype=torch.bfloat16)
    elif fp16:
        autocast = torch.autocast(device, dtype=torch.float16)
    else:
        autocast = contextlib.nullcontext()
    with torch.inference_mode(), autocast:
        for i in range(warmup + repeats):
            if device == "cuda":
                torch.cuda.synchronize()
            start = time.perf_counter()
            model.forward_canvas(x, pos, d, s)
            if device == "cuda":
                torch.cuda.synchronize()
            if i >= warmup:
                times.append((time.perf_counter() - start) * 1e3)
    return times


def onnx_runtime_available() -> bool:
    try:
        import onnx  # noqa: F401
        import onnxruntime  # noqa: F401
    except ImportError:
        return False
    return True


def prepare_onnx(model, width: int, height: int, threads: int, folder: Path):
    """An ONNX Runtime session of `model` on this size's canvas, and its largest difference from
    PyTorch fp32 on the normalised refined disparity."""
    import torch
    from dgornet.onnx_export import canvas_inputs, export_onnx, run, session
    from dgornet.preprocess import canvas_size

    hp, wp = canvas_size(height, width)
    sess = session(export_onnx(model, hp, wp, folder / f"dgornet_{wp}x{hp}.onnx"), threads)
    inputs = canvas_inputs(model, hp, wp)
    with torch.inference_mode():
        want = model.forward_canvas(*inputs)["refined_disparity_normalized"].numpy()
    got = run(sess, inputs)[0]
    return sess, inputs, float(abs(got - want).max())


def time_onnx(sess, inputs, repeats: int, warmup: int) -> list[float]:
    from dgornet.onnx_export import run

    times = []
    for i in range(warmup + repeats):
        start = time.perf_counter()
        run(sess, inputs)
        if i >= warmup:
            times.append((time.perf_counter() - start) * 1e3)
    return times


def run_dgor(width: int, height: int, frames: int, threads: int, conv: str, scale: int,
             layers: bool, binary: str | None = None) -> dict:
    """One `dgor-gpu bench --json` process: its report (median_ms, gpu_frame_ms, encode_ms,
    fma_peak_gflops, adapter, layers)."""
    env = dict(os.environ)
    env.setdefault("LP_NUM_THREADS", str(threads))
    prefix = [binary] if binary else ["cargo", "run", "--release", "--quiet", "--bin", "dgor-gpu", "--"]
    cmd = prefix + ["bench", "--size", f"{width}x{height}", "--frames", str(frames), "--conv", conv,
                    "--resolution", str(scale), "--run-constant-drm", "--json"]
    if not layers:
        cmd.append("--no-layers")
    proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
    sys.stderr.write(proc.stderr[-6000:])
    if proc.returncode != 0:
        raise SystemExit(f"dgor-gpu measurement failed ({proc.returncode})")
    return json.loads(proc.stdout)


def load() -> str:
    try:
        return " ".join(f"{v:.2f}" for v in os.getloadavg())
    except OSError:
        return "?"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default="320x256,640x512,1280x1024")
    ap.add_argument("--threads", type=int, default=2, help="PyTorch CPU threads (and LP_NUM_THREADS)")
    ap.add_argument("--rounds", type=int, default=5, help="interleaved rounds per size")
    ap.add_argument("--repeats", type=int, default=3, help="timed PyTorch passes per round")
    ap.add_argument("--warmup", type=int, default=1)
    ap.add_argument("--with-dgor", action="store_true", help="also run dgor-gpu in every round")
    ap.add_argument("--dgor-frames", type=int, default=3, help="timed dgor-gpu frames per round")
    ap.add_argument("--dgor-bin", help="the dgor-gpu binary (default: cargo run --release)")
    ap.add_argument("--conv", default="auto", help="dgor-gpu kernels: auto|direct|tiled|winograd")
    ap.add_argument("--scale", type=int, default=1, help="dgor-gpu resolution divisor (2 = half)")
    ap.add_argument("--no-bf16", action="store_true", help="skip PyTorch's bf16 autocast")
    ap.add_argument("--bf16-limit", type=float, default=8.0,
                    help="after one bf16 pass slower than this many fp32 passes (no native bf16 "
                         "on the CPU), report that pass and stop timing bf16 at that size")
    ap.add_argument("--no-cuda", action="store_true")
    ap.add_argument("--no-onnx", action="store_true", help="skip ONNX Runtime")
    ap.add_argument("--layer-sizes", default="640x512",
                    help="sizes at which dgor-gpu also times each layer (last round, one frame)")
    ap.add_argument("--json", type=Path, help="write every round's numbers here")
    args = ap.parse_args()

    import torch
    from dgornet.model import DGORNet

    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    model = DGORNet().eval()
    cuda = torch.cuda.is_available() and not args.no_cuda
    capability = getattr(torch.backends.cpu, "get_cpu_capability", lambda: "?")()
    print(f"torch {torch.__version__}, CPU capability {capability}, CPU threads "
          f"{torch.get_num_threads()}, CUDA {'yes: ' + torch.cuda.get_device_name() if cuda else 'no'}")
    onnx_on = not args.no_onnx and onnx_runtime_available()
    if onnx_on:
        import onnxruntime

        print(f"onnxruntime {onnxruntime.__version__}, CPU provider, {args.threads} intra-op threads")
    elif not args.no_onnx:
        print("onnxruntime or onnx not installed: no ONNX Runtime column")
    onnx_dir = tempfile.TemporaryDirectory(prefix="dgor-onnx-")
    print("load average:", load(), flush=True)

    med = statistics.median
    results = []
    for size in args.sizes.split(","):
        w, h = parse_size(size)
        per_layer = size in args.layer_sizes.split(",")
        rounds = []
        bf16_on = not args.no_bf16
        onnx_diff = None
        if onnx_on:
            sess, onnx_inputs, onnx_diff = prepare_onnx(model, w, h, args.threads, Path(onnx_dir.name))
            print(f"{w}x{h}: ONNX Runtime against PyTorch fp32, refined disparity (normalised): "
                  f"largest difference {onnx_diff:.2e}", flush=True)
        load_before = load()
        for r in range(args.rounds):
            row = {"round": r}
            if args.with_dgor:
                d = run_dgor(w, h, args.dgor_frames, args.threads, args.conv, args.scale,
                             per_layer and r == args.rounds - 1, args.dgor_bin)
                row.update(dgor_ms=d["median_ms"], dgor_gpu_ms=d["gpu_frame_ms"],
                           encode_ms=d["encode_ms"], fma_peak=d["fma_peak_gflops"],
                           adapter=d["adapter"], layers=d["layers"])
            row["fp32_ms"] = med(time_torch(model, "cpu", w, h, args.repeats, args.warmup))
            if bf16_on:
                first = time_torch(model, "cpu", w, h, 1, 0, bf16=True)[0]
                if first > args.bf16_limit * row["fp32_ms"]:
                    row["bf16_ms"] = first
                    row["bf16_note"] = "one pass, no native bf16"
                    bf16_on = False
                else:
                    row["bf16_ms"] = med(time_torch(model, "cpu", w, h, args.repeats, 0, bf16=True))
            if onnx_on:
                row["onnx_ms"] = med(time_onnx(sess, onnx_inputs, args.repeats, args.warmup))
            rounds.append(row)
            print(f"{w}x{h} round {r + 1}: " + (
                f"dgor-gpu {row['dgor_ms']:.0f} ms (GPU-resident {row['dgor_gpu_ms']:.0f}, encode "
                f"{row['encode_ms']:.3f} ms, FMA peak {row['fma_peak']:.1f} GFLOP/s), "
                if args.with_dgor else "") + f"PyTorch fp32 {row['fp32_ms']:.0f} ms" +
                (f", bf16 {row['bf16_ms']:.0f} ms" if "bf16_ms" in row else "") +
                (f" ({row['bf16_note']})" if "bf16_note" in row else "") +
                (f", ONNX Runtime {row['onnx_ms']:.0f} ms" if "onnx_ms" in row else ""), flush=True)
        cuda_ms = cuda_fp16_ms = None
        if cuda:
            cuda_ms = med(time_torch(model.to("cuda"), "cuda", w, h, 20, 3))
            cuda_fp16_ms = med(time_torch(model, "cuda", w, h, 20, 3, fp16=True))
            model.to("cpu")
        results.append({"width": w, "height": h, "rounds": rounds, "cuda_ms": cuda_ms,
                        "cuda_fp16_ms": cuda_fp16_ms,
                        "onnx_max_diff": onnx_diff, "load_before": load_before, "load_after": load()})

    print()
    dgor = args.with_dgor
    header = ("| size | " + ("dgor-gpu ms (end to end) | dgor-gpu GPU-resident ms | " if dgor else "")
              + "PyTorch fp32 ms | PyTorch bf16 ms | " + ("ONNX Runtime ms | " if onnx_on else "")
              + ("ratio fp32 | ratio bf16 | " if dgor else "") + ("ratio ONNX Runtime | " if dgor and onnx_on else "")
              + "rounds | load before → after |"
              + (" PyTorch CUDA fp32 ms | PyTorch CUDA fp16 autocast ms |" if cuda else ""))
    print(header)
    print("|---" * (header.count("|") - 1) + "|")
    for res in results:
        rs = res["rounds"]
        fp32 = med(x["fp32_ms"] for x in rs)
        bf = [x["bf16_ms"] for x in rs if "bf16_ms" in x]
        bf_text = f"{med(bf):.0f}" + (" (1 pass)" if any("bf16_note" in x for x in rs) else "") if bf else "—"
        line = f"| {res['width']}×{res['height']} | "
        if dgor:
            line += f"{med(x['dgor_ms'] for x in rs):.0f} | {med(x['dgor_gpu_ms'] for x in rs):.0f} | "
        line += f"{fp32:.0f} | {bf_text} | "
        if onnx_on:
            line += f"{med(x['onnx_ms'] for x in rs):.0f} | "
        if dgor:
            ratio = med(x["fp32_ms"] / x["dgor_ms"] for x in rs)
            rb = [x["bf16_ms"] / x["dgor_ms"] for x in rs if "bf16_ms" in x]
            line += f"{ratio:.2f} | " + (f"{med(rb):.2f}" if rb else "—") + " | "
            if onnx_on:
                line += f"{med(x['onnx_ms'] / x['dgor_ms'] for x in rs):.2f} | "
        line += f"{len(rs)} | {res['load_before']} → {res['load_after']} |"
        if cuda:
            line += f" {res['cuda_ms']:.2f} | {res['cuda_fp16_ms']:.2f} |"
        print(line)
    if dgor and results:
        print(f"\ndgor-gpu adapter: {results[0]['rounds'][0]['adapter']}; conv {args.conv}, "
              f"resolution divisor {args.scale}")
        for res in results:
            last = res["rounds"][-1]
            if not last.get("layers"):
                continue
            print(f"\nper layer at {res['width']}×{res['height']} (last round; GFLOP/s, fraction "
                  f"of the FMA peak {last['fma_peak']:.1f} GFLOP/s):")
            for l in last["layers"]:
                if l["macs"]:
                    print(f"  {l['name']:<16} {l['kernel']:<22} {l['ms']:>9.1f} ms {l['gflops']:>7.2f} "
                          f"GFLOP/s {100 * l['gflops'] / last['fma_peak']:>5.1f}%")
    if args.json:
        args.json.write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
