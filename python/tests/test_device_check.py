"""scripts/device_check.py's pure parts: the libtest result lines it reads, the `--precision`
values it finds in `dgor-gpu bench --help`, and the summary it writes from interleaved rounds."""

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def check():
    spec = importlib.util.spec_from_file_location("device_check", ROOT / "scripts" / "device_check.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_reads_each_tests_result(check):
    out = ("running 2 tests\ntest a_test ... ok\ntest other ... FAILED\ntest slow ... ignored\n"
           "test result: FAILED. 1 passed; 1 failed; 1 ignored\n")
    assert {m.group(1): m.group(2) for m in check.TEST_LINE.finditer(out)} == {
        "a_test": "ok", "other": "FAILED", "slow": "ignored"}


def test_finds_the_precisions_bench_offers(check, monkeypatch):
    # `bench -h`: each option on one line, the next option's values after it.
    help_text = ("      --precision <PRECISION>          The OPM's activations [default: f32] "
                 "[possible values: f32, f16]\n"
                 "      --resolution <RESOLUTION>        [default: full] [possible values: full, half]\n")
    commands = []
    monkeypatch.setattr(check, "run", lambda cmd, timeout: commands.append(cmd) or {"stdout": help_text, "rc": 0})
    assert check.precisions() == ["f32", "f16"]
    assert commands[-1][-1] == "-h"
    # Values on another line belong to another option, never to --precision.
    other = "      --precision <PRECISION>  f16 docs\n      --resolution <R>  [possible values: full, half]\n"
    monkeypatch.setattr(check, "run", lambda cmd, timeout: {"stdout": other, "rc": 0})
    assert check.precisions() is None
    monkeypatch.setattr(check, "run", lambda cmd, timeout: {"stdout": "--size <WxH>", "rc": 0})
    assert check.precisions() is None


def test_summary_pairs_each_round_with_pytorch(check):
    def ours(ms, r):
        return {"width": 640, "height": 512, "precision": "f32", "args": [], "round": r,
                "report": {"median_ms": ms, "gpu_frame_ms": ms / 2, "conv": "Winograd",
                           "adapter": "gpu"}}
    bench = [ours(2.0, 0), ours(4.0, 1), ours(3.0, 2),
             dict(ours(9.0, 0), args=["--conv", "direct"]),  # a kernel comparison: not in the summary
             dict(ours(1.0, 0), runs_drm=False)]  # the built-in weights' DRM skipped: not either

    def theirs(engine, times):
        return [{"width": 640, "height": 512, "engine": engine, "round": r, "ms": ms}
                for r, ms in enumerate(times)]
    torch = theirs("fp32", (4.0, 4.0, 9.0)) + theirs("fp16 autocast", (1.0, 2.0, 1.5))
    # A failed PyTorch pass is recorded without a time and left out.
    torch.append({"width": 640, "height": 512, "engine": "fp32", "round": 3, "error": "OOM"})
    (row,) = check.summarise(bench, torch)
    assert row["rounds"] == 3 and row["dgor_ms"] == 3.0 and row["dgor_gpu_resident_ms"] == 1.5
    assert row["torch_fp32_ms"] == 4.0 and row["torch_fp16_ms"] == 1.5
    # Per-round ratios 4/2, 4/4, 9/3: their median, not a ratio of medians.
    assert row["ratio_torch_fp32"] == 2.0
    assert row["ratio_torch_fp16"] == 0.5
