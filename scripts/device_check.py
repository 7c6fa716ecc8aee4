"""The device check's runner (scripts/device-check.sh packs it as DIR/device_check.py).

    DIR/run.sh OUT        writes OUT/device-check.json and prints a summary

Runs from the bundle alone: bin/ (the CLI and the GPU test binaries), fixtures/ (the golden
fixtures), python/ (the PyTorch reference and python/bench_torch.py). Standard library only;
PyTorch is used where it can be imported. Every step is bounded in time and recorded with its
result, so that a failing test or a missing PyTorch still leaves a complete JSON.
"""

from __future__ import annotations

import json
import os
import platform
import re
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
BIN = HERE / "bin"
SIZES = ((640, 512), (1280, 1024), (1920, 1080))
# Whole test binaries on a GPU; on a CPU adapter only the golden-fixture and subgroup tests.
# coop_conv is the cooperative-matrix kernel against f64 (it skips, and says why, where the
# adapter offers no cooperative matrices or the device was created without them);
# precision_f16 every f16 plan variant (the cooperative ones where the device has them) against
# the golden fixtures and the CPU reference, with docs/MODEL.md §8's f16 tolerance.
GPU_TESTS = ("variants", "golden_gpu", "subgroups", "gpu_vs_cpu", "coop_conv", "precision_f16")
CPU_TESTS = (("variants", "every_variant_matches_golden_fixtures"),
             ("golden_gpu", "gpu_matches_golden_fixtures"),
             ("subgroups", None),
             ("coop_conv", None),
             ("precision_f16", "f16_matches_golden_fixtures_within_its_tolerance"))
TEST_TIMEOUT_S = 240
BENCH_TIMEOUT_S = 180


def log(text: str) -> None:
    print(f"device-check: {text}", file=sys.stderr, flush=True)


def load() -> list[float] | None:
    try:
        return [round(v, 2) for v in os.getloadavg()]
    except OSError:
        return None


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def run(cmd: list[str], timeout: float, env: dict | None = None) -> dict:
    """Runs `cmd`; its exit code, seconds, stdout and stderr (or that it timed out)."""
    start = time.perf_counter()
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout,
                           env={**os.environ, **(env or {})})
        rc, out, err = p.returncode, p.stdout, p.stderr
    except subprocess.TimeoutExpired as e:
        rc = "timeout"
        out = e.stdout.decode(errors="replace") if isinstance(e.stdout, bytes) else (e.stdout or "")
        err = e.stderr.decode(errors="replace") if isinstance(e.stderr, bytes) else (e.stderr or "")
    except OSError as e:
        rc, out, err = "not run", "", str(e)
    return {"cmd": [Path(cmd[0]).name] + cmd[1:], "rc": rc,
            "seconds": round(time.perf_counter() - start, 2), "stdout": out, "stderr": err}


def devices() -> list[dict]:
    r = run([str(BIN / "dgor-gpu"), "devices", "--json"], 60)
    if r["rc"] != 0:
        log(f"dgor-gpu devices failed ({r['rc']}): {r['stderr'].strip()[-500:]}")
        return []
    return json.loads(r["stdout"])


TEST_LINE = re.compile(r"^test (\S+) \.\.\. (ok|FAILED|ignored)", re.M)


def test_run(binary: str, name: str | None) -> dict:
    """One test binary (or one exact test of it), with each test's result and the lines the
    tests report (the measured errors against the fixtures)."""
    cmd = [str(BIN / binary), "--test-threads=1"]
    if binary == "coop_conv":
        # Its errors (or why it skipped) are printed by the tests themselves, not by a helper
        # that bypasses libtest's capture.
        cmd.append("--nocapture")
    if name:
        cmd += ["--exact", name]
    r = run(cmd, TEST_TIMEOUT_S, {"DGOR_REQUIRE_GPU": "1", "DGOR_FIXTURES_DIR": str(HERE / "fixtures")})
    results = {m.group(1): m.group(2) for m in TEST_LINE.finditer(r["stdout"])}
    reports = [line for line in r["stderr"].splitlines()
               if "golden" in line or "subgroup" in line or "GPU tests on adapter" in line
               or " f16 " in line or "not tested" in line
               or line.startswith(("edge ", "skipped:"))]
    passed = r["rc"] == 0 and bool(results) and all(v != "FAILED" for v in results.values())
    entry = {"binary": binary, "filter": name, "passed": passed, "rc": r["rc"],
             "seconds": r["seconds"], "tests": results, "reports": reports}
    if not passed:
        entry["output_tail"] = (r["stdout"] + r["stderr"])[-4000:]
    log(f"{binary}{' ' + name if name else ''}: {'passed' if passed else 'FAILED'} "
        f"({len(results)} tests, {r['seconds']:.0f} s)")
    return entry


def precisions() -> list[str] | None:
    """The precisions this build's `dgor-gpu bench --precision` offers; None where the build
    has no such option (f32 only)."""
    # The short help keeps each option and its values on one line (the long help lists the
    # values with their descriptions instead).
    r = run([str(BIN / "dgor-gpu"), "bench", "-h"], 30)
    m = re.search(r"--precision <[^>]*>[^\n]*\[possible values: ([^\]]+)\]", r["stdout"])
    return [v.strip() for v in m.group(1).split(",")] if m else None


def bench(width: int, height: int, precision: str, frames: int, layers: bool,
          extra: list[str] | None = None, runs_drm: bool = True) -> dict:
    """One `dgor-gpu bench --json`. `runs_drm`: with `--run-constant-drm`, the same network
    PyTorch runs (the built-in weights' DRM is constant, which the engine otherwise skips)."""
    cmd = [str(BIN / "dgor-gpu"), "bench", "--size", f"{width}x{height}",
           "--frames", str(frames), "--json"] + (extra or [])
    if runs_drm:
        cmd.append("--run-constant-drm")
    if PRECISION_FLAG:
        cmd += ["--precision", precision]
    if not layers:
        cmd.append("--no-layers")
    r = run(cmd, BENCH_TIMEOUT_S)
    entry = {"width": width, "height": height, "precision": precision, "args": extra or [],
             "runs_drm": runs_drm, "rc": r["rc"], "seconds": r["seconds"]}
    if r["rc"] == 0:
        entry["report"] = json.loads(r["stdout"])
        log(f"dgor-gpu {width}x{height} {precision} {' '.join(extra or [])}: median "
            f"{entry['report']['median_ms']:.2f} ms, GPU-resident {entry['report']['gpu_frame_ms']:.2f} ms")
    else:
        entry["error"] = (r["stderr"] or r["stdout"])[-2000:]
        log(f"dgor-gpu bench {width}x{height} {precision} failed: {entry['error'].strip()[-300:]}")
    return entry


# Set in main: whether `dgor-gpu bench` takes `--precision`.
PRECISION_FLAG = False


class Torch:
    """PyTorch's timings of the same network (python/bench_torch.py), where importable."""

    def __init__(self) -> None:
        self.error = None
        self.version = None
        self.device = None
        try:
            sys.path.insert(0, str(HERE / "python"))
            import torch

            import bench_torch
            from dgornet.model import DGORNet

            torch.manual_seed(0)
            self.torch, self.bench = torch, bench_torch
            self.model = DGORNet().eval()
            self.version = torch.__version__
            if torch.cuda.is_available():
                self.device = "cuda"
                self.device_name = torch.cuda.get_device_name()
                self.model = self.model.to("cuda")
            else:
                self.device = "cpu"
                self.device_name = cpu_model()
                torch.set_num_threads(min(os.cpu_count() or 1, 16))
        except Exception as e:  # noqa: BLE001 — any import failure means "no PyTorch here"
            self.error = f"{type(e).__name__}: {e}"

    def time(self, width: int, height: int, fp16: bool, repeats: int, warmup: int) -> float:
        times = self.bench.time_torch(self.model, self.device, width, height, repeats, warmup,
                                      fp16=fp16)
        return statistics.median(times)


def summarise(bench_runs: list[dict], torch_runs: list[dict]) -> list[dict]:
    """Per size and precision: medians over rounds, PyTorch's medians, and the median of the
    per-round ratios (PyTorch ms / dgor-gpu ms, paired by round). Failed runs are left out."""
    rows = []
    headline = [b for b in bench_runs
                if not b["args"] and b.get("runs_drm", True) and "report" in b]
    for w, h, p in sorted({(b["width"], b["height"], b["precision"]) for b in headline}):
        ours = {b.get("round", i): b["report"] for i, b in enumerate(headline)
                if (b["width"], b["height"], b["precision"]) == (w, h, p)}
        row = {"width": w, "height": h, "precision": p, "rounds": len(ours),
               "dgor_ms": statistics.median(r["median_ms"] for r in ours.values()),
               "dgor_gpu_resident_ms": statistics.median(r["gpu_frame_ms"] for r in ours.values()),
               "conv": next(iter(ours.values()))["conv"],
               "adapter": next(iter(ours.values()))["adapter"]}
        for engine in ("fp32", "fp16 autocast"):
            theirs = {x.get("round", i): x["ms"] for i, x in enumerate(torch_runs)
                      if (x["width"], x["height"], x["engine"]) == (w, h, engine) and "ms" in x}
            if not theirs:
                continue
            key = engine.split()[0]
            row[f"torch_{key}_ms"] = statistics.median(theirs.values())
            ratios = [ms / ours[r]["median_ms"] for r, ms in theirs.items() if r in ours]
            if ratios:
                row[f"ratio_torch_{key}"] = statistics.median(ratios)
        rows.append(row)
    return rows


def main() -> int:
    if len(sys.argv) != 2 or sys.argv[1].startswith("-"):
        print("usage: run.sh OUT   (writes OUT/device-check.json)", file=sys.stderr)
        return 2
    out = Path(sys.argv[1])
    out.mkdir(parents=True, exist_ok=True)
    started = time.time()
    bundle = json.loads((HERE / "bundle.json").read_text())
    result = {"schema": 1, "bundle": bundle,
              "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(started)),
              "host": {"cpu": cpu_model(), "cpus": os.cpu_count(), "platform": platform.platform(),
                       "load_before": load()}}
    adapters = devices()
    picked = next((a for a in adapters if a.get("picked")), None)
    result["adapters"] = adapters
    result["adapter"] = picked
    if picked is None:
        log("no Vulkan adapter: nothing to check")
    else:
        log(f"adapter: {picked['name']} ({picked['device_type']}, {picked['driver_info']}); "
            f"subgroups {picked['subgroup_min_size']}–{picked['subgroup_max_size']}; cooperative "
            f"matrices: {', '.join(picked['cooperative_matrix_shapes']) or 'none'}")
    cpu_adapter = picked is None or picked["device_type"] == "Cpu"

    plan = [(t, None) for t in GPU_TESTS] if not cpu_adapter else list(CPU_TESTS)
    result["tests"] = [test_run(binary, name) for binary, name in plan] if picked else []

    global PRECISION_FLAG
    offered = precisions()
    PRECISION_FLAG = offered is not None
    precision_list = offered or ["f32"]
    rounds = int(os.environ.get("DGOR_CHECK_ROUNDS", "1" if cpu_adapter else "3"))
    frames = 1 if cpu_adapter else 20
    torch = Torch()
    result["torch"] = {"version": torch.version, "device": torch.device, "error": torch.error,
                       "device_name": getattr(torch, "device_name", None)}
    if torch.error:
        log(f"no PyTorch timings: {torch.error}")
    bench_runs, torch_runs = [], []
    for w, h in SIZES if picked else ():
        # PyTorch on a CPU is minutes per 1080p round: there it runs at the smallest size only.
        torch_here = torch.error is None and (torch.device == "cuda" or (w, h) == SIZES[0])
        for r in range(rounds):
            for p in precision_list:
                entry = bench(w, h, p, frames, layers=(r == rounds - 1) and (not cpu_adapter or (w, h) == SIZES[0]))
                entry["round"] = r
                bench_runs.append(entry)
            if torch_here:
                engines = [("fp32", False)] + ([("fp16 autocast", True)] if torch.device == "cuda" else [])
                for engine, fp16 in engines:
                    try:
                        ms = torch.time(w, h, fp16, repeats=20 if torch.device == "cuda" else 1,
                                        warmup=3 if torch.device == "cuda" else 0)
                        torch_runs.append({"width": w, "height": h, "engine": engine, "round": r,
                                           "device": torch.device, "ms": ms})
                        log(f"PyTorch {torch.device} {engine} {w}x{h}: {ms:.2f} ms")
                    except Exception as e:  # noqa: BLE001 — recorded, the check goes on
                        torch_runs.append({"width": w, "height": h, "engine": engine, "round": r,
                                           "error": f"{type(e).__name__}: {e}"})
    # On a GPU: each size once as users run the built-in weights (their constant DRM skipped),
    # and each kernel family once at 1280×1024, to see which is fastest there.
    if picked and not cpu_adapter:
        for w, h in SIZES:
            entry = bench(w, h, "f32", frames, layers=False, runs_drm=False)
            entry["round"] = 0
            bench_runs.append(entry)
        for conv in ("direct", "tiled", "winograd"):
            for words in ("f32", "u64"):
                if words == "u64" and conv == "direct":
                    continue
                entry = bench(1280, 1024, "f32", frames, layers=True,
                              extra=["--conv", conv, "--storage-words", words])
                entry["round"] = 0
                bench_runs.append(entry)
    result["bench"] = bench_runs
    result["torch_runs"] = torch_runs
    result["summary"] = summarise(bench_runs, torch_runs)
    result["host"]["load_after"] = load()
    result["seconds"] = round(time.time() - started, 1)
    result["passed"] = bool(result["tests"]) and all(t["passed"] for t in result["tests"])
    path = out / "device-check.json"
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(result, indent=1))
    tmp.replace(path)
    for row in result["summary"]:
        print(f"{row['width']}x{row['height']} {row['precision']}: dgor-gpu "
              f"{row.get('dgor_ms', float('nan')):.2f} ms (GPU-resident "
              f"{row.get('dgor_gpu_resident_ms', float('nan')):.2f}), PyTorch fp32 "
              f"{row.get('torch_fp32_ms', float('nan')):.2f} ms, fp16 autocast "
              f"{row.get('torch_fp16_ms', float('nan')):.2f} ms")
    print(f"tests {'passed' if result['passed'] else 'FAILED'}; {result['seconds']:.0f} s; wrote {path}")
    return 0 if result["passed"] else 1


if __name__ == "__main__":
    sys.exit(main())
