#!/bin/bash
# qfusion-sim run / montecarlo --classical-rate: the rate and the white noise
# at constant density in run's header, one CSV row per sample at the rate,
# a study at the rate, and a clear error (exit 2) outside 100 .. 4000 Hz or
# where a case's sensor does not fit the rate.
#   cli_classical_rate_test.sh QFUSION_SIM WORKDIR
set -u
SIM=$1
WORK=$2
rm -rf "$WORK" && mkdir -p "$WORK" || exit 1
fail=0

# 1.4e-3 * sqrt(1000 / 200) = 3.13e-3 per sample.
line=$("$SIM" run --duration 1 --classical-rate 1000 --csv "$WORK/run.csv" 2>&1 | grep -o 'classical  [0-9]* Hz, white [0-9.e-]*')
if [ "$line" != "classical  1000 Hz, white 0.00313" ]; then
  echo "FAIL: run --classical-rate 1000 header '$line'"
  fail=1
fi
# 1 s at 1 kHz: 1001 samples (a header line besides).
rows=$(($(wc -l <"$WORK/run.csv") - 1))
if [ "$rows" != 1001 ]; then
  echo "FAIL: run --classical-rate 1000 wrote $rows samples for 1 s, want 1001"
  fail=1
fi

expect_error() {
  local want=$1
  shift
  local out rc
  out=$("$SIM" "$@" 2>&1)
  rc=$?
  if [ "$rc" != 2 ] || ! grep -q -- "$want" <<<"$out"; then
    echo "FAIL: $* exited $rc, want 2 with '$want'; said: $out"
    fail=1
  fi
}
expect_error "--classical-rate" run --duration 1 --classical-rate 99
expect_error "--classical-rate" run --duration 1 --classical-rate 4001
expect_error "--classical-rate" montecarlo --study figs6-8 --runs 1 --duration 2 --classical-rate 50
expect_error "timestamp_jitter_s" montecarlo --study jitter --runs 1 --duration 2 --classical-rate 4000

# A study at 4 kHz: the JSON says so for every case.
if ! "$SIM" montecarlo --study figs6-8 --runs 1 --duration 2 --threads 1 --classical-rate 4000 --quiet \
     --out "$WORK/mc"; then
  echo "FAIL: montecarlo --classical-rate 4000 failed"
  fail=1
fi
n=$(grep -o '"classical_rate_hz": *4000' "$WORK/mc.json" | wc -l)
if [ "$n" != 2 ]; then
  echo "FAIL: montecarlo --classical-rate 4000: $n cases at 4000 Hz in the JSON, want 2"
  fail=1
fi
[ "$fail" = 0 ] && echo "cli_classical_rate: ok"
exit $fail
