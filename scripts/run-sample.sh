#!/usr/bin/env bash
# Refines the shipped sample frame (samples/) with the built-in default weights and writes the
# refined disparity, the occlusion and a preview PNG under target/sample/.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup-vulkan.sh
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-/tmp}
mkdir -p target/sample
cargo run --release --quiet -- refine samples/left.png samples/disp.exr samples/depth.exr \
  -o target/sample/refined.exr --occlusion target/sample/occlusion.png \
  --preview target/sample/preview.png "$@"
cargo run --release --quiet -- eval --pred target/sample/refined.exr --gt samples/gt.exr \
  --coarse samples/disp.exr --mask samples/occluded.png
echo "outputs in target/sample/ (preview: target/sample/preview.png)"
