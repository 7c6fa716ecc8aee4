#!/usr/bin/env bash
# Builds a minbase Debian 13 (trixie) chroot with Mesa 26 lavapipe from trixie-backports, whose
# lavapipe offers VK_KHR_cooperative_matrix (8×8×8 f16 at llvmpipe's default 256-bit width), so the
# cooperative-matrix kernels can be tested on a CPU. Host-built binaries run inside it through
# scripts/in-mesa26.sh. Idempotent: a finished chroot is left alone (a fast no-op); a build that was
# interrupted is discarded and started again. Uses the machine's own Debian mirror (the `URIs:` of
# /etc/apt/sources.list.d/debian.sources, else the first `deb` line of /etc/apt/sources.list).
#
#   DGOR_MESA26_DIR=DIR     where the chroot lives (default ~/.cache/dgor-gpu/mesa26-chroot)
#   DGOR_DEBIAN_MIRROR=URI  the Debian mirror to use instead of the machine's own
#
# Needs root (or sudo) for debootstrap and chroot; ~30 s and ~510 MB with a nearby mirror.
set -euo pipefail
if [ "$(id -u)" -ne 0 ]; then SUDO=sudo; else SUDO=; fi
dir=${DGOR_MESA26_DIR:-${XDG_CACHE_HOME:-$HOME/.cache}/dgor-gpu/mesa26-chroot}
stamp=$dir/.dgor-mesa26-ready
ready() { [ -f "$stamp" ] && compgen -G "$dir/usr/share/vulkan/icd.d/lvp_icd*.json" >/dev/null; }
if ready; then
  exit 0
fi

mkdir -p "$(dirname "$dir")"
# One build at a time; a second caller waits and then finds the chroot ready.
exec 9>"$dir.lock"
flock 9
if ready; then
  exit 0
fi

mirror=${DGOR_DEBIAN_MIRROR:-}
if [ -z "$mirror" ]; then
  mirror=$(awk '/^URIs:/ && $2 !~ /security/ { print $2; exit }' /etc/apt/sources.list.d/*.sources 2>/dev/null || true)
fi
if [ -z "$mirror" ]; then
  mirror=$(awk '$1 == "deb" && $2 !~ /security/ { for (i = 2; i <= NF; i++) if ($i ~ /:\/\//) { print $i; exit } }' \
    /etc/apt/sources.list 2>/dev/null || true)
fi
if [ -z "$mirror" ]; then
  echo "setup-mesa26.sh: no Debian mirror found in /etc/apt; set DGOR_DEBIAN_MIRROR" >&2
  exit 1
fi
if ! command -v debootstrap >/dev/null 2>&1; then
  echo "setup-mesa26.sh: installing debootstrap…" >&2
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq debootstrap >/dev/null
fi
keyring=/usr/share/keyrings/debian-archive-keyring.gpg
[ -f "$keyring" ] || keyring=

# The build happens in a staging directory that becomes the chroot only when complete, so a
# killed build never leaves a half-installed chroot that looks ready. debootstrap and apt run in
# a private mount namespace (unshare), so the file systems they mount there (/proc, /sys)
# vanish with them whatever kills them.
staging=$dir.staging
unmount_below() {
  # Mounts a build from before that namespace left behind: deepest first.
  findmnt -rn -o TARGET | awk -v root="$1/" 'index($0, root) == 1' | sort -r |
    while IFS= read -r m; do $SUDO umount -l "$m"; done
}
if [ -e "$staging" ]; then
  # An earlier build died. Never delete across file systems: a mount that is still there stays.
  unmount_below "$staging"
  $SUDO rm -rf --one-file-system "$staging"
fi
if [ -e "$dir" ]; then
  unmount_below "$dir"
  $SUDO rm -rf --one-file-system "$dir"
fi
start=$(date +%s)
echo "setup-mesa26.sh: debootstrap trixie from $mirror into $dir…" >&2
$SUDO unshare --mount --propagation private debootstrap --variant=minbase ${keyring:+--keyring="$keyring"} trixie "$staging" "$mirror" \
  >"$dir.log" 2>&1 || {
  echo "setup-mesa26.sh: debootstrap failed; its log: $dir.log" >&2
  tail -n 20 "$dir.log" >&2
  exit 1
}
printf 'deb %s trixie-backports main\n' "$mirror" | $SUDO tee "$staging/etc/apt/sources.list.d/backports.list" >/dev/null
echo "setup-mesa26.sh: mesa-vulkan-drivers from trixie-backports…" >&2
$SUDO unshare --mount --propagation private sh -euc '
  mount -t proc proc "$1/proc"
  chroot "$1" env DEBIAN_FRONTEND=noninteractive apt-get update -qq
  chroot "$1" env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq -t trixie-backports \
    --no-install-recommends mesa-vulkan-drivers libvulkan1
  chroot "$1" apt-get clean
  umount "$1/proc"
' sh "$staging" >>"$dir.log" 2>&1 || {
  echo "setup-mesa26.sh: installing Mesa failed; its log: $dir.log" >&2
  tail -n 20 "$dir.log" >&2
  exit 1
}
version=$($SUDO chroot "$staging" dpkg-query -W -f='${Version}' mesa-vulkan-drivers)
case "$version" in
  2[6-9].*|[3-9][0-9].*) ;;
  *)
    echo "setup-mesa26.sh: trixie-backports has mesa-vulkan-drivers $version, not 26 or newer" >&2
    exit 1
    ;;
esac
echo "$version" | $SUDO tee "$staging/.dgor-mesa26-ready" >/dev/null
$SUDO mv "$staging" "$dir"
size=$(du -sh --one-file-system "$dir" | cut -f1)
echo "setup-mesa26.sh: Mesa $version lavapipe in $dir ($size, $(($(date +%s) - start)) s)" >&2
