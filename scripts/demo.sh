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
echo "look at out/joy-curves.png (FAP curves) and out/joy.csv (open it in a spreadsheet)"
