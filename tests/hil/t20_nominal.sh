# Nominal session: qfusiond (linux backend) on vcan0 + gpio-sim, the feeder
# plays a 25 s scenario in real time; qfusiond's output frames (candump) are
# checked against the scenario's truth; the recorded session is replayed
# with qfusion-replay and must give bit-identical frames. Also measures
# qfusiond's CPU use and the rx -> fused tx latency, bounds its max RSS
# (mlockall on: docs/linux-backend.md, "Footprint") and that latency
# against a raw vcan echo running at the same time, and checks with a
# preloaded allocation counter that no thread of qfusiond allocates once
# warmed up.
. "$HIL_DATA/lib.sh"
T=$HIL_TMP
# hil.toml with the navigation sets on (checked below; t70's CPU ratios keep hil.toml as it is).
CFG=$T/hil_nav.toml
{ cat "$HIL_DATA/hil.toml"; printf '\n[output]\nnavigation_rate_hz = 10.0\n'; } > "$CFG"
rc=0
# The counter itself first: every allocation entry point must be seen.
LD_PRELOAD=$ALLOC_SO qfusion-hil-alloc-probe || rc=1
start_candump "$HIL_CAN_IF" "$T/capture.log"
start_echo_server
QF_ALLOC_COUNT=$T/alloc.txt
start_qfusiond "$CFG" "$T/stats.txt" --record "$T/rec"
QF_ALLOC_COUNT=
qfusion-sim-feed --config "$CFG" --gpio-pull "$SIM_PULL" --truth "$T/truth.txt" &
FEED=$!
bg_add $FEED
# The latency reference alongside (24 s of the 25 s scenario at 200 Hz, on
# ids qfusiond's kernel filter does not take): both paths see the same host.
qfusion-hil-echo client "$HIL_CAN_IF" 0x7E0 4800 200 &
ECHO_CLIENT=$!
bg_add $ECHO_CLIENT
# Warm-up: two shots through the whole path (fused frames, status sets,
# recording files opened and written); then the steady state is counted.
wait_status_sets "$T/capture.log" 2 || die "no status sets after warm-up"
alloc_snapshot $QF_PID "$T/alloc.txt" || die "no allocation snapshot (counter not preloaded?)"
wait $FEED || die "feeder failed"
wait $ECHO_CLIENT || die "echo client failed"
wait_quiet "$T/capture.log" || echo "hil-test: capture still growing"
alloc_snapshot $QF_PID "$T/alloc.txt" || die "no allocation snapshot at the end"
RSS=$(proc_rss_kb $QF_PID)
HWM=$(proc_hwm_kb $QF_PID)
SMAPS_RSS=$(proc_smaps_rss_kb $QF_PID)
rss_parts $QF_PID > "$T/rss_parts.txt"
stop $QF_PID || die "qfusiond exited with $?"
stop $ECHO_PID
stop $CANDUMP_PID
sed 's/^/  /' "$T/qfusiond.err"
echo "MEASURE qfusiond_rss_at_end $RSS KiB" | tee -a /tmp/measure.txt
echo "MEASURE qfusiond_vmhwm $HWM KiB" | tee -a /tmp/measure.txt
sed 's/^/  rss: /' "$T/rss_parts.txt"
# Footprint (docs/linux-backend.md, "Footprint"): the peak resident set over
# the whole run and the page-walk count at its end, mlockall on, the
# allocation counter preloaded (24 KiB).
check_footprint qfusiond_linux "$(stat_of "$T/stats.txt" maxrss_kb)" "$SMAPS_RSS" || rc=1
# Edges the feeder wrote > 100 ms late (host stalls under TCG): each one
# can look like a missed cycle to the trigger rules; named, not hidden.
awk '$1 == "end" {print "MEASURE feeder_late_edges " $11 " edges, max " $13 " ms"}' "$T/truth.txt" \
  | tee -a /tmp/measure.txt
qfusion-hil-check nominal --config "$CFG" --truth "$T/truth.txt" --capture "$T/capture.log" \
  --stats "$T/stats.txt" > "$T/nominal.txt" || rc=1
cat "$T/nominal.txt"
grep '^MEASURE' "$T/nominal.txt" >> /tmp/measure.txt
# The navigation sets ([output] navigation_rate_hz = 10) against the truth.
qfusion-hil-check nav --config "$CFG" --truth "$T/truth.txt" --capture "$T/capture.log" > "$T/nav.txt" || rc=1
cat "$T/nav.txt"
grep '^MEASURE' "$T/nav.txt" >> /tmp/measure.txt
# Loop and recorder alike: nothing allocates after warm-up (no checkpoint
# writer in this run: t30 has one).
qfusion-hil-check alloc --file "$T/alloc.txt" --pid $QF_PID > "$T/alloc_check.txt" || rc=1
cat "$T/alloc_check.txt"
grep '^MEASURE' "$T/alloc_check.txt" >> /tmp/measure.txt
# Added latency against the raw vcan echo that ran alongside, from the same
# capture. Ratios of p50 and of p99, not absolute times: TCG on a shared host
# stretches both paths alike, and measured at the same time they see the
# same stalls (an echo measured apart, in t10, gave p99 ratios 0.35-5.1 on
# this host: the two p99s came from different host loads). Seen alongside
# (2-core host, load 1.5-8): p50 ratio 1.26-1.70, p99 ratio 1.13-2.03.
# Bounds 2.5 and 4.0: ~1.5x and ~2x the worst seen, for TCG noise; a 1 ms
# stall per fused frame plus 20 ms every 50th (the failure test) gave
# 5.4-5.7 (p50) and 5.0-6.5 (p99).
echo_latency "$T/capture.log" vcan_echo_alongside_latency "$T" || rc=1
qfusion-hil-check latency-ratio --measurements /tmp/measure.txt --echo vcan_echo_alongside_latency \
  --max-p50 2.5 --max-p99 4.0 > "$T/ratio.txt" || rc=1
cat "$T/ratio.txt"
grep '^MEASURE' "$T/ratio.txt" >> /tmp/measure.txt
grep -E '^(cpu_s|wall_s|maxrss_kb|page_faults_|latency_|stamps_|socket_drops|can_max_batch|can_rcvbuf|rt_|shots_|trigger_)' "$T/stats.txt" \
  | sed 's/^/  stats: /'
echo "recording: $(wc -l < "$T/rec/can.log") frames, $(grep -vc '^#' "$T/rec/gpio.log") edge/health records"
# Replay: the recording through qfusion-replay must give the frames qfusiond
# transmitted (both as captured on the bus and as qfusiond recorded them).
if command -v qfusion-replay >/dev/null; then
  qfusion-replay --config "$CFG" --candump "$T/rec/can.log" --gpio "$T/rec/gpio.log" --out-candump "$T/replay.log" \
    --expect "$T/rec/out.log" \
    > "$T/replay.txt" 2>&1 || { cat "$T/replay.txt"; rc=1; }
  qfusion-hil-check same --ids 0x200,0x210,0x220 "$T/capture.log" "$T/replay.log" || rc=1
  qfusion-hil-check same --ids 0x200,0x210,0x220 "$T/rec/out.log" "$T/replay.log" || rc=1
else
  echo "hil-test: qfusion-replay not built"; rc=1
fi
exit $rc
