#!/usr/bin/env bash
# Runs every test of the project: the Rust suite (CPU reference, GPU engine on whatever Vulkan
# adapter is present — lavapipe on a plain CPU), the Python reference's pytest suite, and the
# Python binding (built with `pip install ./bindings/python`) against the CLI and the fixtures.
#
#   DGOR_REQUIRE_GPU=1  make GPU tests fail instead of skip when no adapter exists (CI sets it)
#   DGOR_VENV=DIR       where the Python venv lives (default ~/.cache/dgor-gpu/venv)
#   DGOR_SKIP_PYTHON=1  run only the Rust tests
#   DGOR_SKIP_WIDE=1    skip the second, 512-bit lavapipe run (the whole Rust suite on an
#                       AVX-512 CPU, the kernel variants' golden tests elsewhere)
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
cargo test --release "${packages[@]}" --no-run
# Mesa's on-disk shader cache is keyed without llvmpipe's vector width (src/gpu/lavapipe.rs), so
# a pass at one width would run code cached at the other: each pass gets its own directory (for
# the first, the one the CLI picks itself), and the 512-bit pass below really tests 16 lanes.
cache_home=${XDG_CACHE_HOME:-$HOME/.cache}
user_cache=${MESA_SHADER_CACHE_DIR:-}
if [ -z "$user_cache" ]; then
  width_digits=$(printf %s "${LP_NATIVE_VECTOR_WIDTH:-}" | tr -cd 0-9)
  export MESA_SHADER_CACHE_DIR="$cache_home/dgor-gpu/mesa-shader-cache-${width_digits:+lp}${width_digits:-default}"
fi
# On some AVX-512 CPUs lavapipe's JIT code crashed (SIGSEGV, an aligned 64-byte store to a
# misaligned address) in every shader that reads a texture: seen 2026-12-18 with Mesa 25.0.7 /
# LLVM 15 on a VM reporting Intel family 6 model 167, with Mesa's default cache directory only
# (docs/PERFORMANCE.md, "The shader cache and the vector width"). examples/access_cost reads a
# texture; if it dies of SIGSEGV, the tests run with lavapipe's AVX-512 code off
# (GALLIUM_OVERRIDE_CPU_CAPS=avx keeps AVX2), and this says so. Any other failure of the probe is
# left to the tests.
if [ -z "${GALLIUM_OVERRIDE_CPU_CAPS:-}" ]; then
  set +e
  target/release/examples/access_cost >/dev/null 2>&1
  probe=$?
  set -e
  if [ "$probe" -eq 139 ]; then
    echo "test.sh: lavapipe crashed reading a texture with AVX-512 code on this CPU; running the tests with GALLIUM_OVERRIDE_CPU_CAPS=avx (README, Troubleshooting)" >&2
    export GALLIUM_OVERRIDE_CPU_CAPS=avx
  fi
fi
cargo test --release "${packages[@]}"
# The GPU suite again at 16-lane subgroups (llvmpipe's 512-bit mode), whatever width the run
# above used. On a CPU with AVX-512 that is the whole Rust suite (the engine, the CLI, bands,
# GPU-resident frames, the C binding: 3.3 min with a warm shader cache, 16.5 min cold beside a
# cargo build, on the 2-vCPU Zen 4 VM of docs/PERFORMANCE.md). Without AVX-512 (or with it masked off above) llvmpipe
# emulates the width, several times slower, so only the two tests of every kernel variant against
# the golden fixtures run twice; their first run compiles for minutes, later runs find the cache.
# The same packages as above, so cargo reuses that build (another package set unifies features
# differently and rebuilds the engine).
if [ "${DGOR_SKIP_WIDE:-0}" != 1 ]; then
  wide_cache=${user_cache:+$user_cache/lp512}
  wide_tests=(--test variants -- every_variant_matches_golden_fixtures shaders_run_at_the_adapters_subgroup_size)
  if [ -z "${GALLIUM_OVERRIDE_CPU_CAPS:-}" ] && grep -qw avx512f /proc/cpuinfo 2>/dev/null; then
    wide_tests=()
  fi
  echo "test.sh: the 512-bit lavapipe run: ${wide_tests[*]:-the whole Rust suite}" >&2
  LP_NATIVE_VECTOR_WIDTH=512 MESA_SHADER_CACHE_DIR="${wide_cache:-$cache_home/dgor-gpu/mesa-shader-cache-lp512}" \
    cargo test --release "${packages[@]}" "${wide_tests[@]}"
fi
if [ "${DGOR_SKIP_PYTHON:-0}" != 1 ]; then
  venv=${DGOR_VENV:-${XDG_CACHE_HOME:-$HOME/.cache}/dgor-gpu/venv}
  [ -x "$venv/bin/python" ] || python3 -m venv "$venv"
  "$venv/bin/pip" install -q -r python/requirements.txt
  # The two packages as a user installs them: the reference (`import dgornet`, no build step)
  # and the binding (`import dgor_gpu`, built by maturin with cargo into target/).
  "$venv/bin/pip" install -q --no-deps ./python
  "$venv/bin/pip" install -q ./bindings/python
  "$venv/bin/python" -m pytest -q python/ bindings/python/tests
fi
