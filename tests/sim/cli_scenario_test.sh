#!/bin/bash
# qfusion-sim run / montecarlo --config: every example scenario file through
# --print-config, a short run and a short Monte Carlo; a file and the
# equivalent flags give byte-identical CSVs; flags given win over the file;
# --print-config echoes datasheet and model units; bad files exit 2 with the
# parser's message.
#   cli_scenario_test.sh QFUSION_SIM SCENARIO_DIR WORKDIR
set -u
SIM=$1
DIR=$2
WORK=$3
rm -rf "$WORK" && mkdir -p "$WORK" || exit 1
fail=0
bad() { echo "FAIL: $*"; fail=1; }

n=0
for f in "$DIR"/*.toml; do
  n=$((n + 1))
  name=$(basename "$f" .toml)
  "$SIM" run --config "$f" --print-config >"$WORK/$name.pc" 2>&1 || bad "$name: --print-config exit $?: $(cat "$WORK/$name.pc")"
  grep -q '^engine.classical.white_sigma ' "$WORK/$name.pc" || bad "$name: --print-config has no white_sigma line"
  "$SIM" run --config "$f" --duration 5 --quiet >"$WORK/$name.run" 2>&1 || bad "$name: run exit $?: $(cat "$WORK/$name.run")"
  "$SIM" montecarlo --config "$f" --runs 2 --duration 5 --threads 1 --quiet --out "$WORK/$name.mc" >"$WORK/$name.mcout" 2>&1 ||
    bad "$name: montecarlo exit $?: $(cat "$WORK/$name.mcout")"
  grep -q '"name": "scenario"' "$WORK/$name.mc.json" 2>/dev/null || bad "$name: montecarlo JSON has no case 'scenario'"
done
[ "$n" -ge 3 ] || bad "only $n example scenario files in $DIR"

# The paper's file (model units) and the flags: the same run, bit for bit.
"$SIM" run --config "$DIR/paper.toml" --duration 20 --csv "$WORK/file.csv" --csv-every 7 >"$WORK/file.out" 2>&1 || bad "paper.toml run"
"$SIM" run --duration 20 --csv "$WORK/flags.csv" --csv-every 7 >"$WORK/flags.out" 2>&1 || bad "flags run"
cmp -s "$WORK/file.csv" "$WORK/flags.csv" || bad "paper.toml and the flags differ (time series)"
cmp -s "$WORK/file.csv.shots.csv" "$WORK/flags.csv.shots.csv" || bad "paper.toml and the flags differ (shots)"
cmp -s "$WORK/file.out" "$WORK/flags.out" || bad "paper.toml and the flags differ (summary)"
[ "$(wc -l <"$WORK/file.csv")" -gt 500 ] || bad "the time series is too short to compare"

# --print-config: the datasheet value and the model value it gives
# (25 ug/sqrt(Hz) at 1 kHz: 25e-6 * 9.80665 * sqrt(500) = 5.48208e-3 m/s^2 per sample).
line=$(grep '^engine.classical.white_sigma ' "$WORK/adxl355-sled.pc")
case "$line" in
  *"engine.classical.noise_density_ug_per_rthz = 25 ug/sqrt(Hz)"*"0.00548208 m/s^2 per sample"*"= 25 ug/sqrt(Hz)"*) ;;
  *) bad "adxl355 white_sigma line: '$line'" ;;
esac
line=$(grep '^sim.scale_factor ' "$WORK/adxl355-sled.pc")
case "$line" in
  *"sim.scale_factor_ppm = 300 ppm"*"0.0003 "*"= 300 ppm"*) ;;
  *) bad "adxl355 scale_factor line: '$line'" ;;
esac
head -1 "$WORK/adxl355-sled.pc" | grep -q 'truth sled, mode qfusion, 600 s, seed 1' || bad "adxl355 title: $(head -1 "$WORK/adxl355-sled.pc")"

# Flags given win over the file.
"$SIM" run --config "$DIR/adxl355-sled.toml" --duration 7 --seed 5 --mode paper --print-config >"$WORK/over.pc" 2>&1
head -1 "$WORK/over.pc" | grep -q 'mode paper, 7 s, seed 5' || bad "flags did not override: $(head -1 "$WORK/over.pc")"

# Refusals: exit 2, the parser's message.
printf '[engine.classical]\nwhite_sigma = 1e-3\nnoise_density_ug_per_rthz = 25\n' >"$WORK/dup.toml"
"$SIM" run --config "$WORK/dup.toml" >"$WORK/dup.out" 2>&1
rc=$?
[ "$rc" = 2 ] || bad "duplicate key: exit $rc, want 2"
grep -q 'engine.classical.white_sigma: conflicts: .* give one of them' "$WORK/dup.out" || bad "duplicate key message: $(cat "$WORK/dup.out")"
"$SIM" montecarlo --config "$WORK/dup.toml" --runs 2 >"$WORK/dupmc.out" 2>&1
rc=$?
[ "$rc" = 2 ] && grep -q 'give one of them' "$WORK/dupmc.out" || bad "montecarlo duplicate key: exit $rc: $(cat "$WORK/dupmc.out")"
"$SIM" run --config "$WORK/missing.toml" >"$WORK/miss.out" 2>&1
rc=$?
[ "$rc" = 2 ] && grep -q 'cannot open the configuration file' "$WORK/miss.out" || bad "missing file: exit $rc: $(cat "$WORK/miss.out")"
"$SIM" run --print-config >"$WORK/noconf.out" 2>&1
rc=$?
[ "$rc" = 2 ] && grep -q -- '--print-config needs --config FILE' "$WORK/noconf.out" || bad "--print-config alone: exit $rc"

[ "$fail" = 0 ] && echo "ok: $n scenario files"
exit $fail
