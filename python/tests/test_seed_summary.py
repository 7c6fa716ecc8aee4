"""python/tools/seed_summary.py: mean ± sd over the checkpoints of a baselines JSON, the floors
counted per checkpoint, and a table that names every set."""

import copy
import importlib.util
import json
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SPEC = importlib.util.spec_from_file_location("seed_summary", ROOT / "python" / "tools" / "seed_summary.py")
seed_summary = importlib.util.module_from_spec(SPEC)
SPEC.loader.exec_module(seed_summary)


def record() -> dict:
    return json.loads((ROOT / "results" / "quality" / "independent.json").read_text())


def with_second_checkpoint(rec: dict, shift: float) -> dict:
    """`rec` with a second network whose EPE is the first's + `shift` in every region."""
    rec = copy.deepcopy(rec)
    first = next(m for m in rec["methods"] if m.startswith("network:"))
    second = "network:" + "0" * 64
    rec["methods"].append(second)
    rec["results"][second] = {r: dict(v, epe=v["epe"] + shift) for r, v in rec["results"][first].items()}
    rec["comparisons"][second] = copy.deepcopy(rec["comparisons"][first])
    rec["comparisons"][second]["floors"] = {k: False for k in rec["comparisons"][first]["floors"]}
    rec["weights"].append({"key": second, "path": "seeds/s20_21.safetensors"})
    return rec


def test_one_checkpoint_is_its_own_mean_with_zero_spread():
    rec = record()
    s = seed_summary.summarise(rec)
    net = next(m for m in rec["methods"] if m.startswith("network:"))
    for region in seed_summary.REGIONS:
        assert s["network"][region]["mean"] == rec["results"][net][region]["epe"]
        assert s["network"][region]["sd"] == 0.0
    assert s["baselines"]["fuse robust"]["all"] == rec["results"]["fuse robust"]["all"]["epe"]


def test_two_checkpoints_give_the_sample_sd_and_count_floors_per_checkpoint():
    rec = with_second_checkpoint(record(), 0.2)
    s = seed_summary.summarise(rec)
    net = s["network"]["all"]
    assert net["n"] == 2
    # Two values 0.2 apart: sample sd 0.2 / sqrt(2).
    assert abs(net["sd"] - 0.2 / 2 ** 0.5) < 1e-12
    assert abs(net["max"] - net["min"] - 0.2) < 1e-12
    met = record()["comparisons"][next(iter(record()["comparisons"]))]["floors"]
    assert s["floors_met"] == {k: int(bool(v)) for k, v in met.items()}
    assert "s20_21.safetensors" in s["per_checkpoint"]


def test_the_table_has_a_row_per_set():
    text = seed_summary.markdown([seed_summary.summarise(record())])
    assert "| `independent` |" in text
    assert "network, 1 seed:" in text
