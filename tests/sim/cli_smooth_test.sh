#!/bin/bash
# --smooth on the command line: qfusion-sim run writes one smoothed row per
# sample with finite values and sigmas, the same rows as --csv; a run with no
# accepted shot is refused with exit 1 and the reason; qfusion-replay
# --smooth on a recording (simulated with qfusion-sim-record) writes one row
# per fused output, and montecarlo --smooth adds the JSON 'smoothed' object.
#   cli_smooth_test.sh QFUSION_SIM QFUSION_REPLAY QFUSION_SIM_RECORD CONFIG WORKDIR
set -u
SIM=$1
REPLAY=$2
RECORD=$3
CONFIG=$4
WORK=$5
rm -rf "$WORK" && mkdir -p "$WORK" || exit 1
fail=0

# Finite numbers only, in every column but the header.
all_finite() { awk -F, 'NR > 1 { for (i = 1; i <= NF; i++) if ($i !~ /^-?[0-9.]+(e[-+]?[0-9]+)?$/) bad++ } END { exit bad > 0 }' "$1"; }

"$SIM" run --duration 20 --quiet --csv "$WORK/run.csv" --smooth "$WORK/smooth.csv" || { echo "FAIL: run --smooth exit $?"; fail=1; }
head -1 "$WORK/smooth.csv" | grep -q '^t_s,accel,accel_sigma,velocity,velocity_sigma,position,position_sigma,bias,bias_sigma,scale_factor,scale_factor_sigma,a_true,v_true,p_true$' ||
  { echo "FAIL: run --smooth header: $(head -1 "$WORK/smooth.csv")"; fail=1; }
if [ "$(wc -l <"$WORK/smooth.csv")" != "$(wc -l <"$WORK/run.csv")" ] || [ "$(wc -l <"$WORK/smooth.csv")" -lt 4000 ]; then
  echo "FAIL: run --smooth rows $(wc -l <"$WORK/smooth.csv"), --csv rows $(wc -l <"$WORK/run.csv")"
  fail=1
fi
all_finite "$WORK/smooth.csv" || { echo "FAIL: run --smooth wrote a non-number"; fail=1; }
# The velocity sigma grows from 0 and is positive after the start.
awk -F, 'NR > 2 && !($5 > 0) { exit 1 }' "$WORK/smooth.csv" || { echo "FAIL: run --smooth velocity_sigma not positive"; fail=1; }

# 10 ms: no shot is resolved yet, nothing to smooth with.
out=$("$SIM" run --duration 0.01 --quiet --smooth "$WORK/none.csv" 2>&1)
rc=$?
if [ $rc != 1 ] || ! grep -q 'no accepted shot' <<<"$out"; then
  echo "FAIL: run --smooth without a shot: exit $rc, '$out'"
  fail=1
fi

"$RECORD" --config "$CONFIG" --out "$WORK/rec" --seed 3 --duration 15 >/dev/null || { echo "FAIL: record"; fail=1; }
"$REPLAY" --config "$CONFIG" --candump "$WORK/rec/can.log" --gpio "$WORK/rec/gpio.log" --csv "$WORK/fused.csv" \
  --smooth "$WORK/rsmooth.csv" -q || { echo "FAIL: replay --smooth exit $?"; fail=1; }
head -1 "$WORK/rsmooth.csv" | grep -q '^t_ns,accel,accel_sigma,velocity,velocity_sigma,position,position_sigma,bias,bias_sigma,scale_factor,scale_factor_sigma$' ||
  { echo "FAIL: replay --smooth header"; fail=1; }
[ "$(wc -l <"$WORK/rsmooth.csv")" = "$(wc -l <"$WORK/fused.csv")" ] ||
  { echo "FAIL: replay --smooth rows $(wc -l <"$WORK/rsmooth.csv") against $(wc -l <"$WORK/fused.csv") fused"; fail=1; }
all_finite "$WORK/rsmooth.csv" || { echo "FAIL: replay --smooth wrote a non-number"; fail=1; }
# The same stamps as the fused outputs.
cmp -s <(cut -d, -f1 "$WORK/rsmooth.csv" | tail -n +2) <(cut -d, -f1 "$WORK/fused.csv" | tail -n +2) ||
  { echo "FAIL: replay --smooth stamps differ from --csv's"; fail=1; }

"$SIM" montecarlo --study figs6-8 --cases qfusion --runs 2 --duration 20 --smooth --quiet --out "$WORK/mc" ||
  { echo "FAIL: montecarlo --smooth exit $?"; fail=1; }
grep -q '"smoothed"' "$WORK/mc.json" || { echo "FAIL: montecarlo --smooth: no 'smoothed' object"; fail=1; }
"$SIM" montecarlo --study figs6-8 --cases qfusion --runs 2 --duration 20 --quiet --out "$WORK/mc0"
grep -q '"smoothed"' "$WORK/mc0.json" && { echo "FAIL: montecarlo without --smooth has a 'smoothed' object"; fail=1; }

[ $fail = 0 ] && echo "cli --smooth: all checks passed"
exit $fail
