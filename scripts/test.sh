#!/usr/bin/env bash
# Runs every test of the project: the Rust suite (CPU reference, GPU engine on whatever Vulkan
# adapter is present — lavapipe on a plain CPU, at 8-, 4- and 16-lane subgroups), the Python
# reference's pytest suite, and the Python binding (an abi3 wheel built by maturin, installed in a
# fresh venv with no Rust toolchain on PATH) against the CLI and the fixtures.
#
#   DGOR_REQUIRE_GPU=1  make GPU tests fail instead of skip when no adapter exists (CI sets it)
#   DGOR_VENV=DIR       where the Python venv lives (default ~/.cache/dgor-gpu/venv)
#   DGOR_SKIP_PYTHON=1  run only the Rust tests
#   DGOR_SKIP_WIDE=1    skip the 512-bit lavapipe run (16-lane subgroups: the whole Rust suite
#                       on an AVX-512 CPU, the kernel variants' golden tests elsewhere)
#   DGOR_SKIP_NARROW=1  skip the 128-bit lavapipe run (4-lane subgroups: the whole Rust suite,
#                       on the direct kernels)
#   DGOR_SKIP_C=1       leave out the C binding (bindings/c: its unit tests, the header check,
#                       and examples/c built with cmake and compared with the CLI on the sample)
#   DGOR_SKIP_MESA26=1  skip the cooperative-matrix tests on Mesa 26 lavapipe (a Debian 13 chroot
#                       that scripts/setup-mesa26.sh builds once: needs root and the apt mirror)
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
# misaligned address) in every shader that reads a texture: seen with Mesa 25.0.7 / LLVM 15 on an
# Intel CPU (family 6 model 167), with Mesa's default cache directory only (docs/PERFORMANCE.md,
# "The shader cache and the vector width"). examples/access_cost reads a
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
# The cooperative-matrix tests on Mesa 26 lavapipe, which offers VK_KHR_cooperative_matrix (the
# host's Mesa 25 does not, so there they skip): the kernel alone (coop_conv) and every f16 plan
# variant, the cooperative ones at tile edges 8 and 16 included (precision_f16), built above and
# run inside the chroot of scripts/setup-mesa26.sh at llvmpipe's default width, where skipping
# is a failure. About a minute once the chroot exists; building it takes 1–2 min and ~510 MB.
if [ "${DGOR_SKIP_MESA26:-0}" != 1 ]; then
  scripts/setup-mesa26.sh
  coop_tests=$(cargo test --release "${packages[@]}" --no-run --message-format=json 2>/dev/null |
    python3 -c 'import json, sys
for m in map(json.loads, sys.stdin):
    if m.get("reason") == "compiler-artifact" and m["target"]["name"] in ("coop_conv", "precision_f16") and m.get("executable"):
        print(m["executable"])')
  if [ -z "$coop_tests" ]; then
    echo "test.sh: no coop_conv or precision_f16 test binary was built" >&2
    exit 1
  fi
  echo "test.sh: the cooperative-matrix tests on Mesa 26 lavapipe (scripts/in-mesa26.sh)" >&2
  for coop_test in $coop_tests; do
    env -u LP_NATIVE_VECTOR_WIDTH DGOR_REQUIRE_COOP=1 scripts/in-mesa26.sh "$coop_test"
  done
fi
# The GPU suite again at 16-lane subgroups (llvmpipe's 512-bit mode), whatever width the run
# above used. On a CPU with AVX-512 that is the whole Rust suite (the engine, the CLI, bands,
# GPU-resident frames, the C binding: minutes with a warm shader cache, several times that cold).
# Without AVX-512 (or with it masked off above) llvmpipe
# emulates the width, several times slower, so only the two tests of every kernel variant against
# the golden fixtures run twice; their first run compiles for minutes, later runs find the cache.
# The same packages as above, so cargo reuses that build (another package set unifies features
# differently and rebuilds the engine).
# The whole Rust suite again at 4-lane subgroups (llvmpipe's 128-bit mode, native on every x86-64
# CPU), below the 8 lanes the subgroup kernels broadcast from: the plan must run the direct
# kernels there, refuse Tiled and Winograd, and every test must still pass (tests/subgroups.rs,
# ARCHITECTURE.md "Subgroup sizes"; about 2 min with a warm shader cache on 2 vCPUs).
if [ "${DGOR_SKIP_NARROW:-0}" != 1 ]; then
  narrow_cache=${user_cache:+$user_cache/lp128}
  echo "test.sh: the 128-bit lavapipe run (4-lane subgroups): the whole Rust suite" >&2
  LP_NATIVE_VECTOR_WIDTH=128 MESA_SHADER_CACHE_DIR="${narrow_cache:-$cache_home/dgor-gpu/mesa-shader-cache-lp128}" \
    cargo test --release "${packages[@]}"
fi
if [ "${DGOR_SKIP_WIDE:-0}" != 1 ]; then
  wide_cache=${user_cache:+$user_cache/lp512}
  wide_tests=(--test variants --test subgroups -- every_variant_matches_golden_fixtures shaders_run_at_the_adapters_subgroup_size the_plan_follows_the_devices_subgroup_size)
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
  # The PyTorch reference as a user installs it (`import dgornet`, no build step), and its tests
  # (the README-table check among them).
  "$venv/bin/pip" install -q --no-deps ./python
  "$venv/bin/python" -m pytest -q python/
  # The binding as a user without a Rust toolchain gets it: maturin builds one abi3 wheel here
  # (with cargo, into target/), and a fresh venv installs that wheel and runs the binding's tests
  # with no cargo or rustc on its PATH, so nothing can be built from source there.
  "$venv/bin/pip" install -q "maturin==1.16.0"
  wheel_tmp=$(mktemp -d "${TMPDIR:-/tmp}/dgor-wheel.XXXXXX")
  trap 'rm -rf "$wheel_tmp"' EXIT
  "$venv/bin/maturin" build --release --quiet -m bindings/python/Cargo.toml \
    -i "$venv/bin/python" --out "$wheel_tmp/dist"
  wheel=$(ls "$wheel_tmp"/dist/dgor_gpu-*-abi3-*.whl)
  no_rust_path=
  IFS=: read -ra path_dirs <<<"$PATH"
  for dir in "${path_dirs[@]}"; do
    [ -n "$dir" ] && { [ -e "$dir/cargo" ] || [ -e "$dir/rustc" ]; } && continue
    no_rust_path=${no_rust_path:+$no_rust_path:}$dir
  done
  python3 -m venv "$wheel_tmp/venv"
  # The binding's test dependencies, at the versions python/requirements.txt pins.
  test_deps=$(grep -E '^(numpy|pytest|safetensors|tifffile|opencv-python-headless|ray)==' python/requirements.txt)
  # shellcheck disable=SC2086 # one requirement per word
  PATH="$wheel_tmp/venv/bin:$no_rust_path" "$wheel_tmp/venv/bin/pip" install -q "$wheel" $test_deps
  PATH="$wheel_tmp/venv/bin:$no_rust_path" "$wheel_tmp/venv/bin/python" - <<'PY'
import shutil, sys
import dgor_gpu
assert dgor_gpu.__file__.startswith(sys.prefix), f"dgor_gpu from {dgor_gpu.__file__}, not the wheel"
assert shutil.which("cargo") is None and shutil.which("rustc") is None, "a Rust toolchain is on PATH"
print(f"test.sh: dgor_gpu {dgor_gpu.__version__} from {dgor_gpu.__file__}, no Rust toolchain on PATH")
PY
  PATH="$wheel_tmp/venv/bin:$no_rust_path" "$wheel_tmp/venv/bin/python" -m pytest -q bindings/python/tests
fi
