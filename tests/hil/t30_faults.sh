# Fault session: bad CRC, wrong DLC, unknown id, counter gap, a lost cycle
# (missing trigger), a readout without its trigger, a double trigger
# (glitch) and a burst that overflows qfusiond's socket queue. Every fault
# must be counted with its reason, the overflow must show in the status
# health flags, the fusion must recover (last shots accepted), and the
# recorded session must replay bit-identically.
. "$HIL_DATA/lib.sh"
CFG=$HIL_DATA/hil_faults.toml
T=$HIL_TMP
start_candump "$HIL_CAN_IF" "$T/capture.log"
start_qfusiond "$CFG" "$T/stats.txt" --record "$T/rec"
qfusion-sim-feed --config "$CFG" --gpio-pull "$SIM_PULL" --truth "$T/truth.txt" \
  --fault bad-crc@300 --fault wrong-dlc@500 --fault unknown-id@700 --fault counter-gap@900 \
  --fault missing-trigger@6 --fault orphan-readout@9 --fault double-trigger@12 --fault burst@2200:3000 \
  || die "feeder failed"
wait_quiet "$T/capture.log" || echo "hil-test: capture still growing"
stop $QF_PID || die "qfusiond exited with $?"
stop $CANDUMP_PID
sed 's/^/  /' "$T/qfusiond.err"
rc=0
qfusion-hil-check stats "$T/stats.txt" \
  --expect 'decode_reject_bad_crc>=1' --expect 'decode_reject_wrong_dlc>=1' \
  --expect 'decode_reject_unknown_id>=1' --expect 'decode_classical_gaps>=1' \
  --expect 'trigger_missing>=2' --expect 'trigger_glitches>=1' \
  --expect 'engine_readouts_no_trigger>=1' --expect 'socket_drops>0' \
  --expect 'shots_accepted>=10' || rc=1
# kCanRxOverflow = health bit 4 (protocol::health_flags), and recovery.
qfusion-hil-check health --config "$CFG" --capture "$T/capture.log" --flag 4 --recovered 3 || rc=1
[ $rc -eq 0 ] || grep -E '^(decode_|trigger_|engine_|shots_|socket_)' "$T/stats.txt" | sed 's/^/  stats: /'
# The faulty session replays bit-identically too (rejects, glitches, gaps and
# the recorded health flags included).
qfusion-replay --config "$CFG" --candump "$T/rec/can.log" --gpio "$T/rec/gpio.log" --out-candump "$T/replay.log" \
  --expect "$T/rec/out.log" > "$T/replay.txt" 2>&1 || { cat "$T/replay.txt"; rc=1; }
qfusion-hil-check same --ids 0x200,0x210 "$T/capture.log" "$T/replay.log" || rc=1
echo "MEASURE fault_run_socket_drops $(stat_of "$T/stats.txt" socket_drops) frames" | tee -a /tmp/measure.txt
exit $rc
