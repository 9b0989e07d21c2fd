#!/usr/bin/env bash
# Expression transfer on the shared LivePortrait clips: `mpeg4face run` (no videos) on every clip for
# each FAP path / model — the defaults, `--model james`, the camera path with a nominal camera
# (focal length = frame width, principal point at the centre), and the fit (`--fit`, its own nominal
# camera) on the canonical face and on james — then one Markdown table per path of
# r and amplitude (min–median–max over the clips) per measure from each run's summary.json, and
# the blinks. Usage: scripts/transfer_table.sh [OUT_DIR] (default /tmp/mpeg4face-transfer);
# MPEG4FACE_BIN=path runs that binary instead of building the release one; TRANSFER_PATHS="fit
# fit-james" runs only those paths (default: all).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
out="${1:-/tmp/mpeg4face-transfer}"
data="${MPEG4FACE_DATA:-$root/../shared/data}"
# MPEG4FACE_BIN: a binary already built (default: build the release one)
bin="${MPEG4FACE_BIN:-$root/target/release/mpeg4face}"
if [ -z "${MPEG4FACE_BIN:-}" ]; then (cd "$root" && cargo build --release -q -p mpeg4face); fi
mkdir -p "$out"
clips=("$data"/video/liveportrait/d*.mp4)
for clip in "${clips[@]}"; do
  name="$(basename "$clip" .mp4)"
  size="$(ffprobe -v error -select_streams v:0 -show_entries stream=width,height -of csv=p=0 "$clip")"
  w="${size%,*}"; h="${size#*,}"
  cam="$out/camera-$name.json"
  python3 -c "import json,sys; w,h=int(sys.argv[1]),int(sys.argv[2]); print(json.dumps({'fx':w,'fy':w,'cx':(w-1)/2,'cy':(h-1)/2,'width':w,'height':h}))" "$w" "$h" > "$cam"
  for path in ${TRANSFER_PATHS:-default james camera fit fit-james}; do
    case "$path" in
      default) extra=() ;;
      james) extra=(--model james) ;;
      camera) extra=(--camera "$cam") ;;
      fit) extra=(--fit) ;;
      fit-james) extra=(--fit --model james) ;;
      *) echo "unknown path $path" >&2; exit 1 ;;
    esac
    "$bin" run "$clip" -o "$out/$path/$name" --no-video --data "$data" "${extra[@]}" >/dev/null 2>"$out/$path-$name.log" \
      || echo "$path $name: run failed, see $out/$path-$name.log" >&2
  done
done
python3 - "$out" <<'PY'
import json, sys, glob, os, statistics
out = sys.argv[1]
paths = [("default", "`run` defaults (learned mapper, canonical face)"),
         ("james", "`--model james` (the same FAPs on the james scan)"),
         ("camera", "`--camera` nominal camera (3-D recovery, canonical face)"),
         ("fit", "`--fit` (the fit through the canonical face, nominal camera)"),
         ("fit-james", "`--fit --model james` (the fit's FAPs on the james scan)")]
def rng(v):
    v = [x for x in v if x is not None]
    if not v:
        return "—"
    return f"{min(v):.2f} – {statistics.median(v):.2f} – {max(v):.2f}"
for key, title in paths:
    runs = sorted(glob.glob(os.path.join(out, key, "*", "summary.json")))
    reps = [json.load(open(p)).get("transfer") for p in runs]
    reps = [r for r in reps if r]
    if not reps:
        continue
    print(f"\n**{title}**, {len(reps)} clips:\n")
    print("| measure | r (min – median – max) | amplitude (min – median – max) |")
    print("|---|---|---|")
    names = [m["measure"] for m in reps[0]["measures"]] if reps else []
    for n in names:
        ms = [next(m for m in r["measures"] if m["measure"] == n) for r in reps]
        print(f"| `{n}` | {rng([m['r'] for m in ms])} | {rng([m['amplitude'] for m in ms])} |")
    ev = sum(r["blinks"]["events"] for r in reps)
    hit = sum(r["blinks"]["reached"] for r in reps)
    print(f"| blinks | {hit} of {ev} source eye closures reached the avatar's lids (≥ 80 % within ±2 frames) | |")
PY
