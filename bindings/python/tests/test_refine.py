"""The binding against the CLI (bit for bit, on the README's sample) and against the PyTorch
reference's golden fixtures (the engine's tolerances)."""

import subprocess
import threading
import time

import numpy as np
import pytest
from safetensors import safe_open

import dgor_gpu

# The GPU engine's tolerances against the golden fixtures (tests/golden_gpu.rs).
TOLERANCES = {"disparity": 1e-3, "occlusion": 1e-4, "inverse_depth": 1e-3}
FIXTURE_NAMES = {
    "disparity": "refined_disparity",
    "occlusion": "occlusion",
    "inverse_depth": "refined_inverse_depth",
}


def test_equals_the_cli_on_the_sample_bit_for_bit(refiner, cli, repo, sample, tmp_path):
    samples = repo / "samples"
    out = tmp_path / "refined.exr"
    occlusion = tmp_path / "occlusion.pfm"
    inverse = tmp_path / "inverse.exr"
    subprocess.run(
        [cli, "refine", samples / "left.png", samples / "disp.exr", samples / "depth.exr",
         "-o", out, "--occlusion", occlusion, "--inverse-depth", inverse],
        check=True, capture_output=True,
    )
    refined = refiner.refine(*sample)
    for name, path in [("disparity", out), ("occlusion", occlusion), ("inverse_depth", inverse)]:
        ours = getattr(refined, name)
        theirs = dgor_gpu.read_map(path)
        assert ours.dtype == np.float32 and ours.shape == theirs.shape
        # Bit for bit, NaN included (the sample has none, but equal_nan keeps the check exact).
        assert np.array_equal(ours.view(np.uint32), theirs.view(np.uint32)), name


def test_uint8_left_matches_the_cli_reader(refiner, repo, sample):
    """An 8-bit RGB array (as OpenCV or PIL give) is scaled exactly as the CLI's reader does."""
    cv2 = pytest.importorskip("cv2")
    bgr = cv2.imread(str(repo / "samples" / "left.png"), cv2.IMREAD_COLOR)
    rgb8 = np.ascontiguousarray(bgr[:, :, ::-1])
    left, disparity, depth = sample
    np.testing.assert_array_equal(rgb8.astype(np.float32) / np.float32(255), left)
    a = refiner.refine(rgb8, disparity, depth)
    b = refiner.refine(left, disparity, depth)
    assert np.array_equal(a.disparity, b.disparity)


def test_any_strides_give_the_same_result(refiner, sample):
    left, disparity, depth = sample
    expected = refiner.refine(left, disparity, depth).disparity
    # BGR view with negative strides, Fortran-order maps, float64 maps.
    bgr = np.ascontiguousarray(left[:, :, ::-1])
    fortran = np.asfortranarray(disparity)
    got = refiner.refine(bgr[:, :, ::-1], fortran, depth.astype(np.float64)).disparity
    assert np.array_equal(got, expected)
    # A sliced (non-contiguous) crop equals the same crop made contiguous.
    crop = (slice(10, 90, 1), slice(20, 220, 2))
    a = refiner.refine(left[crop], disparity[crop], depth[crop]).disparity
    b = refiner.refine(*(np.ascontiguousarray(x[crop]) for x in (left, disparity, depth))).disparity
    assert np.array_equal(a, b)


def fixture_cases(repo):
    return sorted((repo / "tests" / "fixtures").glob("case_*.safetensors"))


def test_equals_the_pytorch_reference_on_the_golden_fixtures(fixture_refiner, repo):
    cases = fixture_cases(repo)
    assert len(cases) >= 5
    for path in cases:
        with safe_open(str(path), "np") as f:
            kind = f.metadata()["depth_kind"]
            t = {k: f.get_tensor(k) for k in f.keys()}
        out = fixture_refiner.refine(
            t["rgb"], t["disparity"], t["depth"],
            depth_kind="inverse" if kind.startswith("inverse") else "depth",
        )
        for name, tol in TOLERANCES.items():
            err = np.max(np.abs(getattr(out, name) - t[FIXTURE_NAMES[name]]))
            assert err <= tol, f"{path.name} {name}: max |err| {err:.3e} > {tol:.0e}"


def test_a_refiner_works_from_another_thread_with_the_gil_released(refiner, sample):
    left, disparity, depth = sample
    expected = refiner.refine(left, disparity, depth).disparity
    result = {}

    def work():
        result["out"] = refiner.refine(left, disparity, depth).disparity

    start = time.monotonic()
    thread = threading.Thread(target=work)
    thread.start()
    # With the GIL held by the refine, this loop could not run until it returned.
    ticks = []
    while thread.is_alive():
        ticks.append(time.monotonic())
        time.sleep(0.005)
    thread.join()
    elapsed = time.monotonic() - start
    assert np.array_equal(result["out"], expected)
    gaps = np.diff([start] + ticks + [time.monotonic()])
    assert len(ticks) > 3 and gaps.max() < 0.5 * elapsed, (len(ticks), gaps.max(), elapsed)


def test_two_threads_share_one_refiner(refiner, sample):
    left, disparity, depth = (x[:64, :96] for x in sample)
    expected = refiner.refine(left, disparity, depth).disparity
    outs = [None, None]

    def work(i):
        outs[i] = refiner.refine(left, disparity, depth).disparity

    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert all(np.array_equal(o, expected) for o in outs)
