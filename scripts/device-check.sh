#!/usr/bin/env bash
# The one-shot GPU check: everything that matters about a GPU measured in one run of a few
# minutes, on a machine that has a Vulkan driver (and PyTorch, where present) but no Rust
# toolchain.
#
#   scripts/device-check.sh pack DIR   build here (cargo) and bundle into DIR, at most 64 MiB:
#                                      the CLI, the GPU test binaries, the golden fixtures, the
#                                      PyTorch reference and its timing code, and DIR/run.sh
#   DIR/run.sh OUT                     on the GPU machine: writes OUT/device-check.json (python3,
#                                      standard library only; PyTorch is used where importable)
#
# What run.sh measures (scripts/device_check.py): the adapters and their cooperative-matrix
# shapes (`dgor-gpu devices --json`); every kernel variant's golden-fixture test, the
# subgroup-size tests, the cooperative-matrix kernel's test (tests/coop_conv.rs) and the f16
# variants' golden test (tests/precision_f16.rs) on the picked adapter (on a GPU the whole
# variants, golden, subgroup, GPU-vs-CPU, coop and f16 test binaries); `dgor-gpu bench --json` at 640×512, 1280×1024 and 1920×1080 for every
# precision the build has; and, interleaved with it in rounds, PyTorch CUDA fp32 and fp16
# autocast of the same network (python/bench_torch.py). On a CPU adapter (lavapipe) it runs the
# golden-fixture tests only and fewer frames, so that a dry run here finishes in minutes.
#
#   DGOR_CHECK_ROUNDS=N   interleaved rounds per size (default 3 on a GPU, 1 on a CPU adapter)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
limit_mib=64

usage() {
  echo "usage: scripts/device-check.sh pack DIR" >&2
  exit 2
}
[ "${1:-}" = pack ] && [ -n "${2:-}" ] || usage
out=$2
if [ -e "$out" ] && [ -n "$(ls -A "$out" 2>/dev/null)" ]; then
  echo "device-check: $out exists and is not empty; give a new or empty folder" >&2
  exit 2
fi
mkdir -p "$out/bin" "$out/python"
out=$(cd "$out" && pwd)
cd "$root"

# The same cargo invocation as scripts/test.sh (packages and features), so it reuses that build;
# it builds the CLI too (the CLI tests run it).
tests=(variants golden_gpu subgroups gpu_vs_cpu coop_conv precision_f16)
echo "device-check: building the CLI and the test binaries (release)…" >&2
listing=$(cargo test --release -p dgor-gpu -p dgor-gpu-c --no-run --message-format=json)
executable() {
  printf '%s\n' "$listing" | python3 -c '
import json, sys
kind, name = sys.argv[1], sys.argv[2]
for line in sys.stdin:
    try:
        m = json.loads(line)
    except ValueError:
        continue
    t = m.get("target", {})
    # A bin target is listed twice, as itself and as its unit-test harness: take the binary.
    harness = kind == "bin" and m.get("profile", {}).get("test", False)
    if m.get("reason") == "compiler-artifact" and m.get("executable") and t.get("name") == name \
            and kind in t.get("kind", []) and m.get("package_id", "").find("dgor-gpu-c") < 0 \
            and not harness:
        print(m["executable"])
' "$1" "$2" | tail -n 1
}
for t in "${tests[@]}"; do
  exe=$(executable test "$t")
  [ -n "$exe" ] || { echo "device-check: no executable for test $t" >&2; exit 1; }
  cp "$exe" "$out/bin/$t"
done
cli=$(executable bin dgor-gpu)
[ -n "$cli" ] || { echo "device-check: no dgor-gpu executable" >&2; exit 1; }
cp "$cli" "$out/bin/dgor-gpu"
# Debug line tables are most of each binary's size; the check needs none of them.
strip "$out"/bin/* 2>/dev/null || echo "device-check: strip not found; binaries kept as built" >&2

cp -r tests/fixtures "$out/fixtures"
cp python/bench_torch.py "$out/python/"
mkdir -p "$out/python/dgornet"
cp python/dgornet/*.py "$out/python/dgornet/"
cp scripts/device_check.py "$out/device_check.py"
cat >"$out/run.sh" <<'EOF'
#!/usr/bin/env bash
# Runs the device check bundled beside this script: `run.sh OUT` writes OUT/device-check.json.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
command -v python3 >/dev/null || { echo "run.sh: python3 is needed (standard library only)" >&2; exit 2; }
exec python3 "$here/device_check.py" "$@"
EOF
chmod +x "$out/run.sh" "$out/bin/"*

# What the bundle was built from, for the JSON it will write.
{
  echo "{"
  echo "  \"commit\": \"$(git rev-parse HEAD 2>/dev/null || echo unknown)\","
  echo "  \"dirty\": $(if [ -n "$(git status --porcelain 2>/dev/null)" ]; then echo true; else echo false; fi),"
  echo "  \"built_on\": \"$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//')\","
  echo "  \"built_at\": \"$(date -u +%Y-%m-%dT%H:%M:%SZ)\","
  echo "  \"tests\": [$(printf '"%s",' "${tests[@]}" | sed 's/,$//')]"
  echo "}"
} >"$out/bundle.json"

bytes=$(du -sb "$out" | cut -f1)
mib=$(( (bytes + 1048575) / 1048576 ))
if [ "$mib" -gt "$limit_mib" ]; then
  echo "device-check: the bundle is $mib MiB, over the $limit_mib MiB limit" >&2
  du -sh "$out"/bin/* >&2
  exit 1
fi
echo "device-check: bundle in $out ($mib MiB of $limit_mib); on the GPU machine run: $out/run.sh OUT" >&2
