"""Time the PyTorch reference (python/dgornet/model.py) next to dgor-gpu, at the same sizes.

    /opt/dgorpy/bin/python python/bench_torch.py                       # PyTorch only
    /opt/dgorpy/bin/python python/bench_torch.py --with-dgor           # both, one run

PyTorch runs `DGORNet.forward_canvas` (network + fusion on the padded canvas, eval mode,
float32, inference_mode) on the CPU with `--threads` threads (default 2) and on CUDA when
present. With `--with-dgor`, each size first runs dgor-gpu's measurement
(`cargo test --release --test perf_report -- --ignored`, lavapipe by default through
`LP_NUM_THREADS=--threads`) for every `--variants` entry and then PyTorch, so all see the same
machine load, and the script prints size × (dgor-gpu ms, PyTorch CPU ms, ratio = PyTorch /
dgor-gpu; above 1 means dgor-gpu is faster).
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


def time_torch(model, device: str, width: int, height: int, repeats: int, warmup: int) -> list[float]:
    import torch

    hp, wp = 4 * -(-height // 4), 4 * -(-width // 4)
    n = model.position_channels_per_axis
    gen = torch.Generator().manual_seed(0)

    def t(c):
        return torch.rand(1, c, hp, wp, generator=gen).to(device)

    x, pos, d, s = t(3), t(2 * n), t(1) + 0.5, t(1) + 0.5
    times = []
    with torch.inference_mode():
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


def run_dgor(width: int, height: int, frames: int, threads: int, conv: str, scale: int,
             layers: bool) -> dict:
    with tempfile.NamedTemporaryFile(suffix=".jsonl", delete=False) as f:
        out = Path(f.name)
    env = dict(os.environ)
    env.update(
        DGOR_BENCH_SIZES=f"{width}x{height}",
        DGOR_BENCH_FRAMES=str(frames),
        DGOR_BENCH_JSON=str(out),
        DGOR_CONV=conv,
        DGOR_SCALE=str(scale),
        DGOR_BENCH_LAYERS="1" if layers else "0",
    )
    env.setdefault("LP_NUM_THREADS", str(threads))
    cmd = ["cargo", "test", "--release", "--test", "perf_report", "--", "--ignored", "--nocapture"]
    proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
    sys.stderr.write(proc.stderr[-6000:])
    if proc.returncode != 0:
        raise SystemExit(f"dgor-gpu measurement failed ({proc.returncode})")
    lines = out.read_text().splitlines()
    out.unlink()
    return json.loads(lines[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default="320x256,640x512,1280x1024")
    ap.add_argument("--threads", type=int, default=2, help="PyTorch CPU threads (and LP_NUM_THREADS)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--warmup", type=int, default=1)
    ap.add_argument("--with-dgor", action="store_true", help="also run dgor-gpu per size")
    ap.add_argument("--dgor-frames", type=int, default=3)
    ap.add_argument("--variants", default="auto:1",
                    help="dgor-gpu variants CONV:SCALE, comma-separated (CONV auto|direct|tiled|winograd, "
                         "SCALE 1|2); the first is the one the ratio column uses")
    ap.add_argument("--no-cuda", action="store_true")
    ap.add_argument("--layer-sizes", default="320x256,640x512",
                    help="sizes at which dgor-gpu also times each layer (one extra frame)")
    args = ap.parse_args()

    import torch
    from dgornet.model import DGORNet

    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    model = DGORNet().eval()
    cuda = torch.cuda.is_available() and not args.no_cuda
    print(f"torch {torch.__version__}, CPU threads {torch.get_num_threads()}, CUDA {'yes: ' + torch.cuda.get_device_name() if cuda else 'no'}")
    try:
        print("load average:", " ".join(f"{v:.2f}" for v in os.getloadavg()))
    except OSError:
        pass

    rows = []
    for size in args.sizes.split(","):
        w, h = parse_size(size)
        layers = size in args.layer_sizes.split(",")
        variants = {}
        if args.with_dgor:
            for v in args.variants.split(","):
                conv, scale = v.split(":")
                variants[v] = run_dgor(w, h, args.dgor_frames, args.threads, conv, int(scale),
                                       layers and not variants)
        dgor = next(iter(variants.values()), None)
        cpu_ms = statistics.median(time_torch(model, "cpu", w, h, args.repeats, args.warmup))
        cuda_ms = None
        if cuda:
            cuda_ms = statistics.median(time_torch(model.to("cuda"), "cuda", w, h, 20, 3))
            model.to("cpu")
        rows.append((w, h, dgor, cpu_ms, cuda_ms, variants))
        print(f"{w}x{h}: PyTorch CPU {cpu_ms:.1f} ms" + (f", CUDA {cuda_ms:.2f} ms" if cuda_ms else "")
              + "".join(f", dgor-gpu {k} {v['median_ms']:.1f} ms (GPU-resident {v['gpu_frame_ms']:.1f} ms,"
                        f" FMA peak then {v['fma_peak_gflops']:.1f} GFLOP/s)" for k, v in variants.items()),
              flush=True)

    print()
    names = list(rows[0][5]) if rows else []
    header = "| size | " + "".join(f"dgor-gpu {n} ms | " for n in names) + "PyTorch CPU ms | " + \
        "".join(f"ratio {n} (PyTorch / dgor) | " for n in names)
    if cuda:
        header += "PyTorch CUDA ms |"
    print(header.rstrip())
    print("|" + "---|" * (header.count("|") - 1))
    for w, h, dgor, cpu_ms, cuda_ms, variants in rows:
        line = f"| {w}×{h} | " + "".join(f"{v['median_ms']:.1f} | " for v in variants.values())
        line += f"{cpu_ms:.1f} | " + "".join(f"{cpu_ms / v['median_ms']:.3f} | " for v in variants.values())
        if cuda:
            line += f"{cuda_ms:.2f} |"
        print(line.rstrip())
    if rows and rows[0][2]:
        d = rows[0][2]
        print(f"\ndgor-gpu adapter: {d['adapter']}; first variant: conv {d['conv']}, "
              f"half resolution {d['half_resolution']}")
        for w, h, dgor, _, _, _ in rows:
            print(f"\nper layer at {w}×{h} (GFLOP/s, fraction of FMA peak):")
            if not dgor["layers"]:
                continue
            for l in dgor["layers"]:
                if l["macs"]:
                    print(f"  {l['name']:<14} {l['kernel']:<22} {l['ms']:>10.1f} ms {l['gflops']:>7.2f} GFLOP/s "
                          f"{100 * l['gflops'] / dgor['fma_peak_gflops']:>5.1f}% of {dgor['fma_peak_gflops']:.1f}")


if __name__ == "__main__":
    main()
