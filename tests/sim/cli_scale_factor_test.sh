#!/bin/bash
# qfusion-sim run / faults: the scale-factor state defaults to the mode's
# engine default (qfusion on, paper off: core::paper_config()), and
# --estimate-scale-factor / --no-estimate-scale-factor set it, the last one
# given winning.
#   cli_scale_factor_test.sh QFUSION_SIM WORKDIR
set -u
SIM=$1
WORK=$2
rm -rf "$WORK" && mkdir -p "$WORK" || exit 1
fail=0

# run: the summary's method line says which (report.cpp).
expect_run() {
  local want=$1
  shift
  local line
  line=$("$SIM" run --duration 1 "$@" 2>&1 | grep -o 'estimate scale factor [a-z]*')
  if [ "$line" != "estimate scale factor $want" ]; then
    echo "FAIL: run $* gave '$line', want 'estimate scale factor $want'"
    fail=1
  fi
}
expect_run yes
expect_run yes --mode qfusion
expect_run no --mode paper
expect_run no --mode qfusion --no-estimate-scale-factor
expect_run yes --mode paper --estimate-scale-factor
expect_run yes --no-estimate-scale-factor --estimate-scale-factor
expect_run no --estimate-scale-factor --no-estimate-scale-factor

# faults (qfusion mode only): the default is --estimate-scale-factor's
# result, and a scale-factor step tells the two apart.
faults() {
  "$SIM" faults --fault classical.scale_step --seeds 1 --duration 400 --t0 100 --threads 1 --csv "$WORK/$1.csv" \
    "${@:2}" >"$WORK/$1.md" 2>&1
}
faults default
faults on --estimate-scale-factor
faults off --no-estimate-scale-factor
if ! cmp -s "$WORK/default.csv" "$WORK/on.csv"; then
  echo "FAIL: faults: the default differs from --estimate-scale-factor"
  fail=1
fi
if cmp -s "$WORK/default.csv" "$WORK/off.csv"; then
  echo "FAIL: faults: --no-estimate-scale-factor changed nothing"
  fail=1
fi
[ "$fail" = 0 ] && echo "cli_scale_factor_test: ok"
exit "$fail"
