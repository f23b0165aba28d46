#!/usr/bin/env bash
# Regenerates every result of the paper reproduction in one command: installs
# what is missing (scripts/bootstrap.sh), builds qfusion-sim (host preset),
# runs every study, writes the results to docs/results/ (JSON and small CSVs),
# renders the figures to docs/results/figures/ and regenerates
# docs/RESULTS.md from them.
#
#   scripts/make_results.sh                  everything (a few minutes on 2 cores)
#   scripts/make_results.sh --quick          10x fewer Monte Carlo runs (a smoke test; not for committing)
#   scripts/make_results.sh --build-dir DIR  use an already configured build tree instead of the host preset
#
# Studies: draws (Figs 3/4, with a 100 ppm scale-factor variant and the
# paper's sigma_q), run (Fig 5, both modes), montecarlo figs6-8, fig9,
# vibration (and figs6-8's qfusion case at 4 kHz), sled, scale-factor, jitter, fringe-drift
# (docs/montecarlo-schema.md), allan
# (6 h static, both sigma_q choices), the output blend's trade-off
# (scripts/allan_tradeoff.py). Large intermediate
# files (full-rate CSVs, Monte Carlo CSVs) stay in BUILD/results/.
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."
ROOT=$(pwd)
PY=/usr/bin/python3

build_dir=""
quick=0
while [[ $# -gt 0 ]]; do
  case "$1" in
    --quick) quick=1 ;;
    --build-dir) build_dir="$2"; shift ;;
    -h|--help) sed -n '2,16p' "$0"; exit 0 ;;
    *) echo "usage: $0 [--quick] [--build-dir DIR]" >&2; exit 2 ;;
  esac
  shift
done

now_ms() { echo $(( $(date +%s%N) / 1000000 )); }
secs() { printf '%d.%d' $(( $1 / 1000 )) $(( ($1 % 1000) / 100 )); }  # ms -> s.d
T0=$(now_ms)
step_no=0
steps_total=19
step_t0=$T0
step() {
  local now
  now=$(now_ms)
  if [[ $step_no -gt 0 ]]; then
    echo "make_results:        done in $(secs $((now - step_t0))) s" >&2
  fi
  step_no=$((step_no + 1))
  step_t0=$now
  printf 'make_results: [%2d/%d] %s   (t = %s s)\n' "$step_no" "$steps_total" "$*" "$(secs $((now - T0)))" >&2
}

RES="$ROOT/docs/results"
FIGS="$RES/figures"

step "dependencies (scripts/bootstrap.sh) and build"
if [[ -z "$build_dir" ]]; then
  bash scripts/bootstrap.sh results >&2 || { echo "make_results: scripts/bootstrap.sh failed" >&2; exit 1; }
  { cmake --preset host && cmake --build --preset host --target qfusion-sim qfusion-sim-record qfusion-replay; } >&2 ||
    { echo "make_results: building qfusion-sim, qfusion-sim-record, qfusion-replay (preset host) failed" >&2; exit 1; }
  build_dir="$ROOT/build/host"
fi
SIM="$build_dir/sim/qfusion-sim"
[[ -x "$SIM" ]] || { echo "make_results: $SIM not found" >&2; exit 1; }
WORK="$build_dir/results"
mkdir -p "$WORK" "$RES" "$FIGS"

step "Figs 3/4: qfusion-sim draws (10,000 draws, U(+-10) and U(+-1000), with and without shot noise)"
"$SIM" draws --quiet --json "$RES/draws.json"
"$SIM" draws --quiet --scale-factor-ppm 100 --json "$RES/draws_scale_factor.json"
"$SIM" draws --quiet --sigma paper --json "$RES/draws_sigma_paper.json"

step "Fig 5: qfusion-sim run, paper and qfusion mode (seed 5, 1000 s)"
"$SIM" run --quiet --mode paper --seed 5 --csv "$WORK/fig5_paper.csv"
"$SIM" run --quiet --mode qfusion --seed 5 --csv "$WORK/fig5_qfusion.csv"
$PY scripts/fig5_series.py "$WORK/fig5_paper.csv" "$WORK/fig5_qfusion.csv" "$RES"

# Monte Carlo studies (the runner's schema: docs/montecarlo-schema.md).
have_mc=0
if "$SIM" --help 2>/dev/null | grep -Eq '^ +montecarlo '; then have_mc=1; fi
mc() {  # mc STUDY [extra options]
  local study=$1
  shift
  if [[ $have_mc -eq 0 ]]; then
    echo "make_results: qfusion-sim has no montecarlo subcommand yet: $study skipped" >&2
    return 0
  fi
  local extra=()
  if [[ $quick -eq 1 ]]; then
    local runs
    runs=$(case $study in figs6-8) echo 100 ;; *) echo 20 ;; esac)
    extra=(--runs "$runs")
  fi
  "$SIM" montecarlo --study "$study" --out "$WORK/montecarlo_$study" --progress "$@" "${extra[@]}"
  # The committed copy: curves thinned to ~250 bins, 6 significant digits.
  $PY scripts/thin_mc_json.py "$WORK/montecarlo_$study.json" "$RES/montecarlo_$study.json"
}

step "Figs 6-8: qfusion-sim montecarlo --study figs6-8 (1000 runs x 1000 s per mode)"
mc figs6-8
step "Fig 9: qfusion-sim montecarlo --study fig9 (quadrature pair, 3 noise models)"
mc fig9 --bin 10
step "stress: platform vibration"
mc vibration --bin 10 --keep-runs
step "the classical rate without vibration: figs6-8's qfusion case at 4 kHz (200 runs)"
rate_runs=200
[[ $quick -eq 1 ]] && rate_runs=20
"$SIM" montecarlo --study figs6-8 --cases qfusion --classical-rate 4000 --runs "$rate_runs" \
  --out "$WORK/montecarlo_figs6-8_4khz" --progress
$PY scripts/thin_mc_json.py "$WORK/montecarlo_figs6-8_4khz.json" "$RES/montecarlo_figs6-8_4khz.json"
step "closer to the noise limit: the window limit, figs6-8's qfusion case without the window smoother (1000 runs) and smoothed (200 runs)"
$PY scripts/window_limit.py --json "$RES/window_limit.json" > /dev/null
limit_runs=1000
smooth_runs=200
[[ $quick -eq 1 ]] && limit_runs=100 && smooth_runs=20
"$SIM" montecarlo --study figs6-8 --cases qfusion --no-window-smoother --runs "$limit_runs" \
  --out "$WORK/montecarlo_figs6-8_interp" --progress
$PY scripts/thin_mc_json.py "$WORK/montecarlo_figs6-8_interp.json" "$RES/montecarlo_figs6-8_interp.json"
"$SIM" montecarlo --study figs6-8 --cases qfusion --smooth --runs "$smooth_runs" \
  --out "$WORK/montecarlo_figs6-8_smooth" --progress
$PY scripts/thin_mc_json.py "$WORK/montecarlo_figs6-8_smooth.json" "$RES/montecarlo_figs6-8_smooth.json"
step "stress: rocket sled"
mc sled --bin 10 --keep-runs
step "stress: classical scale factor 100 ppm"
mc scale-factor --bin 10 --keep-runs
step "stress: classical timestamp jitter +-1 ms"
mc jitter --bin 10 --keep-runs
step "stress: fringe contrast and offset drift"
mc fringe-drift --bin 10 --keep-runs

# Each run within 5 sigma of its own velocity sigma (the per-run rows).
$PY scripts/stress_runs.py --out "$RES/stress_runs.json" \
  "$WORK"/montecarlo_{vibration,sled,scale-factor,jitter,fringe-drift}.runs.csv

step "Allan deviation: qfusion-sim allan (6 h static run, both modes; sigma_q formula and paper)"
"$SIM" allan --quiet --progress --json "$RES/allan.json"
"$SIM" allan --quiet --progress --sigma paper --json "$RES/allan_sigma_paper.json"

step "output blend trade-off: scripts/allan_tradeoff.py (filter.output_bias_tau_s: static Allan ratio, figs6-8 qfusion)"
tradeoff_runs=200
[[ $quick -eq 1 ]] && tradeoff_runs=20
$PY scripts/allan_tradeoff.py --sim "$SIM" --runs "$tradeoff_runs" --json "$RES/allan_tradeoff.json" \
  --fig "$FIGS/allan_tradeoff.png"

step "sweep example: qfusion-sim sweep, T x classical white noise (3 x 3 points, 10 runs of 600 s), scripts/plot_sweep.py"
"$SIM" sweep --quiet --config scripts/sweep_example.toml --vary engine.atom.half_interrogation_s=2.5e-4,5e-4,1e-3 \
  --vary engine.classical.white_sigma=7e-4,1.4e-3,2.8e-3 --runs 10 --at 60,600 \
  --json "$RES/sweep_example.json" --csv "$RES/sweep_example.csv"
$PY scripts/plot_sweep.py "$RES/sweep_example.json" "$FIGS/sweep_example.png"

step "session plot: qfusion-sim-record (example config, 120 s, seed 5), qfusion-replay --plot"
rm -rf "$WORK/session_example"
"$build_dir/platform/app/qfusion-sim-record" --config platform/examples/qfusiond.toml --out "$WORK/session_example" \
  --duration 120 --seed 5 >&2
QFUSION_PLOT_SESSION="$ROOT/scripts/plot_session.py" "$build_dir/platform/app/qfusion-replay" -q \
  --config platform/examples/qfusiond.toml --candump "$WORK/session_example/can.log" \
  --gpio "$WORK/session_example/gpio.log" --plot "$FIGS/session_example.png"

step "figures: scripts/plot_results.py"
$PY scripts/plot_results.py --results "$RES" --out "$FIGS"

step "docs/RESULTS.md: scripts/results_md.py"
$PY scripts/results_md.py --results "$RES" --out "$ROOT/docs/RESULTS.md"

step "summary"
du -sh "$RES" >&2
echo "make_results: everything in $(secs $(( $(now_ms) - T0 ))) s; results in docs/results/, page docs/RESULTS.md" >&2
if [[ $quick -eq 1 ]]; then
  echo "make_results: --quick: reduced Monte Carlo runs; do not commit these results" >&2
fi
