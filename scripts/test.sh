#!/usr/bin/env bash
# Runs every test of the project: the Rust suite (CPU reference, GPU engine on whatever Vulkan
# adapter is present — lavapipe on a plain CPU) and the Python reference's pytest suite.
#
#   DGOR_REQUIRE_GPU=1  make GPU tests fail instead of skip when no adapter exists (CI sets it)
#   DGOR_VENV=DIR       where the Python venv lives (default ~/.cache/dgor-gpu/venv)
#   DGOR_SKIP_PYTHON=1  run only the Rust tests
#   DGOR_SKIP_C=1       leave out the C binding (bindings/c: its unit tests, the header check,
#                       and examples/c built with cmake and compared with the CLI on the sample)
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup-vulkan.sh
packages=(-p dgor-gpu)
if [ "${DGOR_SKIP_C:-0}" != 1 ]; then
  scripts/setup-c.sh
  # One cargo invocation for both, so the engine and wgpu are built with one feature set;
  # bindings/c's example test compares with the target/release/dgor-gpu built here.
  packages+=(-p dgor-gpu-c)
fi
cargo test --release "${packages[@]}"
if [ "${DGOR_SKIP_PYTHON:-0}" != 1 ]; then
  venv=${DGOR_VENV:-${XDG_CACHE_HOME:-$HOME/.cache}/dgor-gpu/venv}
  [ -x "$venv/bin/python" ] || python3 -m venv "$venv"
  "$venv/bin/pip" install -q -r python/requirements.txt
  "$venv/bin/python" -m pytest -q python/
fi
