"""Checkpoint round trip and metadata rules (docs/MODEL.md §6)."""

import json
import struct
from pathlib import Path

import pytest
import torch
from safetensors import safe_open
from safetensors.torch import load_file, save_file

from dgornet.export import export, load, main
from dgornet.model import DGORNet

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def model():
    torch.manual_seed(0)
    m = DGORNet()
    with torch.no_grad():
        for bn in (x for x in m.modules() if isinstance(x, torch.nn.BatchNorm2d)):
            bn.running_mean.normal_()
            bn.running_var.uniform_(0.5, 2.0)
            bn.num_batches_tracked.fill_(42)
    return m.eval()


def test_round_trip(tmp_path, model):
    path = tmp_path / "m.safetensors"
    meta = export(model, path, {"image_mean": [0.4, 0.5, 0.6], "description": "test",
                                "dgornet.commit": "abc123"})
    loaded, got = load(path)
    assert got == meta
    assert got["dgornet.version"] == "1"
    assert json.loads(got["dgornet.image_mean"]) == [0.4, 0.5, 0.6]
    assert json.loads(got["dgornet.image_std"]) == [0.2006, 0.1978, 0.2128]
    assert json.loads(got["dgornet.position_channels_per_axis"]) == 4
    assert got["dgornet.placeholder"] == "false"
    assert got["dgornet.commit"] == "abc123"
    a, b = model.state_dict(), loaded.state_dict()
    assert a.keys() == b.keys()
    for k in a:
        assert a[k].dtype == b[k].dtype and torch.equal(a[k], b[k]), k
    raw = load_file(str(path))
    assert len(raw) == 76
    assert raw["drm.conv6.bn.num_batches_tracked"].dtype == torch.int64
    assert raw["drm.conv6.bn.num_batches_tracked"].shape == ()


def test_depth_alignment_round_trips_as_version_2(tmp_path, model):
    path = tmp_path / "a.safetensors"
    model.depth_alignment = "robust-affine"
    meta = export(model, path)
    assert meta["dgornet.version"] == "2"
    assert meta["dgornet.depth_alignment"] == "robust-affine"
    loaded, _ = load(path)
    assert loaded.depth_alignment == "robust-affine"
    model.depth_alignment = "none"
    meta = export(model, path)
    assert meta["dgornet.version"] == "1" and "dgornet.depth_alignment" not in meta
    assert load(path)[0].depth_alignment == "none"


def test_header_metadata_sorted_and_reproducible(tmp_path, model):
    paths = [tmp_path / f"{i}.safetensors" for i in range(3)]
    for p in paths:
        export(model, p, {"description": "x", "training_data": "y", "final_losses": "z"})
    blobs = [p.read_bytes() for p in paths]
    assert blobs[0] == blobs[1] == blobs[2]
    (n,) = struct.unpack("<Q", blobs[0][:8])
    keys = list(json.loads(blobs[0][8:8 + n])["__metadata__"])
    assert keys == sorted(keys)


def test_half_precision_checkpoint_loads(tmp_path, model):
    path = tmp_path / "h.safetensors"
    export(model, path, dtype=torch.float16)
    with safe_open(str(path), framework="pt") as f:
        assert f.get_tensor("opm.head.weight").dtype == torch.float16
    loaded, _ = load(path)
    assert loaded.opm.head.weight.dtype == torch.float32
    torch.testing.assert_close(loaded.opm.head.weight, model.opm.head.weight.half().float())


@pytest.mark.parametrize("key,value", [
    ("dgornet.version", "4"),
    ("dgornet.depth_alignment", "robust-affine"),   # needs version 2
    ("dgornet.fill_alignment", "trusted-dense"),    # needs version 3
    ("dgornet.fill_alignment", "trusted"),
    ("dgornet.depth_alignment", "affine"),
    ("dgornet.image_mean", "[0.5, 0.5]"),
    ("dgornet.image_std", "[0.2, 0.0, 0.2]"),
    ("dgornet.position_channels_per_axis", "3"),
    ("dgornet.position_channels_per_axis", "4.0"),
    ("dgornet.placeholder", "yes"),
])
def test_bad_metadata_names_the_key(tmp_path, model, key, value):
    path = tmp_path / "bad.safetensors"
    meta = export(model, path)
    meta[key] = value
    save_file(load_file(str(path)), str(path), metadata=meta)
    with pytest.raises(ValueError, match=key.split(".")[1]):
        load(path)


def test_unknown_metadata_key_warns(tmp_path, model):
    path = tmp_path / "w.safetensors"
    meta = export(model, path)
    meta["dgornet.colour"] = "blue"
    meta["format"] = "pt"
    save_file(load_file(str(path)), str(path), metadata=meta)
    with pytest.warns(UserWarning, match="dgornet.colour"):
        load(path)


def test_export_refuses_unknown_or_derived_keys(tmp_path, model):
    for key in ("colour", "dgornet.version", "position_channels_per_axis"):
        with pytest.raises(ValueError):
            export(model, tmp_path / "x.safetensors", {key: "1"})


def test_placeholder_cli(tmp_path):
    path = tmp_path / "placeholder.safetensors"
    main(["--placeholder", str(path)])
    loaded, meta = load(path)
    assert meta["dgornet.placeholder"] == "true"
    assert "PLACEHOLDER" in meta["dgornet.description"]
    assert int(loaded.opm.blocks[0].bn.num_batches_tracked) > 0


def test_fill_alignment_round_trip_and_gate(tmp_path):
    """`--fill-alignment` writes format version 3; `refine` refits the fill (MODEL.md §4.4) on a
    dense frame only, and a holed frame gets the version-2 output bit for bit."""
    import numpy as np
    from dgornet.export import set_fill_alignment
    from dgornet.preprocess import refine

    shipped = ROOT / "weights" / "dgornet-synthetic.safetensors"
    src, out = tmp_path / "v2.safetensors", tmp_path / "v3.safetensors"
    assert set_fill_alignment(shipped, src, "none")["dgornet.version"] == "2"
    meta = set_fill_alignment(src, out, "trusted-dense")
    assert meta["dgornet.version"] == "3" and meta["dgornet.fill_alignment"] == "trusted-dense"
    v3, _ = load(out)
    v2, _ = load(src)
    assert v3.fill_alignment == "trusted-dense" and v2.fill_alignment == "none"
    rng = np.random.default_rng(5)
    h, w = 24, 30
    gt = rng.uniform(10, 30, (h, w))
    mono = 100.0 / gt * (1 + 0.3 * rng.standard_normal((h, w))) + 2.0
    rgb = rng.random((h, w, 3))
    dense = refine(v3, rgb, gt, mono)
    assert tuple(dense["fill_alignment"]) != (1.0, 0.0)
    holed_input = np.where(rng.random((h, w)) < 0.9, gt, 0.0)     # ~10 % holes: below 98 %
    holed, plain = refine(v3, rgb, holed_input, mono), refine(v2, rgb, holed_input, mono)
    assert tuple(holed["fill_alignment"]) == (1.0, 0.0)
    assert np.array_equal(holed["refined_disparity"], plain["refined_disparity"])
