#!/usr/bin/env bash
# Renders every image the documentation links to into docs/images/, with the release binary
# of this tree. Run it from anywhere after a change that alters images:
#   bash scripts/docs-images.sh
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
w=target/release/whitted
out=docs/images
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$out"

# The built-in scene at its own size and samples (what `cargo run --release` writes).
"$w" render -o "$out/default.png"
"$w" render scenes/shapes.toml -o "$out/shapes.png" --width 640 --height 360
for s in antialiasing adaptive depth_of_field motion_blur soft_lights fresnel_glass camera_motion; do
  "$w" render "scenes/$s.toml" -o "$out/$s.png" --width 400 --height 225
done

# Looking inside a render: a pixel's ray tree, two AOVs and the heatmap, on the lecture scene.
"$w" explain scenes/lecture.toml --pixel 200,120 --width 480 --height 270 --format svg \
  -o "$out/explain.svg"
"$w" render scenes/lecture.toml -o "$tmp/lecture.png" --width 480 --height 270 --samples 1 \
  --aov normal --aov tree-depth
mv "$tmp/normal.png" "$out/aov-normal.png"
mv "$tmp/tree-depth.png" "$out/aov-tree-depth.png"
"$w" render scenes/lecture.toml -o "$tmp/lecture.png" --width 480 --height 270 --samples 1 \
  --accel grid --heatmap "$out/heatmap.png"
ls -l "$out"
