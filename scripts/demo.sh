#!/usr/bin/env bash
# The README's first command: install what is missing, build, and run the main job on the bundled sample.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cargo build --release -p mpeg4face
mkdir -p out
./target/release/mpeg4face fap info samples/xface-joy.fap
./target/release/mpeg4face fap plot samples/xface-joy.fap -o out/joy-curves.png
./target/release/mpeg4face fap convert samples/xface-joy.fap -o out/joy.csv
# The generic face (MediaPipe canonical mesh) is read from ../shared/data/models3d.
./target/release/mpeg4face animate samples/xface-joy.fap --model canonical -o out/joy.mp4 --glb out/joy.glb
echo "look at out/joy-curves.png (FAP curves), out/joy.csv (a spreadsheet), out/joy.mp4 (the animation), out/joy.glb (glTF)"
