#!/usr/bin/env bash
# Reference outputs for refactors that must keep the bits: records what the
# simulator, the studies and the replay tool write for fixed inputs, and
# compares two such records byte for byte.
#
#   scripts/reference_outputs.sh record DIR [BUILD_DIR]   write the set into DIR
#   scripts/reference_outputs.sh compare REF NEW          byte-for-byte; exit 1 on a difference
#   scripts/reference_outputs.sh check REF [BUILD_DIR]    record into a temporary dir, compare with REF
#   scripts/reference_outputs.sh daemon DIR QFUSIOND      only the daemon/ set, with a given (older) qfusiond
#
# BUILD_DIR defaults to build/host (configured and built here when it is the
# default). The set, each with fixed seeds:
#   mc-figs6-8.{json,csv}      qfusion-sim montecarlo --study figs6-8 (both cases, 1000 runs x 1000 s)
#   mc-vibration.{json,csv}    the vibration stress study, 50 runs
#   run-qfusion.csv(.shots.csv), run-paper.csv(.shots.csv)
#                              qfusion-sim run in both modes, 1000 s, every 10th sample
#   faults.csv, faults.md      the fault campaign, 2 seeds x 1000 s per fault
#   replay/...                 the replay outputs of tests/cross's recording, clean and with its
#                              injected wire faults (bad CRCs, unknown id, repeat, garbage line,
#                              missing and glitch edges)
#   daemon/...                 qfusiond --backend sim on platform/examples/qfusiond.toml, 300 s as fast
#                              as possible: stdout (--print all), --stats (wall_s, cpu_s dropped), --record
# What a run measures about itself (wall time, speed, peak RSS) is dropped
# from the record, so two records of the same code compare equal.
# A few minutes on two cores.
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."
ROOT=$(pwd)

usage() { sed -n '6,9p' "$0" | sed 's/^# \{0,1\}//' >&2; exit 2; }

build_tools() {
  local build=$1
  if [[ "$build" == build/host ]]; then
    cmake --preset host >/dev/null
  fi
  cmake --build "$build" --target qfusion-sim qfusion-replay qfusion-sim-record qfusiond >&2
}

# The daemon's simulated backend: what it prints, counts and records.
record_daemon() {
  local out=$1/daemon qfusiond=$2
  mkdir -p "$out"
  "$qfusiond" --config "$ROOT/platform/examples/qfusiond.toml" --backend sim --pacing 0 --duration 300 \
              --print all --record "$out/rec" --stats "$out/stats.txt" >"$out/stdout.txt" 2>/dev/null
  sed -i -E '/^(wall_s|cpu_s) /d' "$out/stats.txt"
}

record() {
  local out=$1 build=${2:-build/host}
  build_tools "$build"
  build=$(cd "$build" && pwd)
  local sim=$build/sim/qfusion-sim
  mkdir -p "$out"
  out=$(cd "$out" && pwd)
  echo "reference_outputs: recording into $out" >&2
  # Two worker threads: the reduction is ordered, so the thread count must
  # not matter (compare a record made with another count to check that).
  "$sim" montecarlo --study figs6-8 --seed 1 --threads 2 --quiet --out "$out/mc-figs6-8"
  "$sim" montecarlo --study vibration --runs 50 --seed 1 --threads 2 --quiet --out "$out/mc-vibration"
  for mode in qfusion paper; do
    "$sim" run --mode "$mode" --seed 1 --duration 1000 --csv "$out/run-$mode.csv" --csv-every 10 --quiet
  done
  "$sim" faults --seeds 2 --duration 1000 --threads 2 --markdown --csv "$out/faults.csv" >"$out/faults.md" || {
    rc=$?
    # The campaign's exit code says whether its goals were met; the table is
    # the output either way.
    echo "reference_outputs: note: qfusion-sim faults exited $rc (goals missed); its table is kept" >&2
    echo "exit $rc" >>"$out/faults.md"
  }
  # What a run measures about itself (wall time, speed, RSS) is not output:
  # the JSON's run_info and the campaign's wall/CPU line are dropped. Python
  # writes floats as their shortest round-trip form, so this keeps the bits.
  local j
  for j in "$out"/mc-*.json; do
    python3 -c 'import json, sys
d = json.load(open(sys.argv[1]))
d.pop("run_info", None)
json.dump(d, open(sys.argv[1], "w"), indent=1)' "$j"
  done
  sed -i -E 's/; wall [0-9.]+ s, CPU [0-9.]+ s$//' "$out/faults.md"
  # The cross test's recording and faults, both sides native.
  local work=$out/.replay-work
  cmake -DREF_REPLAY="$build/platform/app/qfusion-replay" -DREPLAY="$build/platform/app/qfusion-replay" \
        -DREF_RECORD="$build/platform/app/qfusion-sim-record" -DRECORD="$build/platform/app/qfusion-sim-record" \
        -DREF_SIM="$sim" -DSIM="$sim" -DEMULATOR= \
        -DCONFIG="$ROOT/tests/cross/replay_config.toml" -DFD_RECORDING="$ROOT/tests/cross/fd_recording" -DWORK="$work" \
        -P "$ROOT/tests/cross/replay_identical.cmake" >/dev/null
  mkdir -p "$out/replay"
  local f
  for f in rec/can.log rec/gpio.log faulty_can.log faulty_gpio.log out.log fused.csv fused.csv.shots.csv \
           replay.txt out_faulty.log fused_faulty.csv fused_faulty.csv.shots.csv replay_faulty.txt; do
    cp "$work/native/$f" "$out/replay/$(echo "$f" | tr / _)"
  done
  rm -rf "$work"
  record_daemon "$out" "$build/platform/app/qfusiond"
  echo "reference_outputs: $(find "$out" -type f | wc -l) files in $out" >&2
}

compare() {
  local ref=$1 new=$2 bad=0 n=0 f
  [[ -d "$ref" && -d "$new" ]] || { echo "reference_outputs: compare needs two directories" >&2; exit 2; }
  while IFS= read -r f; do
    n=$((n + 1))
    if [[ ! -f "$new/$f" ]]; then
      echo "MISSING  $f" >&2; bad=$((bad + 1))
    elif ! cmp -s "$ref/$f" "$new/$f"; then
      echo "DIFFERS  $f" >&2
      diff <(head -c 200000 "$ref/$f") <(head -c 200000 "$new/$f") | head -n 8 >&2 || true
      bad=$((bad + 1))
    fi
  done < <(cd "$ref" && find . -type f | sed 's|^\./||' | sort)
  while IFS= read -r f; do
    if [[ ! -d "$ref/${f%%/*}" && "$f" == */* ]]; then
      # A set added after REF was recorded (REF has no such directory).
      echo "NOT IN REF  $f (its set is newer than the reference)" >&2
    elif [[ ! -f "$ref/$f" ]]; then
      echo "EXTRA    $f" >&2; bad=$((bad + 1))
    fi
  done < <(cd "$new" && find . -type f | sed 's|^\./||' | sort)
  if [[ $bad -ne 0 ]]; then
    echo "reference_outputs: $bad of $n files differ" >&2
    return 1
  fi
  echo "reference_outputs: all $n files byte-identical" >&2
}

case "${1:-}" in
  record) [[ $# -ge 2 ]] || usage; record "$2" "${3:-build/host}" ;;
  compare) [[ $# -eq 3 ]] || usage; compare "$2" "$3" ;;
  check)
    [[ $# -ge 2 ]] || usage
    tmp=$(mktemp -d)
    trap 'rm -rf "$tmp"' EXIT
    record "$tmp/new" "${3:-build/host}"
    compare "$2" "$tmp/new"
    ;;
  daemon) [[ $# -eq 3 ]] || usage; mkdir -p "$2"; record_daemon "$(cd "$2" && pwd)" "$3" ;;
  *) usage ;;
esac
