#!/usr/bin/env bash
# The README's first command: install what is missing, build, and run the main job on the bundled sample.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cargo build --release -p mpeg4face
bin="${CARGO_TARGET_DIR:-target}/release/mpeg4face"
mkdir -p out
# The whole system on the sample clip (../shared/data/video/carphone.mp4): track, FAPs, .fap, glTF,
# ARKit CSV, overlay and side-by-side videos, FAP curves, summary.json, in out/demo.
"$bin" demo -o out/demo
"$bin" fap info samples/xface-joy.fap
"$bin" fap plot samples/xface-joy.fap -o out/joy-curves.png
"$bin" fap convert samples/xface-joy.fap -o out/joy.csv
# The generic face (MediaPipe canonical mesh) is read from ../shared/data/models3d.
"$bin" animate samples/xface-joy.fap --model canonical -o out/joy.mp4 --glb out/joy.glb
echo "look at out/demo/side_by_side.mp4 (video | animated face), out/demo/faps.png, out/demo/summary.json"
echo "and at out/joy-curves.png (FAP curves), out/joy.csv (a spreadsheet), out/joy.mp4 (the animation), out/joy.glb (glTF)"
