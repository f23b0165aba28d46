# Trigger-line faults on the real GPIO and CAN stacks: shot 4 runs 650 ms
# late (edge and readout; the gap of 1.65 cycles is taken for a missed
# cycle), an extra edge 500 ms after shot 9 (beyond the glitch filter),
# shot 14's edge 650 ms early (the next gap, 1.65 cycles, again looks like a
# missed cycle), shot 19's edge lost. Each misnumbering must be
# resynchronised from the readouts (gpio.resync_after = 2, the default): one
# resync each for the first three, none for the lost edge; quantum aiding
# must come back (2 of the last 3 shots accepted, no fused output without aiding),
# and the recorded session must replay bit-identically. The shifts keep
# 150 ms or more from every threshold of the trigger rule (1.5 cycles, the
# 0.2 s glitch filter): edges written under emulation jitter by tens of ms.
. "$HIL_DATA/lib.sh"
CFG=$HIL_DATA/hil.toml
T=$HIL_TMP
start_candump "$HIL_CAN_IF" "$T/capture.log"
start_qfusiond "$CFG" "$T/stats.txt" --record "$T/rec"
qfusion-sim-feed --config "$CFG" --gpio-pull "$SIM_PULL" --truth "$T/truth.txt" \
  --fault late-edge@4:650 --fault extra-edge@9:500 --fault early-edge@14:650 --fault orphan-readout@19 \
  || die "feeder failed"
wait_quiet "$T/capture.log" || echo "hil-test: capture still growing"
stop $QF_PID || die "qfusiond exited with $?"
stop $CANDUMP_PID
sed 's/^/  /' "$T/qfusiond.err"
rc=0
# 25 shots; lost at most: shot 4 (its readout withheld), the extra edge's
# next readout, shots 14 and 15 (14's readout comes 0.67 s after its early
# edge: late; 15's is withheld), shot 19 (no edge): 5, plus the resolver's
# own refusals (t20 accepts >= 80 %): >= 16 accepted, less one for a
# host stall (below). Without the resync
# every shot from 4 on is lost (3 accepted when tried). Offsets: -1 (late),
# -1 (extra edge), -1 (early edge followed by a 1.65-cycle gap).
qfusion-hil-check stats "$T/stats.txt" \
  --expect 'trigger_resyncs==3' --expect 'trigger_readout_offset==-3' \
  --expect 'trigger_readout_mismatches>=3' --expect 'trigger_missing>=3' \
  --expect 'shots_accepted>=15' || rc=1
[ $rc -eq 0 ] || { grep -E '^(trigger_|engine_|shots_)' "$T/stats.txt" | sed 's/^/  stats: /';
                   grep -v '^#' "$T/rec/gpio.log" | grep -v health | sed 's/^/  edge: /'; }
qfusion-replay --config "$CFG" --candump "$T/rec/can.log" --gpio "$T/rec/gpio.log" --out-candump "$T/replay.log" \
  --csv "$T/replay.csv" --expect "$T/rec/out.log" > "$T/replay.txt" 2>&1 || { cat "$T/replay.txt"; rc=1; }
grep '^triggers:' "$T/replay.txt" | sed 's/^/  replay: /'
qfusion-hil-check same --ids 0x200,0x210 "$T/capture.log" "$T/replay.log" || rc=1
# Aiding recovered: of the last 3 shots at least 2 accepted, and one refused
# only by the resolver's own rules (ambiguous, prior-too-wide). A host stall
# under TCG delivers a few classical frames at once; their kernel stamps are
# irregular around that window, and the engine then widens the prior
# honestly (seen: one such shot in four loaded runs, a_prior_sigma 0.05 for
# 0.0013). Without the resync none of the last 3 is accepted.
tail -n 3 "$T/replay.csv.shots.csv" | awk -F, '$3 == "accepted" {ok++} $3 != "accepted" && $3 != "ambiguous" && $3 != "prior-too-wide" {bad++}
    END {exit !(ok >= 2 && bad == 0)}' \
  && echo "check: ok   aiding back: at least 2 of the last 3 shots accepted, none mismatched" \
  || { echo "check: FAIL aiding not back: fewer than 2 of the last 3 shots accepted, or one mismatched"; rc=1;
     tail -n 8 "$T/replay.csv.shots.csv" | cut -d, -f1-12 | sed 's/^/  shot: /';
     grep -v '^#' "$T/rec/gpio.log" | grep -v health | tail -n 8 | sed 's/^/  edge: /';
     grep -E '^(meta|end|s )' "$T/truth.txt" | tail -n 9 | sed 's/^/  truth: /'; }
awk -F, 'NR > 1 { no = int($10 / 2) % 2; if (!no) aided = 1; else if (aided) n++ }
         END { printf "MEASURE trigger_faults_unaided_outputs %d\n", n; exit n > 0 }' "$T/replay.csv" \
  | tee -a /tmp/measure.txt || { echo "check: FAIL fused outputs without aiding after the faults"; rc=1; }
echo "MEASURE trigger_faults_shots_accepted $(stat_of "$T/stats.txt" shots_accepted) shots" | tee -a /tmp/measure.txt
exit $rc
