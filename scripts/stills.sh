#!/usr/bin/env bash
# Re-renders docs/img/xface-on-james.png and docs/img/xface-on-canonical.png: the eight Xface streams
# at their expression peak on the james scan and on the MediaPipe canonical face (the default model).
# Top row anger, beg, disgust, fear; bottom row happy-for, hate, joy, pride. 256-colour palette PNGs
# (error-diffusion dither) to keep the repository light: james 2.1 MB -> 0.63 MB.
# The frame is `mpeg4face animate --peak-still` (animate::player::expression_peak: the expression
# at its height, the mouth as closed as the speech allows, the eyes open), the same frame
# `cargo test -p animate --test xface_names` checks.
# Usage: bash scripts/stills.sh [path/to/mpeg4face]   (run from the repository root)
set -euo pipefail
BIN=${1:-target/release/mpeg4face}
DATA=${MPEG4FACE_DATA:-../shared/data}
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
for model in james canonical; do
  inputs=()
  for name in anger beg disgust fear happy-for hate joy pride; do
    "$BIN" animate "$DATA/fap/xface/$name.fap" --model "$model" --size 384 \
      --peak-still "$TMP/$model-$name.png" --data "$DATA"
    inputs+=(-i "$TMP/$model-$name.png")
  done
  ffmpeg -loglevel error -y "${inputs[@]}" -filter_complex \
    "xstack=inputs=8:layout=0_0|w0_0|w0+w1_0|w0+w1+w2_0|0_h0|w0_h0|w0+w1_h0|w0+w1+w2_h0,split[a][b];[a]palettegen=max_colors=256:stats_mode=full[p];[b][p]paletteuse=dither=sierra2_4a" \
    "docs/img/xface-on-$model.png"
  echo "wrote docs/img/xface-on-$model.png"
done
