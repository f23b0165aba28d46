# Nominal session: qfusiond (linux backend) on vcan0 + gpio-sim, the feeder
# plays a 25 s scenario in real time; qfusiond's output frames (candump) are
# checked against the scenario's truth; the recorded session is replayed
# with qfusion-replay and must give bit-identical frames. Also measures
# qfusiond's CPU use, RSS and the rx -> fused tx latency.
. "$HIL_DATA/lib.sh"
CFG=$HIL_DATA/hil.toml
T=$HIL_TMP
start_candump "$HIL_CAN_IF" "$T/capture.log"
start_qfusiond "$CFG" "$T/stats.txt" --record "$T/rec"
qfusion-sim-feed --config "$CFG" --gpio-pull "$SIM_PULL" --truth "$T/truth.txt" || die "feeder failed"
wait_quiet "$T/capture.log" || echo "hil-test: capture still growing"
RSS=$(proc_rss_kb $QF_PID)
stop $QF_PID || die "qfusiond exited with $?"
stop $CANDUMP_PID
sed 's/^/  /' "$T/qfusiond.err"
echo "MEASURE qfusiond_rss_at_end $RSS KiB" | tee -a /tmp/measure.txt
rc=0
qfusion-hil-check nominal --config "$CFG" --truth "$T/truth.txt" --capture "$T/capture.log" \
  --stats "$T/stats.txt" > "$T/nominal.txt" || rc=1
cat "$T/nominal.txt"
grep '^MEASURE' "$T/nominal.txt" >> /tmp/measure.txt
# Latency ratio against the raw vcan echo of this boot (t10).
awk '$2 == "rx_to_fused_tx_latency_median" {q = $3} $2 == "vcan_echo_latency_median" {e = $3}
     END { if (e > 0) printf "MEASURE latency_ratio_qfusiond_over_vcan_echo %.3f\n", q / e }' /tmp/measure.txt \
  | tee -a /tmp/measure.txt
grep -E '^(cpu_s|wall_s|maxrss_kb|latency_|stamps_|socket_drops|can_max_batch|rt_)' "$T/stats.txt" | sed 's/^/  stats: /'
echo "recording: $(wc -l < "$T/rec/can.log") frames, $(grep -vc '^#' "$T/rec/gpio.log") edge/health records"
# Replay: the recording through qfusion-replay must give the frames qfusiond
# transmitted (both as captured on the bus and as qfusiond recorded them).
if command -v qfusion-replay >/dev/null; then
  qfusion-replay --config "$CFG" --candump "$T/rec/can.log" --gpio "$T/rec/gpio.log" --out-candump "$T/replay.log" \
    --expect "$T/rec/out.log" \
    > "$T/replay.txt" 2>&1 || { cat "$T/replay.txt"; rc=1; }
  qfusion-hil-check same --ids 0x200,0x210 "$T/capture.log" "$T/replay.log" || rc=1
  qfusion-hil-check same --ids 0x200,0x210 "$T/rec/out.log" "$T/replay.log" || rc=1
else
  echo "hil-test: qfusion-replay not built"; rc=1
fi
exit $rc
