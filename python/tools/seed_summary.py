"""Mean ± sd over training seeds: the `dgornet.baselines` JSON of each evaluation set, run with
several checkpoints of one recipe (`RECIPE=seeds python/train_synthetic.sh`), summarised per set
and region (all, consistent, failed) with the issue-34 floors per seed.

    python3 python/tools/seed_summary.py DIR/baselines_synthetic.json DIR/baselines_samples.json \
        ... [--json OUT] [--markdown OUT.md]

For each set: the baselines (`coarse`, `fuse robust`, `aligned LS` — the same for every seed),
and over the checkpoints the network's EPE mean ± sd (sample sd, n − 1) and range, the no-harm
ratio (consistent pixels, network / coarse) and the failed-pixel ratio (network / `aligned LS`),
and how many seeds meet each floor. Standard library only.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path

REGIONS = ("all", "consistent", "failed")
BASELINES = ("coarse", "fuse robust", "aligned LS")
FLOORS = ("below_fuse_robust", "no_harm", "failed_fill")


def mean_sd(values: list[float]) -> dict:
    return {
        "mean": statistics.fmean(values),
        "sd": statistics.stdev(values) if len(values) > 1 else 0.0,
        "min": min(values),
        "max": max(values),
        "n": len(values),
    }


def summarise(record: dict) -> dict:
    nets = [m for m in record["methods"] if m.startswith("network:")]
    names = {w["key"]: Path(w["path"]).name for w in record["weights"]}
    results = record["results"]
    out = {
        "set": record["set"],
        "frames": record["frames"],
        "sequences": record["sequences"],
        "checkpoints": [{"key": k, "file": names.get(k, k)} for k in nets],
        "baselines": {b: {r: results[b][r]["epe"] for r in REGIONS} for b in BASELINES},
        "network": {r: mean_sd([results[k][r]["epe"] for k in nets]) for r in REGIONS},
        "no_harm_ratio": mean_sd([record["comparisons"][k]["no_harm_ratio"]["ratio"] for k in nets]),
        "failed_vs_aligned_ls_ratio": mean_sd(
            [record["comparisons"][k]["failed_vs_aligned_ls_ratio"]["ratio"] for k in nets]),
        "floors_met": {f: sum(bool(record["comparisons"][k]["floors"][f]) for k in nets)
                       for f in FLOORS},
        "per_checkpoint": {names.get(k, k): {r: results[k][r]["epe"] for r in REGIONS}
                           for k in nets},
    }
    return out


def markdown(summaries: list[dict]) -> str:
    n = summaries[0]["network"]["all"]["n"]
    seeds = "1 seed" if n == 1 else f"{n} seeds"
    lines = [f"| set | coarse | fuse robust | aligned LS (failed) | network, {seeds}: all | "
             "consistent | failed | no-harm ratio | failed / aligned LS | floors met (fuse, "
             "no harm, fill) |", "|---|---|---|---|---|---|---|---|---|---|"]
    for s in summaries:
        b, net = s["baselines"], s["network"]
        f = s["floors_met"]
        pm = lambda d: f"{d['mean']:.3f} ± {d['sd']:.3f}"  # noqa: E731
        lines.append(
            f"| `{s['set']}` | {b['coarse']['all']:.3f} | {b['fuse robust']['all']:.3f} | "
            f"{b['aligned LS']['failed']:.3f} | {pm(net['all'])} | {pm(net['consistent'])} | "
            f"{pm(net['failed'])} | {pm(s['no_harm_ratio'])} | "
            f"{pm(s['failed_vs_aligned_ls_ratio'])} | {f['below_fuse_robust']}/{n}, "
            f"{f['no_harm']}/{n}, {f['failed_fill']}/{n} |")
    return "\n".join(lines) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("files", nargs="+", help="dgornet.baselines JSON files, one per set")
    ap.add_argument("--json")
    ap.add_argument("--markdown")
    a = ap.parse_args()
    summaries = [summarise(json.loads(Path(f).read_text())) for f in a.files]
    text = markdown(summaries)
    print(text)
    if a.json:
        Path(a.json).write_text(json.dumps({"format": "dgornet-seed-summary-1",
                                            "sets": summaries}, indent=1) + "\n")
    if a.markdown:
        Path(a.markdown).write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
