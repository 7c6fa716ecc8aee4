"""pytest setup for the dgor_gpu binding: the repository's files, the CLI binary, and one
Refiner per session (creating one compiles every kernel, seconds on lavapipe).

Without a usable adapter the GPU tests skip, unless ``DGOR_REQUIRE_GPU=1`` (CI), where they
fail; the same rule as the Rust suite.
"""

import os
from pathlib import Path

import pytest

import dgor_gpu

REPO = Path(__file__).resolve().parents[3]
REQUIRE_GPU = os.environ.get("DGOR_REQUIRE_GPU") == "1"


def _no_gpu(reason: str):
    if REQUIRE_GPU:
        pytest.fail(f"DGOR_REQUIRE_GPU=1 but {reason}")
    pytest.skip(reason)


@pytest.fixture(scope="session")
def repo() -> Path:
    return REPO


@pytest.fixture(scope="session")
def refiner() -> "dgor_gpu.Refiner":
    try:
        return dgor_gpu.Refiner()
    except dgor_gpu.DeviceError as e:
        _no_gpu(f"no adapter: {e}")


@pytest.fixture(scope="session")
def f16_refiner() -> "dgor_gpu.Refiner":
    """The built-in weights with ``precision="f16"`` (f32 where this adapter cannot run it)."""
    try:
        return dgor_gpu.Refiner(precision="f16")
    except dgor_gpu.DeviceError as e:
        _no_gpu(f"no adapter: {e}")


@pytest.fixture(scope="session")
def fixture_refiner(repo) -> "dgor_gpu.Refiner":
    try:
        return dgor_gpu.Refiner(weights=repo / "tests" / "fixtures" / "weights.safetensors")
    except dgor_gpu.DeviceError as e:
        _no_gpu(f"no adapter: {e}")


@pytest.fixture(scope="session")
def fixture_f16_refiner(repo) -> "dgor_gpu.Refiner":
    try:
        return dgor_gpu.Refiner(
            weights=repo / "tests" / "fixtures" / "weights.safetensors", precision="f16"
        )
    except dgor_gpu.DeviceError as e:
        _no_gpu(f"no adapter: {e}")


@pytest.fixture(scope="session")
def cli(repo) -> Path:
    """The CLI binary that `cargo build --release` (or `cargo test --release`) made."""
    path = Path(os.environ.get("DGOR_CLI", repo / "target" / "release" / "dgor-gpu"))
    if not path.is_file():
        if REQUIRE_GPU:
            pytest.fail(f"{path} is missing: run `cargo build --release` first")
        pytest.skip(f"{path} is missing: run `cargo build --release` first")
    return path


@pytest.fixture(scope="session")
def sample(repo):
    """The README's sample frame, read with the binding's own readers."""
    samples = repo / "samples"
    return (
        dgor_gpu.read_left(samples / "left.png"),
        dgor_gpu.read_map(samples / "disp.exr"),
        dgor_gpu.read_map(samples / "depth.exr"),
    )
