"""The ONNX export (dgornet.onnx_export) against the PyTorch reference, run by ONNX Runtime."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from dgornet.init_weights import seeded_model
from dgornet.onnx_export import OUTPUTS, canvas_inputs, export_onnx, run, session

pytest.importorskip("onnx")
pytest.importorskip("onnxruntime")


@pytest.fixture(scope="module")
def model():
    # BatchNorm with calibrated and perturbed running statistics, so folding them matters.
    return seeded_model(3, perturb=True).float()


@pytest.mark.parametrize("height,width", [(24, 32), (36, 20)])
def test_onnx_runtime_matches_the_reference(model, tmp_path, height, width):
    path = export_onnx(model, height, width, tmp_path / "dgornet.onnx")
    inputs = canvas_inputs(model, height, width, seed=7)
    got = run(session(path, threads=1), inputs)
    with torch.no_grad():
        want = model.forward_canvas(*inputs)
    for name, value in zip(OUTPUTS, got):
        assert value.shape == (1, 1, height, width), name
        ref = want[name].numpy()
        # float32 on both sides; ONNX Runtime folds BatchNorm and reorders the sums.
        np.testing.assert_allclose(value, ref, rtol=1e-4, atol=1e-5, err_msg=name)


def test_export_leaves_the_models_mode_alone(model, tmp_path):
    export_onnx(model, 24, 32, tmp_path / "eval.onnx")
    assert not model.training and not model.opm.blocks[0].bn.training
    model.train()
    try:
        export_onnx(model, 24, 32, tmp_path / "train.onnx")
        assert model.training and model.opm.blocks[0].bn.training
    finally:
        model.eval()


def test_the_graph_is_for_its_canvas(model, tmp_path):
    path = export_onnx(model, 24, 32, tmp_path / "dgornet.onnx")
    sess = session(path, threads=1)
    assert [i.name for i in sess.get_inputs()] == ["x", "pos", "d", "s"]
    assert [i.shape for i in sess.get_inputs()] == [[1, 3, 24, 32], [1, 8, 24, 32], [1, 1, 24, 32], [1, 1, 24, 32]]
    assert [o.name for o in sess.get_outputs()] == list(OUTPUTS)
    with pytest.raises(Exception, match="(?i)dimension|shape"):
        run(sess, canvas_inputs(model, 28, 32))


def test_a_canvas_that_is_not_a_multiple_of_4_is_refused(model, tmp_path):
    with pytest.raises(ValueError, match="multiple of 4"):
        export_onnx(model, 25, 32, tmp_path / "dgornet.onnx")


PYTHON_DIR = Path(__file__).resolve().parent.parent
DEFAULT_WEIGHTS = PYTHON_DIR.parent / "weights" / "dgornet-synthetic.safetensors"


def export_cli(*args):
    return subprocess.run(
        [sys.executable, "-W", "ignore", "-m", "dgornet.onnx_export", *map(str, args)],
        cwd=PYTHON_DIR, capture_output=True, text=True,
    )


def test_the_command_line_exports_the_default_weights_for_a_frame_size(tmp_path):
    out = tmp_path / "default.onnx"
    done = export_cli(DEFAULT_WEIGHTS, out, "--size", "41x22")
    assert done.returncode == 0, done.stderr
    assert "44x24 canvas for 41x22 frames" in done.stdout
    sess = session(out, threads=1)
    assert sess.get_inputs()[0].shape == [1, 3, 24, 44]
    assert [p.name for p in tmp_path.iterdir()] == ["default.onnx"]


@pytest.mark.parametrize("case", ["exists", "bad size", "missing checkpoint", "not a checkpoint"])
def test_the_command_line_refuses_bad_input_in_one_line(tmp_path, case):
    out = tmp_path / "out.onnx"
    checkpoint, size = DEFAULT_WEIGHTS, "64x48"
    if case == "exists":
        out.write_bytes(b"mine")
    elif case == "bad size":
        size = "64by48"
    elif case == "missing checkpoint":
        checkpoint = tmp_path / "nope.safetensors"
    else:
        checkpoint = tmp_path / "notes.safetensors"
        checkpoint.write_text("not a checkpoint")
    done = export_cli(checkpoint, out, "--size", size)
    assert done.returncode == 1
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), done.stderr
    if case == "exists":
        assert out.read_bytes() == b"mine"
    else:
        assert not out.exists()
    assert not any(p.name.endswith(".partial") for p in tmp_path.iterdir())
