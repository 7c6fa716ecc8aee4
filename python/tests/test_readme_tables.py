"""python/tools/readme_tables.py: the README's results and performance tables are what the
results files say, the GPU rows come only from a device-check JSON, and --check catches a README
that differs."""

import importlib.util
import json
import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SPEC = importlib.util.spec_from_file_location("readme_tables", ROOT / "python" / "tools" / "readme_tables.py")
readme_tables = importlib.util.module_from_spec(SPEC)
SPEC.loader.exec_module(readme_tables)

MARKERS = ("x\n<!-- BEGIN results-table -->\n<!-- END results-table -->\n"
           "y\n<!-- BEGIN performance-table -->\n<!-- END performance-table -->\nz\n")


@pytest.fixture
def results(tmp_path) -> Path:
    """A copy of results/ that a test may change."""
    copy = tmp_path / "results"
    shutil.copytree(ROOT / "results", copy)
    shutil.rmtree(copy / "device", ignore_errors=True)
    (copy / "device").mkdir()
    return copy


def render(results: Path) -> str:
    return readme_tables.render(MARKERS, results)


def test_the_readme_matches_the_results_files():
    assert readme_tables.main(["--check"]) == 0, "run `python3 python/tools/readme_tables.py`"


def test_check_fails_when_a_number_in_the_readme_differs(tmp_path, capsys):
    readme = tmp_path / "README.md"
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    begin = text.index("<!-- BEGIN performance-table")
    row = text.index("| PyTorch fp32 |", begin)
    readme.write_text(text[:row] + "| PyTorch fp32 | 1 |\n" + text[row:], encoding="utf-8")
    assert readme_tables.main(["--check", "--readme", str(readme)]) == 1
    out = capsys.readouterr()
    assert "-| PyTorch fp32 | 1 |" in out.out, "the diff shows the stray row"
    assert "differs from results/" in out.err


def test_the_results_table_has_every_baseline_and_the_current_files(results):
    import hashlib

    text = render(results)
    for method in ("coarse", "aligned LS", "aligned robust", "fuse LS", "fuse robust", "network"):
        assert f"| {readme_tables.METHODS[method]} |" in text, method
    sha = hashlib.sha256(readme_tables.DEFAULT_WEIGHTS.read_bytes()).hexdigest()
    synthetic = json.loads((results / "quality" / "synthetic_baselines_v3.json").read_text())
    refined = synthetic["results"][f"network:{sha}"]
    expected = f"**{refined['all']['epe']:.3f} / {refined['consistent']['epe']:.3f}**"
    assert expected in text, f"{expected} not in the DGORNet row"
    assert "`independent`: made by no training code" in text
    assert "`results/quality/layered_baselines_v3.json`" in text


def test_each_size_comes_from_the_newest_bench_file_with_all_four_engines(results):
    # A newer file at 320×256 only, PyTorch fp32 only: not eligible, so nothing changes.
    rounds = [{"round": 0, "dgor_ms": 100.0, "dgor_gpu_ms": 90.0, "fp32_ms": 50.0}]
    (results / "bench" / "bench_2099-01-01_320.json").write_text(
        json.dumps([{"width": 320, "height": 256, "rounds": rounds}]))
    index = (results / "INDEX.md").read_text()
    (results / "INDEX.md").write_text(index.replace(
        "| file | status | engine commit | machine | what |\n|---|---|---|---|---|\n",
        "| file | status | engine commit | machine | what |\n|---|---|---|---|---|\n"
        "| `bench/bench_2099-01-01_320.json` | superseded | `0000000` | zen4 | test |\n", 1))
    assert render(results) == render_without(results, "bench_2099-01-01_320.json")

    # With all four engines it is taken for its size, and its median and ratio are shown.
    rounds = [{"round": r, "dgor_ms": 100.0 + r, "dgor_gpu_ms": 90.0, "fp32_ms": 50.0 + r,
               "bf16_ms": 25.0, "onnx_ms": 20.0} for r in range(3)]
    (results / "bench" / "bench_2099-01-01_320.json").write_text(
        json.dumps([{"width": 320, "height": 256, "rounds": rounds}]))
    text = render(results)
    assert "| **dgor-gpu** on lavapipe, end to end | **101** |" in text
    assert "| PyTorch fp32 | 51 (0.50) |" in text
    assert "320×256 from `results/bench/bench_2099-01-01_320.json` (3 rounds, engine `0000000`)" in text


def render_without(results: Path, name: str) -> str:
    path = results / "bench" / name
    saved = path.read_bytes()
    path.unlink()
    try:
        return render(results)
    finally:
        path.write_bytes(saved)


def test_an_unindexed_bench_file_is_an_error(results, capsys, tmp_path):
    rounds = [{"round": 0, "dgor_ms": 1.0, "dgor_gpu_ms": 1.0, "fp32_ms": 1.0, "bf16_ms": 1.0,
               "onnx_ms": 1.0}]
    (results / "bench" / "bench_2099-01-02.json").write_text(
        json.dumps([{"width": 640, "height": 512, "rounds": rounds}]))
    readme = tmp_path / "README.md"
    readme.write_text(MARKERS)
    assert readme_tables.main(["--check", "--readme", str(readme), "--results", str(results)]) == 2
    assert "bench_2099-01-02.json has no row in results/INDEX.md" in capsys.readouterr().err


def test_without_a_device_check_the_table_says_so(results):
    text = render(results)
    assert f"| GPU | {readme_tables.NO_GPU} |" in text
    assert "CUDA" not in text and "1920×1080" not in text


def device_check(adapter_type: str) -> dict:
    """The shape of scripts/device_check.py's OUT/device-check.json, cut down."""
    summary = []
    for w, h, ms in ((640, 512, 4.0), (1280, 1024, 12.0), (1920, 1080, 20.0)):
        summary.append({"width": w, "height": h, "precision": "f32", "rounds": 3, "dgor_ms": ms,
                        "dgor_gpu_resident_ms": ms / 2, "torch_fp32_ms": ms * 2,
                        "ratio_torch_fp32": 2.0, "torch_fp16_ms": ms, "ratio_torch_fp16": 1.0})
    return {"schema": 1, "bundle": {"commit": "abcdef0123456789"},
            "host": {"cpu": "Test CPU"},
            "adapter": {"name": "Test GPU", "device_type": adapter_type,
                        "cooperative_matrix_shapes": []},
            "tests": [{"passed": True}, {"passed": True}, {"passed": False}],
            "summary": summary}


def test_gpu_rows_come_from_the_newest_gpu_device_check(results):
    (results / "device" / "device-check_2099-01-01.json").write_text(
        json.dumps(device_check("DiscreteGpu")))
    # A newer dry run on a CPU adapter does not count as a GPU run.
    (results / "device" / "device-check_2099-01-02.json").write_text(json.dumps(device_check("Cpu")))
    text = render(results)
    assert readme_tables.NO_GPU not in text
    header = next(line for line in text.splitlines() if line.startswith("| engine |"))
    assert header.endswith("| 1920×1080 |"), header
    assert "| **dgor-gpu** on Test GPU, f32, end to end | — | 4.0 | 12.0 | 20.0 |" in text
    assert "| PyTorch CUDA fp32 | — | 8.0 (2.00) | 24.0 (2.00) | 40.0 (2.00) |" in text
    assert "| PyTorch CUDA fp16 autocast |" in text
    assert ("GPU rows from `results/device/device-check_2099-01-01.json` (engine `abcdef0`, "
            "machine Test CPU); golden-fixture tests there: 2 of 3 passed.") in text


def baselines_file(name: str, sha: str) -> dict:
    """The shape of `python -m dgornet.baselines --json`, cut down to what the table reads."""
    def region(epe):
        return {"epe": epe, "ci95": [epe - 0.1, epe + 0.1], "pixels": 10, "bad3": 1.0}

    methods = {"coarse": 2.0, "aligned LS": 3.0, "aligned robust": 2.5, "fuse LS": 1.8,
               "fuse robust": 1.6, f"network:{sha}": 1.5}
    return {"format": "dgornet-baselines-1", "set": name, "frames": 4,
            "bootstrap": {"unit": "sequence (cluster)"},
            "results": {m: {"all": region(v), "consistent": region(v / 2)} for m, v in methods.items()},
            "comparisons": {f"network:{sha}": {"differences": {
                "network - fuse LS, all": {"diff": -0.3, "ci95": [-0.5, -0.1]},
                "network - fuse robust, all": {"diff": -0.1, "ci95": [-0.2, 0.05]}}}}}


def test_baselines_files_give_every_baseline_under_the_same_names(results):
    import hashlib

    sha = hashlib.sha256(readme_tables.DEFAULT_WEIGHTS.read_bytes()).hexdigest()
    index = (results / "INDEX.md").read_text()
    rows = ""
    for current in ("synthetic_baselines_v3", "samples_baselines_v3", "layered_baselines_v3",
                    "independent_v3"):
        index = index.replace(f"| `quality/{current}.json` | current", f"| `quality/{current}.json` | superseded")
    for name in ("synthetic", "samples", "layered", "independent"):
        (results / "quality" / f"{name}_test.json").write_text(json.dumps(baselines_file(name, sha)))
        rows += f"| `quality/{name}_test.json` | current | `1234567` | zen4 | test |\n"
    (results / "INDEX.md").write_text(index.replace("## device/", rows + "\n## device/"))
    text = render(results)
    assert "`independent`: made by no training code" in text
    assert f"| {readme_tables.METHODS['fuse robust']} | 1.600 / 0.800 | 1.600 / 0.800 | 1.600 / 0.800 | 1.600 / 0.800 |" in text
    assert "| **DGORNet, default weights** | **1.500 / 0.750** |" in text
    assert "DGORNet − the robust fuse, EPE all, 95 % paired bootstrap over sequences: `synthetic` −0.100 [−0.200, +0.050]" in text
    assert "(commit `1234567`)" in text
