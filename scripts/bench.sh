#!/usr/bin/env bash
# Builds the benchmarks (preset 'bench', target qfusion-bench), runs them with
# 9 repetitions pinned to one CPU when taskset is available, and prints the
# table of medians against the targets (scripts/bench_table.py), with the
# per-call p50 / p99 / max where a benchmark times each call.
#
#   scripts/bench.sh [--strict] [extra qfusion-bench options, e.g. --benchmark_filter=engine]
#
# --strict: exit 1 when a benchmark misses its target (the table says which).
#
# Results: build/bench/bench.json (Google Benchmark JSON) and the per-call
# histograms in build/bench/histograms/*.csv. The machine may be
# shared and noisy: read the medians and the ratios, not single runs.
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."

strict=()
args=()
for a in "$@"; do
  if [[ "$a" == --strict ]]; then strict=(--strict); else args+=("$a"); fi
done

bash scripts/bootstrap.sh bench
cmake --preset bench
cmake --build --preset bench

BIN=build/bench/tests/bench/qfusion-bench
OUT=build/bench/bench.json
# The per-call benchmarks write their histograms here (bench_support.hpp).
export QFUSION_BENCH_HISTOGRAMS=build/bench/histograms
mkdir -p "$QFUSION_BENCH_HISTOGRAMS"

PIN=()
if command -v taskset >/dev/null 2>&1; then
  # The last CPU this process may run on (CPU 0 takes most interrupts).
  cpu=$(taskset -pc $$ 2>/dev/null | sed -E 's/.*: *//' | tr ',' '\n' | tail -n 1 | sed -E 's/.*-//')
  if [[ "$cpu" =~ ^[0-9]+$ ]] && taskset -c "$cpu" true 2>/dev/null; then
    PIN=(taskset -c "$cpu")
    echo "bench.sh: pinned to CPU $cpu" >&2
  fi
fi
[[ ${#PIN[@]} -gt 0 ]] || echo "bench.sh: taskset unavailable, not pinned" >&2

# Other work on the machine inflates every figure: say how busy it is.
if [[ -r /proc/loadavg ]]; then
  read -r load1 load5 _ < /proc/loadavg
  echo "bench.sh: load average $load1 (1 min), $load5 (5 min) on $(nproc) CPUs" >&2
  if awk -v l="$load1" 'BEGIN { exit !(l >= 1.0) }'; then
    echo "bench.sh: warning: the machine is busy; expect inflated times (compare std/exp run to run)" >&2
  fi
fi

"${PIN[@]}" "$BIN" \
  --benchmark_repetitions=9 \
  --benchmark_report_aggregates_only=true \
  --benchmark_out="$OUT" \
  --benchmark_out_format=json \
  "${args[@]}"

echo
python3 scripts/bench_table.py "$OUT" "${strict[@]}"
