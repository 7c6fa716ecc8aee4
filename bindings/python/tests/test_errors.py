"""Every bad input raises the exception a Python user expects, with a message that names the
argument or the file; nothing crashes the interpreter."""

import numpy as np
import pytest

import dgor_gpu

H, W = 24, 32


def frame():
    rng = np.random.default_rng(3)
    return (
        rng.random((H, W, 3), dtype=np.float32),
        rng.uniform(5, 40, (H, W)).astype(np.float32),
        rng.uniform(40, 150, (H, W)).astype(np.float32),
    )


@pytest.mark.parametrize(
    "change, exception, words",
    [
        (lambda l, d, z: ([[0.5]], d, z), TypeError, "left must be a numpy array"),
        (lambda l, d, z: (l, list(d), z), TypeError, "disparity must be a numpy array"),
        (lambda l, d, z: (l.astype(np.int32), d, z), ValueError, "left must be uint8"),
        (lambda l, d, z: (l.astype(np.float64), d, z), ValueError, "left must be uint8"),
        (lambda l, d, z: (l[:, :, :2], d, z), ValueError, "left must be shaped"),
        (lambda l, d, z: (l[None], d, z), ValueError, "left must be shaped"),
        (lambda l, d, z: (l * 255, d, z), ValueError, "outside [0, 1]"),
        (lambda l, d, z: (np.full_like(l, np.nan), d, z), ValueError, "outside [0, 1]"),
        (lambda l, d, z: (l, d.astype(np.int16), z), ValueError, "disparity must be float32"),
        (lambda l, d, z: (l, d, z[None]), ValueError, "depth must be 2-D"),
        (lambda l, d, z: (l, d[:-1], z), ValueError, "disparity is 23×32"),
        (lambda l, d, z: (l, d, z[:, :-1]), ValueError, "depth is 24×31"),
        (lambda l, d, z: (l, np.full_like(d, np.nan), z), ValueError, "no valid pixel"),
        (lambda l, d, z: (l, d, -z), ValueError, "no valid pixel"),
        (lambda l, d, z: (l[:0], d[:0], z[:0]), ValueError, "at least 1"),
    ],
)
def test_bad_frames_raise(refiner, change, exception, words):
    with pytest.raises(exception) as e:
        refiner.refine(*change(*frame()))
    assert words in str(e.value)


def test_bad_depth_kind(refiner):
    with pytest.raises(ValueError, match="depth_kind"):
        refiner.refine(*frame(), depth_kind="disparity")


def test_a_good_frame_after_bad_ones_still_refines(refiner):
    with pytest.raises(ValueError):
        refiner.refine(*frame()[:2], np.zeros((H, W), np.float32))
    out = refiner.refine(*frame())
    assert out.disparity.shape == (H, W) and np.isfinite(out.disparity).all()


def test_bad_weights(tmp_path):
    with pytest.raises(FileNotFoundError, match="nope.safetensors"):
        dgor_gpu.Refiner(weights=tmp_path / "nope.safetensors")
    garbage = tmp_path / "garbage.safetensors"
    garbage.write_bytes(b"not a checkpoint at all")
    with pytest.raises(ValueError, match="safetensors"):
        dgor_gpu.Refiner(weights=garbage)
    with pytest.raises(ValueError, match="resolution"):
        dgor_gpu.Refiner(resolution="quarter")


@pytest.mark.parametrize("precision", ["f8", "half", "fp16", "", "f16 f32"])
def test_a_bad_precision_is_a_value_error_before_any_device_opens(precision):
    # An adapter that does not exist: the precision is checked first, so no DeviceError.
    with pytest.raises(ValueError) as e:
        dgor_gpu.Refiner(adapter="no-such-adapter-anywhere", precision=precision)
    assert str(e.value) == f'precision must be "f32" or "f16", got "{precision}"'
    with pytest.raises(TypeError, match="precision"):
        dgor_gpu.Refiner(precision=16)


def test_an_unknown_adapter_is_a_device_error():
    with pytest.raises(dgor_gpu.DeviceError) as e:
        dgor_gpu.Refiner(adapter="no-such-adapter-anywhere")
    assert isinstance(e.value, RuntimeError)
    assert "no-such-adapter-anywhere" in str(e.value)


def test_read_map_errors_name_the_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="missing.exr"):
        dgor_gpu.read_map(tmp_path / "missing.exr")
    bad = tmp_path / "bad.exr"
    bad.write_bytes(b"\x76\x2f\x31\x01 truncated")
    with pytest.raises(ValueError, match="bad.exr"):
        dgor_gpu.read_map(bad)
    with pytest.raises(IsADirectoryError):
        dgor_gpu.read_map(tmp_path)
    with pytest.raises(FileNotFoundError, match="missing.png"):
        dgor_gpu.read_left(tmp_path / "missing.png")


def test_write_map_is_atomic_and_checks_its_input(tmp_path):
    values = np.arange(12, dtype=np.float32).reshape(3, 4)
    for name in ["m.exr", "m.pfm"]:
        dgor_gpu.write_map(tmp_path / name, values)
        np.testing.assert_array_equal(dgor_gpu.read_map(tmp_path / name), values)
    dgor_gpu.write_map(tmp_path / "m.exr", values.astype(np.float64) * 2)
    np.testing.assert_array_equal(dgor_gpu.read_map(tmp_path / "m.exr"), values * 2)
    with pytest.raises(ValueError, match=r"\.exr or \.pfm"):
        dgor_gpu.write_map(tmp_path / "m.png", values)
    with pytest.raises(ValueError, match="array must be 2-D"):
        dgor_gpu.write_map(tmp_path / "m.exr", values[None])
    with pytest.raises(FileNotFoundError):
        dgor_gpu.write_map(tmp_path / "no" / "dir" / "m.exr", values)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.exr", "m.pfm"]


def test_devices_lists_the_chosen_adapter_first(refiner):
    names = dgor_gpu.devices()
    assert names and names[0].startswith(refiner.adapter)
