#!/usr/bin/env bash
# Runs the ignored measurement tests behind the figures in docs/BENCHMARKS.md, one after the other in
# release mode, and prints one table of every figure they check: measured, published, bound, verdict.
# Each test fails when a figure leaves its bound, so this script exits non-zero on a regression.
#
#   bash scripts/measure.sh            # every measurement (about 90 minutes on a loaded 2-core machine; the rescue stage alone 20-30)
#   bash scripts/measure.sh --list     # the measurements, with their rough duration
#   bash scripts/measure.sh NAME...    # only these (names as --list prints them)
#
# Needs the shared data folder beside the repository (../shared/data). Logs go to
# ${MEASURE_LOG_DIR:-target/measure}/NAME.log.
set -uo pipefail
cd "$(dirname "$0")/.."

# name | test file | test function | rough duration on the shared 2-core machine at load 8-11
MEASUREMENTS=(
  "smoother_jitter_table|tracker|smoother_jitter_table|15 min"
  "iris_jitter_on_real_clips|tracker|iris_jitter_on_real_clips|1 min"
  "mesh_jitter|mesh_tracking|mesh_jitter_beside_ert|3 min"
  "seeta|detect|measure_seeta_on_full_data|6 min"
  "seeta_then_haar|detect|measure_fallback_on_full_data|5 min"
  "haar|detect|measure_haar_on_full_data|10 min"
  "seeta_thresholds|detect|sweep_seeta_score_threshold|7 min"
  "hog|hog_dlib|measure_hog_on_full_data|5 min"
  "hog_then_seeta|hog_dlib|measure_hog_then_seeta|8 min"
  "seeta_hog_haar|hog_dlib|measure_seeta_then_hog_then_haar|5 min"
  "rescue|rescue|measure_rescue_on_full_data|20-30 min"
  "iris_synthetic|lib|iris::tests::measure|1 min"
  "iris_stability|lib|iris::tests::measure_stability|2 min"
  "c2f|lib|c2f::tests::measure|2 min"
  "asm_search|lib|asm::tests::sweep_search|a few min"
  "self_model|self_model|measure_self_model_against_two_photos|2 min"
  "transfer_fit|transfer_fit|measure_fit_transfer_on_liveportrait|5 min"
)

if [[ "${1:-}" == "--list" ]]; then
  printf '%-28s %-10s %-36s %s\n' NAME FILE TEST DURATION
  for m in "${MEASUREMENTS[@]}"; do
    IFS='|' read -r name file test dur _ <<<"$m"
    printf '%-28s %-10s %-36s %s\n' "$name" "$file" "$test" "$dur"
  done
  exit 0
fi

selected=()
if [[ $# -eq 0 ]]; then
  selected=("${MEASUREMENTS[@]}")
else
  for want in "$@"; do
    found=""
    for m in "${MEASUREMENTS[@]}"; do
      [[ "${m%%|*}" == "$want" ]] && selected+=("$m") && found=1
    done
    [[ -n "$found" ]] || { echo "unknown measurement: $want (see --list)" >&2; exit 1; }
  done
fi

if [[ ! -d ../shared/data ]]; then
  echo "the shared data folder ../shared/data is missing beside the repository" >&2
  exit 1
fi

logs="${MEASURE_LOG_DIR:-${CARGO_TARGET_DIR:-target}/measure}"
mkdir -p "$logs"
failed=()
summary=()
for m in "${selected[@]}"; do
  IFS='|' read -r name file test dur <<<"$m"
  if [[ "$file" == lib ]]; then target=(--lib); else target=(--test "$file"); fi
  # --workspace, not -p track: the workspace's unified features, so the release build of the whole
  # workspace is reused instead of a second build of track and its dependencies.
  echo "== $name: cargo test --workspace --release ${target[*]} -- --ignored --exact $test --nocapture (about $dur)"
  start=$(date +%s)
  cargo test -q --workspace --release "${target[@]}" -- --ignored --exact "$test" --nocapture >"$logs/$name.log" 2>&1
  rc=$?
  secs=$(( $(date +%s) - start ))
  if [[ $rc -eq 0 ]]; then verdict=passed; else verdict=FAILED; failed+=("$name"); fi
  echo "   $verdict in ${secs} s, log $logs/$name.log"
  summary+=("| $name | $verdict | ${secs} s |")
done

echo
echo "| figure | measured | published | bound | verdict |"
echo "|---|---|---|---|---|"
for m in "${selected[@]}"; do
  IFS='|' read -r name _ <<<"$m"
  grep -h $'^FIGURE\t' "$logs/$name.log" 2>/dev/null \
    | awk -F'\t' '{ printf "| %s | %s | %s | %s | %s |\n", $2, $3, $4, $5, $6 }'
done
echo
echo "| measurement | result | time |"
echo "|---|---|---|"
printf '%s\n' "${summary[@]}"

if [[ ${#failed[@]} -gt 0 ]]; then
  echo
  echo "failed: ${failed[*]} (the assertion messages are at the end of each log)"
  exit 1
fi
