#!/usr/bin/env bash
# Speed of the Figs 6-8 Monte Carlo study:
# 1000 runs x 1000 s x 200 Hz per case (2e8 classical steps through sim + engine),
# `qfusion-sim montecarlo --study figs6-8 --cases CASES`, on every CPU.
# Targets on a quiet 2-core machine: the paper case in at most 2.4 s wall,
# both cases in at most 5 s, at most 270 instructions per classical sample.
#
#   scripts/bench_montecarlo.sh [--build-dir DIR] [--repeat N] [--cases paper|qfusion|paper,qfusion]
#                               [--runs N] [--duration S] [--threads N] [--scaling] [--callgrind]
#
# Builds qfusion-sim (Release) in DIR (default build/mc-bench) unless it is
# there, runs the study N times (default 3) under /usr/bin/time -v and prints
# a table: wall s, CPU s (user + sys), runs/s, classical steps/s, peak RSS,
# then the medians. The machine may be shared: the load average is printed
# before and after, and CPU s / (wall s x threads) shows how much of the
# machine the run got.
#   --scaling    the same N times on one thread too: the 1- vs N-thread
#                speed-up of the medians (expected >= 1.9 on 2 idle cores).
#   --callgrind  instead of timing: instructions per classical sample under
#                valgrind --tool=callgrind (steady on a shared machine), one
#                thread, each case alone. The figure is the marginal cost of a
#                run: (I(6 runs) - I(2 runs)) / (4 runs' classical steps), so
#                start-up and output are not in it; --duration (default 200 s
#                here) sets the run length. With a breakdown by part from the
#                6-run profile (inclusive counts per classical sample).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

BUILD=build/mc-bench
REPEAT=3
CASES=paper
RUNS=1000
DURATION=
THREADS=$(nproc)
SCALING=0
CALLGRIND=0
while [[ $# -gt 0 ]]; do
  case "$1" in
    --build-dir) BUILD=$2; shift 2 ;;
    --repeat) REPEAT=$2; shift 2 ;;
    --cases|--mode) CASES=$2; shift 2 ;;
    --runs) RUNS=$2; shift 2 ;;
    --duration) DURATION=$2; shift 2 ;;
    --threads) THREADS=$2; shift 2 ;;
    --scaling) SCALING=1; shift ;;
    --callgrind) CALLGRIND=1; shift ;;
    *) echo "bench_montecarlo.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
[[ $REPEAT =~ ^[1-9][0-9]*$ ]] || { echo "bench_montecarlo.sh: --repeat must be a positive integer" >&2; exit 2; }

SIM=$BUILD/sim/qfusion-sim
if [[ ! -x $SIM ]]; then
  cmake -S . -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Release -DQFUSION_BUILD_TESTS=OFF >/dev/null
  cmake --build "$BUILD" --target qfusion-sim -j "$(nproc)"
fi

OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
ncases=$(awk -F, '{ print NF }' <<<"$CASES")
steps_per_run() { awk -v d="$1" 'BEGIN { printf "%d", d * 200 + 1 }'; }

load() { read -r l1 l5 _ < /proc/loadavg; echo "$l1 (1 min), $l5 (5 min)"; }

# --- Instructions per classical sample ------------------------------------------
if [[ $CALLGRIND -eq 1 ]]; then
  command -v valgrind >/dev/null || { echo "bench_montecarlo.sh: --callgrind needs valgrind (apt-get install valgrind)" >&2; exit 2; }
  DURATION=${DURATION:-200}
  spr=$(steps_per_run "$DURATION")
  echo "bench_montecarlo: callgrind, figs6-8, $DURATION s runs x 200 Hz, 1 thread, $SIM"
  for c in ${CASES//,/ }; do
    for n in 2 6; do
      valgrind --tool=callgrind --callgrind-out-file="$OUT/cg-$c-$n.out" "$SIM" montecarlo --study figs6-8 --cases "$c" \
        --runs "$n" --duration "$DURATION" --threads 1 --quiet --out "$OUT/mc-$c-$n" >/dev/null 2>"$OUT/cg-$c-$n.log" \
        || { cat "$OUT/cg-$c-$n.log" >&2; exit 1; }
    done
    python3 - "$OUT/cg-$c-2.out" "$OUT/cg-$c-6.out" "$spr" "$c" <<'EOF'
import re, subprocess, sys
small, big, spr, case = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]

def total(path):
    for line in open(path):
        if line.startswith("summary:") or line.startswith("totals:"):
            return int(line.split()[1])
    raise SystemExit(f"no totals in {path}")

def inclusive(path):
    out = subprocess.run(["callgrind_annotate", "--inclusive=yes", "--threshold=100", "--auto=no", path],
                         capture_output=True, text=True, check=True).stdout
    cost = {}
    for line in out.splitlines():
        m = re.match(r"^\s*([\d,]+)\s+(?:\([^)]*\)\s+)?(\S.*)$", line)
        if not m:
            continue
        name = re.sub(r"^\S*?:(?=qfusion::|std::)", "", m.group(2).split(" [")[0])
        # A build with debug info may list a function under two spellings
        # of its file: the same cost twice, not two parts.
        cost[name] = max(cost.get(name, 0), int(m.group(1).replace(",", "")))
    return cost

def pick(cost, prefix):
    return sum(v for k, v in cost.items() if k.startswith(prefix))

per_sample = (total(big) - total(small)) / (4 * spr)
c = inclusive(big)
steps = 6 * spr
on_classical = pick(c, "qfusion::core::Engine::on_classical(")
on_fused = pick(c, "qfusion::sim::(anonymous namespace)::Runner::on_fused(")
on_event = pick(c, "qfusion::core::Engine::on_event(")
scenario = pick(c, "qfusion::sim::Scenario::classical_run(") + pick(c, "qfusion::sim::Scenario::next(")
truth = pick(c, "qfusion::sim::GaussMarkovTruth::advance(")
window = pick(c, "qfusion::sim::Scenario::finish_window(")
runner = pick(c, "qfusion::sim::run_scenario(qfusion::sim::Scenario&")
engine_ctor = pick(c, "qfusion::core::Engine::Engine(")
parts = [
    ("core::Engine::on_classical (without the runner's on_fused)", on_classical - on_fused),
    ("core::Engine shots (on_event: triggers, readouts)", on_event),
    ("truth: GaussMarkovTruth::advance (2 Gaussians per step)", truth),
    ("classical sensor + block assembly (Scenario, without truth and atom)", scenario - truth - window),
    ("atom sensor and shot truth (Scenario::finish_window)", window),
    ("runner: feeding, classical-only navigation, scoring (with on_fused)",
     runner - (on_classical - on_fused) - on_event - scenario - engine_ctor),
]
print(f"bench_montecarlo: {case}: {per_sample:.1f} instructions per classical sample (marginal, 6 vs 2 runs; target 270)")
print(f"  {'part (6-run profile, inclusive)':<72} {'instr/sample':>12}")
for name, v in parts:
    print(f"  {name:<72} {v / steps:12.1f}")
print(f"  {'rest (engine construction, per-run setup, start-up, output)':<72} {(total(big) - sum(v for _, v in parts)) / steps:12.1f}")
EOF
  done
  exit 0
fi

# --- Wall time -------------------------------------------------------------------
[[ -x /usr/bin/time ]] || { echo "bench_montecarlo.sh: needs /usr/bin/time (apt-get install time)" >&2; exit 2; }
DURATION=${DURATION:-1000}
spr=$(steps_per_run "$DURATION")

# run THREADS: REPEAT timed runs, one table row each; the median wall to $OUT/median-THREADS.
bench() {
  local t=$1 i wall user sys rss
  : >"$OUT/walls-$t"
  printf '%-4s %7s %9s %9s %7s %10s %14s %12s\n' run threads "wall [s]" "CPU [s]" "CPU %" "runs/s" "steps/s" "peak RSS"
  for ((i = 1; i <= REPEAT; i++)); do
    /usr/bin/time -v -o "$OUT/time.txt" "$SIM" montecarlo --study figs6-8 --cases "$CASES" --runs "$RUNS" \
      --duration "$DURATION" --threads "$t" --quiet --out "$OUT/mc" >/dev/null
    wall=$(awk -F': ' '/Elapsed \(wall clock\)/ { n = split($2, p, ":"); s = 0; for (k = 1; k <= n; k++) s = s * 60 + p[k]; print s }' "$OUT/time.txt")
    user=$(awk -F': ' '/User time/ { print $2 }' "$OUT/time.txt")
    sys=$(awk -F': ' '/System time/ { print $2 }' "$OUT/time.txt")
    rss=$(awk -F': ' '/Maximum resident set size/ { print $2 }' "$OUT/time.txt")
    awk -v i="$i" -v t="$t" -v w="$wall" -v u="$user" -v s="$sys" -v r="$rss" -v n="$((RUNS * ncases))" -v spr="$spr" 'BEGIN {
      cpu = u + s
      printf "%-4d %7d %9.3f %9.3f %6.0f%% %10.1f %14.4g %9d kB\n", i, t, w, cpu, 100 * cpu / (w * t), n / w, n * spr / w, r }'
    echo "$wall" >>"$OUT/walls-$t"
  done
  sort -g "$OUT/walls-$t" | awk '{ v[NR] = $1 } END { print (NR % 2 ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2) }' >"$OUT/median-$t"
  awk -v m="$(cat "$OUT/median-$t")" -v n="$((RUNS * ncases))" -v spr="$spr" -v t="$t" 'BEGIN {
    printf "median, %d threads: wall %.3f s, %.1f runs/s, %.4g steps/s\n", t, m, n / m, n * spr / m }'
}

echo "bench_montecarlo: figs6-8, cases $CASES, $RUNS runs x $DURATION s x 200 Hz, $THREADS threads, $(nproc) CPUs"
echo "bench_montecarlo: load average before: $(load)"
bench "$THREADS"
if [[ $SCALING -eq 1 && $THREADS -ne 1 ]]; then
  bench 1
  awk -v a="$(cat "$OUT/median-1")" -v b="$(cat "$OUT/median-$THREADS")" -v t="$THREADS" 'BEGIN {
    printf "scaling: 1 -> %d threads: %.2fx (median wall %.3f s -> %.3f s)\n", t, a / b, a, b }'
fi
echo "bench_montecarlo: load average after: $(load)"
