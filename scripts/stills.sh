#!/usr/bin/env bash
# Re-renders docs/img/xface-on-james.png: the eight Xface streams at their peak frame on the james scan.
# Usage: bash scripts/stills.sh [path/to/mpeg4face]   (run from the repository root)
set -euo pipefail
BIN=${1:-target/release/mpeg4face}
DATA=${MPEG4FACE_DATA:-../shared/data}
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
tiles=()
for name in anger beg disgust fear happy_for hate joy pride; do
  fap="$DATA/fap/xface/$name.fap"
  [ -f "$fap" ] || fap=$(ls "$DATA"/fap/xface/*"${name%_for}"*.fap | head -1)
  "$BIN" fap convert "$fap" -o "$TMP/$name.csv" >/dev/null
  # the peak frame: largest sum of |FAP| over the low-level FAPs (columns after frame and time)
  peak=$(grep -v '^#' "$TMP/$name.csv" | awk -F, 'NR>1 {s=0; for(i=3;i<=NF;i++){v=$i; if(v<0)v=-v; s+=v} if(s>best){best=s; f=NR-2}} END {print f+0}')
  mkdir -p "$TMP/$name"
  "$BIN" animate "$fap" --model james --size 256 --stills "$TMP/$name" --data "$DATA" >/dev/null
  tiles+=("$(ls "$TMP/$name"/*.png | sed -n "$((peak + 1))p")")
done
inputs=()
for t in "${tiles[@]}"; do inputs+=(-i "$t"); done
ffmpeg -loglevel error -y "${inputs[@]}" -filter_complex \
  "xstack=inputs=8:layout=0_0|w0_0|w0+w1_0|w0+w1+w2_0|0_h0|w0_h0|w0+w1_h0|w0+w1+w2_h0" \
  docs/img/xface-on-james.png
echo "wrote docs/img/xface-on-james.png"
