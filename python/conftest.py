"""pytest setup for the dgornet reference: puts python/ on sys.path and pins torch to one
thread (the fixtures must be reproducible, and the CI machines are small)."""

import sys
from pathlib import Path

import pytest
import torch

PYTHON_DIR = Path(__file__).resolve().parent
sys.path.insert(0, str(PYTHON_DIR))
torch.set_num_threads(1)


@pytest.fixture(scope="session")
def fixtures_dir() -> Path:
    return PYTHON_DIR.parent / "tests" / "fixtures"
