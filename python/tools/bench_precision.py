"""f16 against f32 on one adapter: `dgor-gpu bench --json` of each configuration in interleaved
rounds (A B C, A B C, …), so that drifting load hits every configuration alike.

    python3 python/tools/bench_precision.py --cli target/release/dgor-gpu --size 640x512 \
        --rounds 5 --json results/bench/precision_DATE.json \
        --config f32:auto --config f16:auto --config f16:cooperative:8

A configuration is `PRECISION:CONV[:TILE]` (`dgor-gpu bench --precision`, `--conv`,
`--cooperative-tile`). The CLI can be wrapped (`--wrap scripts/in-mesa26.sh` runs it on Mesa 26
lavapipe). Each round records every configuration's median end-to-end and GPU-resident frame
times over `--frames` frames and the 1-minute load average before it; the summary gives the
median over rounds of each, and each configuration's ratio to the first, paired by round. The JSON
is rewritten after every round. Standard library only.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time


def bench(cmd_prefix: list[str], size: str, frames: int, config: str) -> dict:
    parts = config.split(":")
    precision, conv = parts[0], parts[1]
    cmd = cmd_prefix + ["bench", "--json", "--no-layers", "--size", size,
                        "--frames", str(frames), "--precision", precision, "--conv", conv]
    if len(parts) > 2:
        cmd += ["--cooperative-tile", parts[2]]
    load = os.getloadavg()[0]
    started = time.time()
    r = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{r.stderr[-2000:]}")
    report = json.loads(r.stdout)
    return {
        "config": config,
        "load_1min_before": load,
        "wall_s": time.time() - started,
        "median_ms": report["median_ms"],
        "gpu_frame_ms": report["gpu_frame_ms"],
        "frame_ms": report["frame_ms"],
        "precision_ran": report["precision"],
        "precision_fallback": report.get("precision_fallback"),
        "conv_ran": report["conv"],
        "adapter": report["adapter"],
    }


def summarise(rounds: list, configs: list[str]) -> list[dict]:
    summary = []
    for i, config in enumerate(configs):
        runs = [row[i] for row in rounds]
        ratio = [row[i]["median_ms"] / row[0]["median_ms"] for row in rounds]
        summary.append({
            "config": config,
            "ran": f"{runs[0]['precision_ran']} {runs[0]['conv_ran']}",
            "precision_fallback": runs[0]["precision_fallback"],
            "median_ms": statistics.median(e["median_ms"] for e in runs),
            "gpu_frame_ms": statistics.median(e["gpu_frame_ms"] for e in runs),
            "ratio_to_first": statistics.median(ratio),
            "ratio_range": [min(ratio), max(ratio)],
        })
    return summary


def write(path: str, args, rounds: list, summary: list) -> None:
    out = {
        "tool": "python/tools/bench_precision.py",
        "size": args.size,
        "frames": args.frames,
        "rounds_planned": args.rounds,
        "rounds": rounds,
        "summary": summary,
        "adapter": rounds[0][0]["adapter"],
        "machine": {"cpu": platform.processor() or platform.machine(), "cpus": os.cpu_count()},
        "env": {k: v for k, v in os.environ.items() if k.startswith(("LP_", "GALLIUM_", "DGOR_"))},
    }
    with open(path, "w") as f:
        json.dump(out, f, indent=1)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cli", required=True, help="the dgor-gpu binary")
    ap.add_argument("--wrap", help="a command to run the CLI through (e.g. scripts/in-mesa26.sh)")
    ap.add_argument("--size", default="640x512")
    ap.add_argument("--frames", type=int, default=3)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--config", action="append", required=True,
                    help="PRECISION:CONV[:TILE], repeated; the first is the baseline")
    ap.add_argument("--json", help="write every round and the summary here")
    args = ap.parse_args()
    prefix = ([args.wrap] if args.wrap else []) + [args.cli]
    rounds = []
    for r in range(args.rounds):
        row = [bench(prefix, args.size, args.frames, c) for c in args.config]
        rounds.append(row)
        print(f"round {r + 1}: " + ", ".join(
            f"{e['config']} {e['median_ms']:.0f} ms (GPU-resident {e['gpu_frame_ms']:.0f}, "
            f"load {e['load_1min_before']:.1f})" for e in row), flush=True)
        if args.json:
            # Written after every round, so a run stopped early keeps what it measured.
            write(args.json, args, rounds, summarise(rounds, args.config))
    summary = summarise(rounds, args.config)
    for s in summary:
        print(f"{s['config']} ({s['ran']}): median {s['median_ms']:.0f} ms, GPU-resident "
              f"{s['gpu_frame_ms']:.0f} ms, {s['ratio_to_first']:.3f}× the first "
              f"({s['ratio_range'][0]:.3f}–{s['ratio_range'][1]:.3f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
