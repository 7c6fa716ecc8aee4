"""The module reads the field's map and calibration formats as their real writers produce them:
float TIFF from tifffile (plain, zlib) and cv2.imwrite (plain, LZW), `.npy` from numpy (both byte orders, both memory
orders, float32 and float64), and Q matrices from cv2.FileStorage (YAML and XML), each written
fresh here and compared value for value with what was written."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import tifffile

import dgor_gpu

H, W = 7, 11


def _map(dtype) -> np.ndarray:
    y, x = np.mgrid[0:H, 0:W]
    a = (10 + 0.37 * x + 1.91 * y + 0.001 * x * y).astype(dtype)
    a[2, 3] = np.nan
    return a


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("compression", [None, "zlib"])
def test_float_tiff_from_tifffile(tmp_path, dtype, compression):
    a = _map(dtype)
    path = tmp_path / "map.tiff"
    tifffile.imwrite(path, a, compression=compression)
    got = dgor_gpu.read_map(path)
    assert got.dtype == np.float32 and got.shape == (H, W)
    np.testing.assert_array_equal(got, a.astype(np.float32))


@pytest.mark.parametrize("compression", [1, 5])  # none, LZW (tifffile needs imagecodecs for LZW)
def test_float_tiff_from_opencv(tmp_path, compression):
    a = _map(np.float32)
    path = tmp_path / "map.tif"
    assert cv2.imwrite(str(path), a, [cv2.IMWRITE_TIFF_COMPRESSION, compression])
    assert tifffile.TiffFile(path).pages[0].compression == compression
    np.testing.assert_array_equal(dgor_gpu.read_map(path), a)


@pytest.mark.parametrize("dtype", ["<f4", ">f4", "<f8", ">f8"])
@pytest.mark.parametrize("order", ["C", "F"])
def test_npy_from_numpy(tmp_path, dtype, order):
    a = np.asarray(_map(np.float64), dtype=dtype, order=order)
    path = tmp_path / "map.npy"
    np.save(path, a)
    np.testing.assert_array_equal(dgor_gpu.read_map(path), a.astype(np.float32))


def test_npy_of_integers_is_refused_by_name(tmp_path):
    path = tmp_path / "map.npy"
    np.save(path, np.zeros((H, W), dtype=np.int32))
    with pytest.raises(ValueError, match="int32"):
        dgor_gpu.read_map(path)


def _q() -> np.ndarray:
    return np.array([[1, 0, 0, -321.5], [0, 1, 0, -255.25], [0, 0, 0, 1043.7],
                     [0, 0, 0.19208, -0.0]], dtype=np.float64)


@pytest.mark.parametrize("suffix", [".yml", ".yaml", ".xml"])
def test_q_matrix_from_cv2_filestorage(tmp_path, suffix):
    path = tmp_path / f"calibration{suffix}"
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    fs.write("R1", np.eye(3))
    fs.write("Q", _q())
    fs.release()
    got = dgor_gpu.read_q_matrix(path)
    assert got.dtype == np.float64 and got.shape == (4, 4)
    np.testing.assert_array_equal(got, _q())


def test_q_matrix_as_bare_numbers(tmp_path):
    path = tmp_path / "q.txt"
    path.write_text(" ".join(repr(float(v)) for v in _q().ravel()) + "\n")
    np.testing.assert_array_equal(dgor_gpu.read_q_matrix(path), _q())


def test_q_matrix_missing_file_is_oserror(tmp_path):
    with pytest.raises(OSError):
        dgor_gpu.read_q_matrix(tmp_path / "absent.yml")
