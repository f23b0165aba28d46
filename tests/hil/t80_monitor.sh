# qfusion-monitor live on vcan0: qfusiond (linux backend) and the feeder's
# scenario cut to 10 s, the monitor beside a candump capture from before the
# first frame to after the last. Its exit snapshot (--no-ui --dump: the same
# model and SocketCAN source as the terminal view) must count every fused
# frame and status set the capture holds, one decision per set, nothing bad
# and no fused frame missing. Reports the monitor's CPU time.
. "$HIL_DATA/lib.sh"
CFG=$HIL_DATA/hil.toml
T=$HIL_TMP
rc=0
command -v qfusion-monitor >/dev/null || die "qfusion-monitor not built"
start_candump "$HIL_CAN_IF" "$T/mon_capture.log"
start_qfusiond "$CFG" "$T/mon_stats.txt"
before=$(can_receivers "$HIL_CAN_IF")
qfusion-monitor --config "$CFG" --interface "$HIL_CAN_IF" --no-ui --duration 120 --dump "$T/monitor.txt" \
  > "$T/monitor.out" 2>&1 &
MON=$!
bg_add $MON
wait_for more_receivers "$HIL_CAN_IF" "$before" || die "qfusion-monitor did not bind its CAN socket"
T0=$(awk '{print $1}' /proc/uptime)
qfusion-sim-feed --config "$CFG" --gpio-pull "$SIM_PULL" --duration 10 &
FEED=$!
bg_add $FEED
wait $FEED || die "feeder failed"
wait_quiet "$T/mon_capture.log" || echo "hil-test: capture still growing"
TICKS=$(proc_cpu_ticks $MON)
T1=$(awk '{print $1}' /proc/uptime)
stop $MON || die "qfusion-monitor exited with $?"
stop $QF_PID || die "qfusiond exited with $?"
stop $CANDUMP_PID
cat "$T/monitor.out"
sed 's/^/  monitor: /' "$T/monitor.txt"
snap() { awk -v k="$1" '$1 == k {print $2}' "$T/monitor.txt"; }
FUSED=$(count_id "$T/mon_capture.log" 200)
STATUS=$(count_id "$T/mon_capture.log" 210)
echo "capture: $FUSED fused frames, $STATUS status frames"
[ "$FUSED" -gt 1500 ] || { echo "hil-test: only $FUSED fused frames in 10 s at 200 Hz"; rc=1; }
[ "$STATUS" -ge 32 ] || { echo "hil-test: only $STATUS status frames (8+ sets expected)"; rc=1; }
[ "$(snap fused)" = "$FUSED" ] || { echo "hil-test: monitor fused $(snap fused) != capture $FUSED"; rc=1; }
[ "$(snap status_frames)" = "$STATUS" ] || { echo "hil-test: monitor status frames $(snap status_frames) != $STATUS"; rc=1; }
[ "$(snap status_sets)" = $((STATUS / 4)) ] || { echo "hil-test: monitor sets $(snap status_sets) != $((STATUS / 4))"; rc=1; }
DEC=$(awk '$1 == "decision" {n += $3} END {print n + 0}' "$T/monitor.txt")
[ "$DEC" = "$(snap status_sets)" ] || { echo "hil-test: decisions $DEC != sets $(snap status_sets)"; rc=1; }
for k in bad_fused bad_status broken_sets fused_gaps other_ids source_errors; do
  [ "$(snap $k)" = 0 ] || { echo "hil-test: monitor $k = $(snap $k)"; rc=1; }
done
grep -q '^bias ' "$T/monitor.txt" || { echo "hil-test: no bias decoded"; rc=1; }
echo "MEASURE qfusion_monitor_cpu $(awk -v t="$TICKS" -v a="$T0" -v b="$T1" \
  'BEGIN {printf "%.2f s over %.1f s wall (%.2f %%)", t / 100, b - a, t / (b - a)}') " | tee -a /tmp/measure.txt
exit $rc
