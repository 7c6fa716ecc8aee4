"""Writes the README's results table and performance table from the files under results/.

    python3 python/tools/readme_tables.py            # rewrite README.md between the markers
    python3 python/tools/readme_tables.py --check    # exit 1, with a diff, when README.md differs

No number in those two tables is typed by hand. Each table sits between a pair of marker
comments, `<!-- BEGIN results-table -->` … `<!-- END results-table -->` and the same with
`performance-table`; everything outside the markers is left alone. Standard library only.

Where the numbers come from (results/INDEX.md names each file's commit and machine):

- **Results:** the `quality/` files that INDEX.md marks `current`, one per evaluation set (the
  set from the file's `set` field, else its name's `_synthetic`, `_samples` or `_layered`),
  written by `python -m dgornet.evaluate --json` or `python -m dgornet.baselines --json`: EPE
  over all labelled pixels / over the left-right-consistent pixels, per method and set, and the
  paired bootstrap intervals of DGORNet against the fuses. Both evaluations' methods appear
  under one name (`ALIASES`).
- **Performance, CPU rows:** for each frame size, the newest `bench/bench_DATE*.json`
  (`python/bench_torch.py --with-dgor --json`) in which every round has dgor-gpu, PyTorch fp32,
  PyTorch bf16 and ONNX Runtime at that size. Medians over the rounds; in brackets the median of
  the per-round ratios, that engine's ms / dgor-gpu's end-to-end ms, as bench_torch.py prints.
- **Performance, GPU rows:** the newest `device/*.json` whose adapter is not a CPU: the
  `OUT/device-check.json` that `DIR/run.sh OUT` of scripts/device-check.sh writes. Its
  `summary` rows give, per size and precision, `dgor_ms`, `dgor_gpu_resident_ms`,
  `torch_fp32_ms` and `torch_fp16_ms`; `adapter.name`, `bundle.commit`, `host.cpu` and `tests`
  (each with `passed`) name the rest. Without such a file the table says so.
"""

from __future__ import annotations

import argparse
import difflib
import hashlib
import json
import re
import statistics
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

SETS = {
    "synthetic": "`synthetic`: held-out split of the training generator",
    "samples": "`samples`: the README sample's generator",
    "layered": "`layered`: out of family (photo layers, a real matcher)",
}
OTHER_SETS = {"independent": "`independent`: made by no training code"}
# Methods under one name whichever evaluation wrote the file: `dgornet.evaluate` (`results`
# keyed by these names' left column) or `dgornet.baselines` (format `dgornet-baselines-1`).
ALIASES = {
    "depth aligned": "aligned LS",
    "classical": "fuse LS",
    "depth aligned, robust (no mask)": "aligned robust",
    "refined (DGORNet)": "network",
}
METHODS = {
    "coarse": "coarse stereo (the input)",
    "aligned LS": "monocular depth, least-squares aligned on the consistent pixels",
    "aligned robust": "monocular depth, robustly aligned without a mask (MODEL.md §2 step 3b)",
    "aligned robust, consistent": "monocular depth, robustly aligned on the consistent pixels",
    "fuse LS": "classical fuse: consistent stereo, least-squares aligned depth elsewhere",
    "fuse robust": "fuse: consistent stereo, robustly aligned depth elsewhere",
    "fuse robust, consistent": "fuse: consistent stereo, depth robustly aligned on it elsewhere",
    "network": "**DGORNet, default weights**",
}
COMPARED = {"fuse LS": "the classical fuse", "fuse robust": "the robust fuse"}
FIRST_WEIGHTS = re.compile(r"^first weights\b")
DEFAULT_WEIGHTS = ROOT / "weights" / "dgornet-synthetic.safetensors"
NO_GPU = "no GPU run recorded yet; run the device check: see below"


class TableError(Exception):
    """A results file is missing, unindexed or unreadable; the message says which."""


def read_index(results: Path) -> dict[str, dict[str, str]]:
    """results/INDEX.md's rows: path (relative to results/) -> status, commit, machine. A
    machine named in the legend (`- **name**: description;`) is replaced by its description."""
    index, machines = {}, {}
    path = results / "INDEX.md"
    if not path.is_file():
        raise TableError(f"{path} is missing")
    for line in path.read_text(encoding="utf-8").splitlines():
        legend = re.match(r"- \*\*([\w-]+)\*\*: (.*?)[;.]?$", line.strip())
        if legend:
            machines[legend.group(1)] = legend.group(2)
            continue
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) < 4 or not cells[0].startswith("`"):
            continue
        index[cells[0].strip("`")] = {
            "status": cells[1], "commit": cells[2].strip("`"), "machine": cells[3]}
    for row in index.values():
        row["machine"] = machines.get(row["machine"], row["machine"])
    return index


def signed(x: float) -> str:
    """`x` to 3 decimals with a typographic minus, as the docs write numbers."""
    return f"{x:+.3f}".replace("-", "−")


def indexed(index: dict, rel: str) -> dict[str, str]:
    if rel not in index:
        raise TableError(f"results/{rel} has no row in results/INDEX.md (add its commit and machine)")
    return index[rel]


def fmt_size(w: int, h: int) -> str:
    return f"{w}×{h}"


def parse_size(entry: dict) -> tuple[int, int] | None:
    if "width" in entry and "height" in entry:
        return int(entry["width"]), int(entry["height"])
    size = entry.get("size")
    if isinstance(size, str) and re.fullmatch(r"\d+[x×]\d+", size):
        w, h = re.split("[x×]", size)
        return int(w), int(h)
    if isinstance(size, (list, tuple)) and len(size) == 2:
        return int(size[0]), int(size[1])
    return None


def first_key(entry: dict, *keys: str):
    for key in keys:
        if isinstance(entry.get(key), (int, float)):
            return float(entry[key])
    return None


# ---------------------------------------------------------------- results table


def set_of(rel: str, data: dict) -> str | None:
    """The evaluation set a quality file reports: its `set` field, else its file name."""
    if "ablation" in rel:
        return None
    if isinstance(data.get("set"), str):
        return data["set"]
    stem = Path(rel).stem
    return next((name for name in SETS if stem == f"results_{name}" or stem.endswith(f"_{name}")),
                None)


def canonical(data: dict, default_sha: str) -> dict:
    """One quality file as {method: (EPE all, EPE consistent)}, {compared: (diff, lo, hi)}, frames
    and the interval's unit, whichever evaluation wrote it."""
    epe, diffs = {}, {}
    for method, regions in data.get("results", {}).items():
        consistent = regions.get("consistent") or regions.get("lrc_consistent")
        if method.startswith("network:"):
            sha = method.split(":", 1)[1]
            method = "network" if sha == default_sha else f"DGORNet `{sha[:8]}…`"
        method = ALIASES.get(method, method)
        epe[method] = (regions["all"]["epe"], consistent["epe"] if consistent else None)
    if data.get("format", "").startswith("dgornet-baselines"):
        net = next((k for k in data.get("comparisons", {}) if k.endswith(default_sha)), None)
        for name, d in (data["comparisons"][net]["differences"].items() if net else ()):
            m = re.fullmatch(r"network - (.*), all", name)
            if m and m.group(1) in COMPARED:
                diffs[m.group(1)] = (d["diff"], *d["ci95"])
        unit = data.get("bootstrap", {}).get("unit", "frame")
        unit = "sequences" if unit.startswith("sequence") else "frames"
    else:
        b = data.get("bootstrap", {}).get("refined vs classical", {}).get("all")
        if b:
            diffs["fuse LS"] = tuple(b)
        unit = "frames"
    return {"epe": epe, "diffs": diffs, "frames": data.get("frames") or data.get("test_frames"),
            "unit": unit}


def results_table(results: Path, index: dict) -> str:
    files, data = {}, {}
    default_sha = (hashlib.sha256(DEFAULT_WEIGHTS.read_bytes()).hexdigest()
                   if DEFAULT_WEIGHTS.is_file() else "")
    for rel, row in index.items():
        if not rel.startswith("quality/") or not row["status"].lower().startswith("current"):
            continue
        path = results / rel
        if not path.is_file():
            raise TableError(f"results/{rel} is listed in results/INDEX.md but missing")
        raw = json.loads(path.read_text(encoding="utf-8"))
        name = set_of(rel, raw)
        if name is None:
            continue
        if name in files:
            raise TableError(f"two current quality files for `{name}`: {files[name]}, {rel}")
        files[name], data[name] = rel, canonical(raw, default_sha)
    missing = [name for name in SETS if name not in files]
    if missing:
        raise TableError(f"results/INDEX.md marks no current quality file for {', '.join(missing)}")
    sets = list(SETS) + [name for name in files if name not in SETS]

    methods: list[str] = []
    for name in sets:
        methods += [m for m in data[name]["epe"] if m not in methods]
    order = [m for m in METHODS if m in methods] + [m for m in methods if m not in METHODS]
    lines = ["| method | " + " | ".join(SETS.get(n) or OTHER_SETS.get(n, f"`{n}`") for n in sets)
             + " |",
             "|---" * (len(sets) + 1) + "|"]
    for method in order:
        label = METHODS.get(method) or (
            "the first weights (no depth alignment)" if FIRST_WEIGHTS.match(method) else method)
        cells = []
        for name in sets:
            pair = data[name]["epe"].get(method)
            if pair is None:
                cells.append("—")
                continue
            text = f"{pair[0]:.3f} / " + ("—" if pair[1] is None else f"{pair[1]:.3f}")
            cells.append(f"**{text}**" if label.startswith("**") else text)
        lines.append(f"| {label} | " + " | ".join(cells) + " |")

    notes = []
    for compared, words in COMPARED.items():
        per_set = [f"`{n}` {signed(d[0])} [{signed(d[1])}, {signed(d[2])}]"
                   for n in sets if (d := data[n]["diffs"].get(compared))]
        if per_set:
            units = sorted({data[n]["unit"] for n in sets if compared in data[n]["diffs"]})
            notes.append(f"DGORNet − {words}, EPE all, 95 % paired bootstrap over "
                         f"{' or '.join(units)}: " + ", ".join(per_set) + " px.")
    frames = " / ".join(str(data[n]["frames"] or "?") for n in sets)
    commits = sorted({indexed(index, files[n])["commit"] for n in sets})
    lines.append("")
    lines.append(
        "EPE in px: all labelled pixels / the left-right-consistent pixels (\"no harm\"); "
        f"{frames} frames. " + " ".join(notes) + " Source: "
        + ", ".join(f"`results/{files[n]}`" for n in sets)
        + " (commit " + ", ".join(f"`{c}`" for c in commits) + ").")
    return "\n".join(lines)


# ---------------------------------------------------------------- performance table

CPU_ENGINES = [
    ("dgor_ms", "**dgor-gpu** on lavapipe, end to end"),
    ("dgor_gpu_ms", "dgor-gpu on lavapipe, GPU-resident"),
    ("fp32_ms", "PyTorch fp32"),
    ("bf16_ms", "PyTorch bf16 autocast"),
    ("onnx_ms", "ONNX Runtime"),
]
NEEDED = ("dgor_ms", "dgor_gpu_ms", "fp32_ms", "bf16_ms", "onnx_ms")


def bench_key(path: Path):
    m = re.match(r"bench_(\d{4}-\d{2}-\d{2})([a-z]?)", path.name)
    return (m.group(1), m.group(2)) if m else ("", path.name)


def cpu_columns(results: Path, index: dict) -> dict[tuple[int, int], dict]:
    """Per size: the newest bench file's entry with all four engines in every round."""
    chosen: dict[tuple[int, int], dict] = {}
    files = sorted((results / "bench").glob("bench_*.json"), key=bench_key, reverse=True)
    for path in files:
        rel = f"bench/{path.name}"
        for entry in json.loads(path.read_text(encoding="utf-8")):
            size = (entry["width"], entry["height"])
            rounds = entry.get("rounds") or []
            if size in chosen or not rounds:
                continue
            if all(all(k in r for k in NEEDED) and "bf16_note" not in r for r in rounds):
                meta = indexed(index, rel)
                chosen[size] = {"file": rel, "rounds": rounds, "meta": meta,
                                "adapter": rounds[0].get("adapter", "?")}
    if not chosen:
        raise TableError("no bench file under results/bench/ has dgor-gpu, PyTorch fp32, bf16 "
                         "and ONNX Runtime in every round")
    return chosen


def device_report(results: Path, index: dict) -> dict | None:
    """The newest device-check JSON under results/device/ whose adapter is not a CPU (the dry run
    on lavapipe writes the same file), reduced to what the table shows."""
    paths = sorted((results / "device").glob("*.json")) if (results / "device").is_dir() else []
    for path in reversed(paths):
        d = json.loads(path.read_text(encoding="utf-8"))
        adapter = d.get("adapter")
        if isinstance(adapter, dict):
            if str(adapter.get("device_type", "")).lower() == "cpu":
                continue
            adapter = adapter.get("name") or json.dumps(adapter)
        rel = f"device/{path.name}"
        meta = index.get(rel, {})
        bundle = d.get("bundle") if isinstance(d.get("bundle"), dict) else {}
        host = d.get("host") if isinstance(d.get("host"), dict) else {}
        report = {
            "file": rel,
            "adapter": adapter or "?",
            "commit": str(d.get("commit") or bundle.get("commit") or meta.get("commit") or "?")[:7],
            "machine": d.get("machine") or host.get("cpu") or meta.get("machine") or "?",
            "dgor": {}, "torch": {},
        }
        # device_check.py's `summary` rows first, then looser lists of the same facts.
        for entry in (d.get("summary") or []) + (d.get("bench") or []):
            size = parse_size(entry)
            ms = first_key(entry, "dgor_ms", "median_ms", "end_to_end_ms", "ms")
            if size is None or ms is None or entry.get("args"):
                continue
            precision = str(entry.get("precision") or "f32")
            report["dgor"].setdefault(precision, {}).setdefault(size, {
                "ms": ms,
                "gpu_ms": first_key(entry, "dgor_gpu_resident_ms", "gpu_resident_ms",
                                    "dgor_gpu_ms", "gpu_frame_ms")})
            for key, names in (("fp32", ("torch_fp32_ms", "cuda_fp32_ms")),
                               ("fp16", ("torch_fp16_ms", "cuda_fp16_ms", "autocast_fp16_ms"))):
                value = first_key(entry, *names)
                if value is not None:
                    report["torch"].setdefault(size, {})[key] = value
                    ratio = first_key(entry, f"ratio_torch_{key}")
                    if ratio is not None:
                        report["torch"][size][f"{key}_ratio"] = ratio
        for entry in d.get("torch") if isinstance(d.get("torch"), list) else []:
            size = parse_size(entry)
            if size is not None:
                for key in ("fp32", "fp16"):
                    value = first_key(entry, f"{key}_ms", f"cuda_{key}_ms")
                    if value is not None:
                        report["torch"].setdefault(size, {}).setdefault(key, value)
        tests = d.get("tests") or []
        passed = sum(1 for t in tests if isinstance(t, dict) and t.get("passed") is True)
        report["tests"] = (passed, len(tests))
        return report
    return None


def performance_table(results: Path, index: dict) -> str:
    med = statistics.median
    cpu = cpu_columns(results, index)
    gpu = device_report(results, index)
    sizes = set(cpu)
    if gpu:
        for per_size in gpu["dgor"].values():
            sizes |= set(per_size)
        sizes |= set(gpu["torch"])
    sizes = sorted(sizes, key=lambda s: (s[0] * s[1], s))
    lines = ["| engine | " + " | ".join(fmt_size(*s) for s in sizes) + " |",
             "|---" * (len(sizes) + 1) + "|"]
    for key, label in CPU_ENGINES:
        cells = []
        for size in sizes:
            col = cpu.get(size)
            if col is None:
                cells.append("—")
                continue
            rounds = col["rounds"]
            ms = med(r[key] for r in rounds)
            if key in ("dgor_ms", "dgor_gpu_ms"):
                text = f"{ms:.0f}"
                cells.append(f"**{text}**" if key == "dgor_ms" else text)
            else:
                ratio = med(r[key] / r["dgor_ms"] for r in rounds)
                cells.append(f"{ms:.0f} ({ratio:.2f})")
        lines.append(f"| {label} | " + " | ".join(cells) + " |")

    if gpu is None:
        lines.append(f"| GPU | {NO_GPU} |" + " |" * (len(sizes) - 1))
    else:
        def cell(value):
            return "—" if value is None else f"{value:.1f}"

        for precision, per_size in sorted(gpu["dgor"].items()):
            lines.append(f"| **dgor-gpu** on {gpu['adapter']}, {precision}, end to end | "
                         + " | ".join(cell(per_size.get(s, {}).get("ms")) for s in sizes) + " |")
            if any(v.get("gpu_ms") is not None for v in per_size.values()):
                lines.append(f"| dgor-gpu on {gpu['adapter']}, {precision}, GPU-resident | "
                             + " | ".join(cell(per_size.get(s, {}).get("gpu_ms")) for s in sizes)
                             + " |")
        def torch_cell(size, key):
            entry = gpu["torch"].get(size, {})
            ratio = entry.get(f"{key}_ratio")
            return cell(entry.get(key)) + ("" if ratio is None else f" ({ratio:.2f})")

        for key, label in (("fp32", "PyTorch CUDA fp32"), ("fp16", "PyTorch CUDA fp16 autocast")):
            if any(v.get(key) is not None for v in gpu["torch"].values()):
                lines.append(f"| {label} | " + " | ".join(torch_cell(s, key) for s in sizes) + " |")

    by_file: dict[str, list[tuple[int, int]]] = {}
    for size in sorted(cpu, key=lambda s: s[0] * s[1]):
        by_file.setdefault(cpu[size]["file"], []).append(size)
    machines = sorted({cpu[s]["meta"]["machine"] for s in cpu})
    sources = []
    for rel, file_sizes in by_file.items():
        col = cpu[file_sizes[0]]
        where = "" if len(machines) == 1 else f", {col['meta']['machine']}"
        sources.append(
            f"{', '.join(fmt_size(*s) for s in file_sizes)} from `results/{rel}` "
            f"({len(col['rounds'])} rounds, engine `{col['meta']['commit']}`{where})")
    adapters = sorted({cpu[s]["adapter"] for s in cpu})
    lines.append("")
    lines.append(
        "ms per frame, medians over interleaved rounds; in brackets the median over the rounds of "
        "that engine's ms / dgor-gpu's end-to-end ms (above 1: dgor-gpu is faster). CPU rows: "
        + (f"{machines[0]}; " if len(machines) == 1 else "")
        + "2 threads each; dgor-gpu on " + " and ".join(f"\"{a}\"" for a in adapters) + "; "
        + "; ".join(sources) + ".")
    if gpu is not None:
        passed, total = gpu["tests"]
        lines.append(
            f"GPU rows from `results/{gpu['file']}` (engine `{gpu['commit']}`, machine "
            f"{gpu['machine']}); golden-fixture tests there: {passed} of {total} passed.")
    return "\n".join(lines)


# ---------------------------------------------------------------- README


def replace_block(text: str, name: str, body: str) -> str:
    pattern = re.compile(
        rf"(<!-- BEGIN {name}[^>]*-->\n)(.*?)(<!-- END {name} -->)", re.DOTALL)
    if not pattern.search(text):
        raise TableError(f"README has no <!-- BEGIN {name} --> … <!-- END {name} --> markers")
    return pattern.sub(lambda m: m.group(1) + body + "\n" + m.group(3), text, count=1)


def render(readme_text: str, results: Path) -> str:
    index = read_index(results)
    text = replace_block(readme_text, "results-table", results_table(results, index))
    return replace_block(text, "performance-table", performance_table(results, index))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true",
                    help="exit 1 and print a diff if the README's tables differ from the files")
    ap.add_argument("--readme", type=Path, default=ROOT / "README.md")
    ap.add_argument("--results", type=Path, default=ROOT / "results")
    args = ap.parse_args(argv)
    current = args.readme.read_text(encoding="utf-8")
    try:
        wanted = render(current, args.results)
    except TableError as e:
        print(f"readme_tables: {e}", file=sys.stderr)
        return 2
    if args.check:
        if wanted != current:
            sys.stdout.writelines(difflib.unified_diff(
                current.splitlines(True), wanted.splitlines(True),
                str(args.readme), "generated from results/"))
            print(f"readme_tables: {args.readme} differs from results/; run "
                  "`python3 python/tools/readme_tables.py`", file=sys.stderr)
            return 1
        return 0
    if wanted != current:
        args.readme.write_text(wanted, encoding="utf-8")
        print(f"readme_tables: wrote {args.readme}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
