#!/usr/bin/env bash
# Speed of the full Figs 6-8 Monte Carlo study in one mode:
# 1000 runs x 1000 s x 200 Hz (2e8 classical steps through sim + engine),
# `qfusion-sim montecarlo --study figs6-8 --cases qfusion`, on every CPU.
# Target: at most 3 s wall on the 2-core reference machine.
#
#   scripts/bench_montecarlo.sh [--build-dir DIR] [--repeat N] [--mode paper|qfusion]
#                               [--runs N] [--duration S] [--threads N]
#
# Builds qfusion-sim (Release) in DIR (default build/mc-bench) unless it is
# there, runs the study N times (default 3) under /usr/bin/time -v and prints
# a table: wall s, CPU s (user + sys), runs/s, classical steps/s, peak RSS.
# The machine may be shared: the load average is printed with the results,
# and CPU s / (wall s x threads) shows how much of the machine the run got.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

BUILD=build/mc-bench
REPEAT=3
MODE=qfusion
RUNS=1000
DURATION=1000
THREADS=$(nproc)
while [[ $# -gt 0 ]]; do
  case "$1" in
    --build-dir) BUILD=$2; shift 2 ;;
    --repeat) REPEAT=$2; shift 2 ;;
    --mode) MODE=$2; shift 2 ;;
    --runs) RUNS=$2; shift 2 ;;
    --duration) DURATION=$2; shift 2 ;;
    --threads) THREADS=$2; shift 2 ;;
    *) echo "bench_montecarlo.sh: unknown option $1" >&2; exit 2 ;;
  esac
done

SIM=$BUILD/sim/qfusion-sim
if [[ ! -x $SIM ]]; then
  cmake -S . -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Release -DQFUSION_BUILD_TESTS=OFF >/dev/null
  cmake --build "$BUILD" --target qfusion-sim -j "$(nproc)"
fi
[[ -x /usr/bin/time ]] || { echo "bench_montecarlo.sh: needs /usr/bin/time (apt-get install time)" >&2; exit 2; }

steps_per_run=$(awk -v d="$DURATION" 'BEGIN { printf "%d", d * 200 + 1 }')
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT

read -r load1 load5 _ < /proc/loadavg
echo "bench_montecarlo: figs6-8, mode $MODE, $RUNS runs x $DURATION s x 200 Hz, $THREADS threads, $(nproc) CPUs"
echo "bench_montecarlo: load average before: $load1 (1 min), $load5 (5 min)"
printf '%-4s %9s %9s %7s %10s %14s %12s\n' run "wall [s]" "CPU [s]" "CPU %" "runs/s" "steps/s" "peak RSS"
best=""
for ((i = 1; i <= REPEAT; i++)); do
  /usr/bin/time -v -o "$OUT/time.txt" "$SIM" montecarlo --study figs6-8 --cases "$MODE" --runs "$RUNS" \
    --duration "$DURATION" --threads "$THREADS" --quiet --out "$OUT/mc" >/dev/null
  wall=$(awk -F': ' '/Elapsed \(wall clock\)/ { n = split($2, p, ":"); s = 0; for (k = 1; k <= n; k++) s = s * 60 + p[k]; print s }' "$OUT/time.txt")
  user=$(awk -F': ' '/User time/ { print $2 }' "$OUT/time.txt")
  sys=$(awk -F': ' '/System time/ { print $2 }' "$OUT/time.txt")
  rss=$(awk -F': ' '/Maximum resident set size/ { print $2 }' "$OUT/time.txt")
  awk -v i="$i" -v w="$wall" -v u="$user" -v s="$sys" -v r="$rss" -v n="$RUNS" -v spr="$steps_per_run" -v t="$THREADS" 'BEGIN {
    cpu = u + s
    printf "%-4d %9.3f %9.3f %6.0f%% %10.1f %14.4g %9d kB\n", i, w, cpu, 100 * cpu / (w * t), n / w, n * spr / w, r }'
  if [[ -z $best ]] || awk -v a="$wall" -v b="$best" 'BEGIN { exit !(a < b) }'; then best=$wall; fi
done
read -r load1 load5 _ < /proc/loadavg
echo "bench_montecarlo: best wall $best s (target 3 s); load average after: $load1 (1 min)"
