#!/usr/bin/env bash
# Instructions per engine call, counted by callgrind: the measure of the
# engine's cost that does not move with the machine's load (wall time on a
# shared machine does; scripts/bench.sh reports that).
#
#   scripts/bench_instructions.sh [--build-dir DIR]
#
# Builds qfusion-engine-instructions (preset 'bench' unless DIR is given),
# runs it under valgrind --tool=callgrind with collection only inside the
# timed call, and prints a table: call, input rate, calls, instructions per
# call (inclusive of everything the call does, the sink's virtual call too).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

BUILD=""
while [[ $# -gt 0 ]]; do
  case "$1" in
    --build-dir) BUILD=$2; shift 2 ;;
    *) echo "bench_instructions.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
if [[ -z "$BUILD" ]]; then
  bash scripts/bootstrap.sh bench
  cmake --preset bench >/dev/null
  BUILD=build/bench
fi
cmake --build "$BUILD" --target qfusion-engine-instructions >&2
BIN=$BUILD/tests/bench/qfusion-engine-instructions
command -v valgrind >/dev/null || { echo "bench_instructions.sh: needs valgrind (apt-get install valgrind)" >&2; exit 2; }

OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
printf '%-24s %-8s %6s %9s %12s\n' call mode "rate" calls "instr/call"
count() {  # label kind rate mode function-pattern...
  local label=$1 kind=$2 rate=$3 mode=$4
  shift 4
  local toggles=()
  for f in "$@"; do toggles+=("--toggle-collect=$f"); done
  valgrind --tool=callgrind --collect-atstart=no "${toggles[@]}" \
    --callgrind-out-file="$OUT/cg.out" "$BIN" "$kind" "$rate" "$mode" >"$OUT/stdout" 2>"$OUT/stderr"
  local calls ir
  calls=$(awk '/^calls / { print $2 }' "$OUT/stdout")
  ir=$(awk '/Collected :/ { print $NF }' "$OUT/stderr")
  [[ -n "$calls" && -n "$ir" && "$calls" -gt 0 ]] || { cat "$OUT/stderr" >&2; exit 1; }
  printf '%-24s %-8s %6s %9s %12.1f\n' "$label" "$mode" "$rate" "$calls" "$(awk -v i="$ir" -v c="$calls" 'BEGIN { print i / c }')"
}
for mode in qfusion paper; do
  for rate in 200 4000; do
    count engine/on_classical classical "$rate" "$mode" '*timed_classical*'
    # A shot is its trigger and the readout that closes it (one call each).
    count engine/shot shot "$rate" "$mode" '*timed_trigger*' '*timed_readout*'
  done
done
