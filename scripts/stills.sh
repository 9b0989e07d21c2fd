#!/usr/bin/env bash
# Re-renders docs/img/xface-on-james.png and docs/img/xface-on-canonical.png: the eight Xface streams
# at their peak frame on the james scan and on the MediaPipe canonical face (the default model).
# Usage: bash scripts/stills.sh [path/to/mpeg4face]   (run from the repository root)
set -euo pipefail
BIN=${1:-target/release/mpeg4face}
DATA=${MPEG4FACE_DATA:-../shared/data}
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
for model in james canonical; do
  tiles=()
  for name in anger beg disgust fear happy_for hate joy pride; do
    fap="$DATA/fap/xface/$name.fap"
    [ -f "$fap" ] || fap=$(ls "$DATA"/fap/xface/*"${name%_for}"*.fap | head -1)
    "$BIN" fap convert "$fap" -o "$TMP/$name.csv" >/dev/null
    # the expression's peak frame: largest sum of |FAP| over the expression's low-level FAPs — not
    # the head and eyeball rotations (angles, in much larger units) nor the eyelid closures (blinks)
    # — less half the sum over the FAPs speech drives (jaw opening, vertical lip motion), so the
    # still shows the expression rather than a syllable; among the frames where the eyes are open
    # (close_t_l_eyelid below half the iris)
    peak=$(grep -v '^#' "$TMP/$name.csv" | awk -F, '
      NR == 1 { for (i = 3; i <= NF; i++) {
                  skip[i] = ($i ~ /eyeball|^head_|eyelid/)
                  speech[i] = ($i ~ /^(open_jaw|lower_t_midlip|raise_b_midlip|lower_t_lip_|raise_b_lip_)/)
                  if ($i == "close_t_l_eyelid") lid = i }
                best = -1e9; next }
      { if (lid && $lid > 512) next
        s = 0; for (i = 3; i <= NF; i++) if (!skip[i]) { v = $i; if (v < 0) v = -v; s += speech[i] ? -0.5 * v : v }
        if (s > best) { best = s; f = NR - 2 } }
      END { print f + 0 }')
    mkdir -p "$TMP/$model-$name"
    "$BIN" animate "$fap" --model "$model" --size 256 --stills "$TMP/$model-$name" --data "$DATA" >/dev/null
    tiles+=("$(ls "$TMP/$model-$name"/*.png | sed -n "$((peak + 1))p")")
    echo "$model $name: peak frame $peak"
  done
  inputs=()
  for t in "${tiles[@]}"; do inputs+=(-i "$t"); done
  ffmpeg -loglevel error -y "${inputs[@]}" -filter_complex \
    "xstack=inputs=8:layout=0_0|w0_0|w0+w1_0|w0+w1+w2_0|0_h0|w0_h0|w0+w1_h0|w0+w1+w2_h0" \
    "docs/img/xface-on-$model.png"
  echo "wrote docs/img/xface-on-$model.png"
done
