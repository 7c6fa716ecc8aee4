#!/usr/bin/env bash
# Runs a host-built command inside the Mesa 26 lavapipe chroot of scripts/setup-mesa26.sh (which
# it runs first; a no-op once the chroot exists):
#
#   scripts/in-mesa26.sh "$CARGO_TARGET_DIR"/release/deps/coop_conv-HASH --nocapture
#
# The repository and the cargo target directory are bind-mounted at their host paths, so host
# paths (the binary, CARGO_MANIFEST_DIR, fixtures) work unchanged, and the command starts in the
# current directory when that lies inside one of them. A command given as a path elsewhere gets
# its directory bound as well. Every mount (proc, /sys, /dev, the two
# binds, a private /tmp) is made in a private mount namespace: two runs can overlap without
# seeing each other's mounts, and a run that is killed leaves nothing mounted behind, because
# the namespace dies with its last process. The trap unmounts explicitly all the same and
# removes the run's temporary directory.
#
# The environment inside is minimal: PATH, HOME and XDG_RUNTIME_DIR (the private /tmp),
# MESA_SHADER_CACHE_DIR (a cache of its own in the chroot, one per llvmpipe width: Mesa's cache
# key ignores the width), and the caller's RUST_*, DGOR_*, WGPU_*, LP_*, GALLIUM_*, MESA_*, VK_*,
# LLVMPIPE_* and CARGO_* variables.
#
#   DGOR_MESA26_DIR=DIR   the chroot (default ~/.cache/dgor-gpu/mesa26-chroot)
set -euo pipefail
if [ $# -eq 0 ]; then
  echo "usage: scripts/in-mesa26.sh COMMAND [ARGS...]" >&2
  exit 2
fi
repo=$(cd "$(dirname "$0")/.." && pwd -P)
"$repo/scripts/setup-mesa26.sh"
if [ "$(id -u)" -ne 0 ]; then SUDO=sudo; else SUDO=; fi
dir=${DGOR_MESA26_DIR:-${XDG_CACHE_HOME:-$HOME/.cache}/dgor-gpu/mesa26-chroot}
dir=$(cd "$dir" && pwd -P)
target=${CARGO_TARGET_DIR:-$repo/target}
mkdir -p "$target"
target=$(cd "$target" && pwd -P)

# The run's /tmp, named by this shell's pid; those of runs that were killed (no trap ran) go
# when the next run starts.
runs=$dir.runs
mkdir -p "$runs"
for stale in "$runs"/run-*; do
  [ -d "$stale" ] || continue
  kill -0 "${stale##*-}" 2>/dev/null || rm -rf --one-file-system "$stale"
done
run_tmp=$runs/run-$$
rm -rf --one-file-system "$run_tmp"
mkdir -m 1777 "$run_tmp"
cleanup() { rm -rf --one-file-system "$run_tmp"; }
trap cleanup EXIT

width=$(printf %s "${LP_NATIVE_VECTOR_WIDTH:-}" | tr -cd 0-9)
cache=/var/cache/dgor-mesa-shader-cache-lp${width:-default}
vars=(PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin HOME=/tmp XDG_RUNTIME_DIR=/tmp
  MESA_SHADER_CACHE_DIR="$cache")
while IFS= read -r name; do
  case "$name" in
    MESA_SHADER_CACHE_DIR) ;;
    RUST_*|DGOR_*|WGPU_*|LP_*|GALLIUM_*|MESA_*|VK_*|LLVMPIPE_*|CARGO_*) vars+=("$name=${!name}") ;;
  esac
done < <(compgen -e)
cwd=$(pwd -P)
case "$cwd/" in
  "$repo"/*|"$target"/*) ;;
  *) cwd=$repo ;;
esac
# A command given as a path outside both (another target directory) gets its directory bound too.
extra=
if [ -f "$1" ]; then
  extra=$(cd "$(dirname "$1")" && pwd -P)
  case "$extra/" in
    "$repo"/*|"$target"/*) extra= ;;
  esac
fi

# Inside the namespace: mount, run, and unmount on any exit (the namespace would drop the
# mounts anyway). `exec` is avoided so the trap runs after the command.
inner='
set -eu
dir=$1 repo=$2 target=$3 run_tmp=$4 cwd=$5 cache=$6 extra=$7
shift 7
mounted=""
unmount() {
  for m in $mounted; do umount -R "$m" 2>/dev/null || umount -l "$m" 2>/dev/null || true; done
}
trap unmount EXIT
mnt() { mount "$@"; eval "m=\${$#}"; mounted="$m $mounted"; }
mount --make-rprivate /
mnt -t proc proc "$dir/proc"
mnt --rbind /sys "$dir/sys"
mnt --rbind /dev "$dir/dev"
mkdir -p "$dir$repo" "$dir$target" "$dir$cache"
mnt --bind "$repo" "$dir$repo"
if [ ! -d "$dir$target/." ] || [ "$(stat -c %d:%i "$target")" != "$(stat -c %d:%i "$dir$target")" ]; then
  mnt --bind "$target" "$dir$target"
fi
if [ -n "$extra" ]; then
  mkdir -p "$dir$extra"
  mnt --bind "$extra" "$dir$extra"
fi
mnt --bind "$run_tmp" "$dir/tmp"
status=0
chroot "$dir" sh -c "cd \"\$0\" && exec \"\$@\"" "$cwd" "$@" || status=$?
exit $status
'
status=0
$SUDO unshare --mount --propagation private sh -c "$inner" sh "$dir" "$repo" "$target" "$run_tmp" \
  "$cwd" "$cache" "$extra" env -i "${vars[@]}" "$@" || status=$?
exit $status
