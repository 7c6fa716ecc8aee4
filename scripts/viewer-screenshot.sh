#!/usr/bin/env bash
# Runs the viewer under Xvfb (lavapipe is enough) and saves a screenshot of its window.
#   scripts/viewer-screenshot.sh OUT.png [viewer args…]
#   scripts/viewer-screenshot.sh docs/figures/viewer.png         the four panels
#   scripts/viewer-screenshot.sh docs/figures/viewer-3d.png --3d  the refined surface in 3D
# The viewer is built into $CARGO_TARGET_DIR (default target/).
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:?usage: scripts/viewer-screenshot.sh OUT.png [viewer args]}
shift
command -v Xvfb >/dev/null && command -v import >/dev/null && command -v xwininfo >/dev/null || {
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq xvfb imagemagick \
    x11-utils libx11-6 libxcursor1 libxrandr2 libxi6 libxkbcommon-x11-0 >/dev/null
}
scripts/setup-vulkan.sh
cargo build --release --example viewer
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-/tmp}
display=:$((90 + RANDOM % 9))
Xvfb "$display" -screen 0 1024x768x24 >/dev/null 2>&1 &
xvfb=$!
trap 'kill $xvfb 2>/dev/null || true' EXIT
sleep 1
DISPLAY=$display "${CARGO_TARGET_DIR:-target}/release/examples/viewer" --frames 1000000 "$@" &
viewer=$!
# Wait until the viewer has presented a few frames (its title counts them), so that the frame
# times on screen have been read back.
for _ in $(seq 1 600); do
  sleep 1
  title=$(DISPLAY=$display xwininfo -root -tree 2>/dev/null | grep -o 'frame [0-9]*' | head -1 || true)
  [ "${title#frame }" != "$title" ] && [ "${title#frame }" -ge 6 ] && break
done
geometry=$(DISPLAY=$display xwininfo -root -tree | grep 'dgor-gpu viewer' | grep -o '[0-9]*x[0-9]*+[0-9]*+[0-9]*' | head -1)
DISPLAY=$display import -window root -crop "${geometry%%+*}+0+0" "$out"
kill $viewer 2>/dev/null || true
echo "saved $out ($geometry): $(DISPLAY=$display xwininfo -root -tree 2>/dev/null | grep -o 'dgor-gpu viewer[^"]*' | head -1)"
