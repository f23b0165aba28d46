# CAN FD at 4 kHz: the classical sensor at 4 kHz sends batch frames of 8
# samples (500 CAN FD frames/s) on vcan1 (made here, MTU 72: FD-capable;
# t10..t50 keep vcan0 to themselves). qfusiond (can.fd, output
# decimated to 200 Hz) must keep up: no socket drop, every frame decoded
# (decode_accepted == frames the feeder sent, no reject); its fused frames
# are checked against the truth like the 200 Hz run (each against the mean
# truth of its 20 samples); the recorded FD session must replay bit-identically.
# Also: FD input on a classic interface (MTU 16) is refused with the
# fix in the message. Measures the daemon's CPU share and the latency at 4 kHz.
. "$HIL_DATA/lib.sh"
CFG=$HIL_DATA/hil_fd.toml
T=$HIL_TMP
rc=0
ip link show vcan1 >/dev/null 2>&1 || ip link add dev vcan1 type vcan || die "cannot create vcan1"
ip link set vcan1 mtu 72 && ip link set up vcan1 || die "cannot set vcan1 to MTU 72"
ip link show vcan1 | grep -q 'mtu 72' || die "vcan1 has not MTU 72: $(ip link show vcan1)"
HIL_CAN_IF=vcan1; export HIL_CAN_IF

# 1. FD input on a classic interface (vcan2 set to MTU 16, a classic CAN
# controller's; vcan itself starts at 72): a clear error, before any run.
ip link show vcan2 >/dev/null 2>&1 || ip link add dev vcan2 type vcan || die "cannot create vcan2"
ip link set vcan2 mtu 16 && ip link set up vcan2 || die "cannot set vcan2 to MTU 16"
sed 's/^interface = "vcan1"/interface = "vcan2"/' "$CFG" > "$T/classic_if.toml"
if qfusiond --config "$T/classic_if.toml" --backend linux --allow-root --duration 1 2> "$T/mtu.err"; then
  echo "hil-test: qfusiond ran FD input on vcan2 (MTU 16)"; rc=1
fi
grep -q "can.fd: interface 'vcan2' has MTU 16, CAN FD needs 72" "$T/mtu.err" \
  || { echo "hil-test: no MTU error for vcan2:"; cat "$T/mtu.err"; rc=1; }

# 2. The 4 kHz session.
start_candump vcan1 "$T/capture.log"
start_qfusiond "$CFG" "$T/stats.txt" --record "$T/rec"
# --fifo: the feeder stands for a sensor stamping its own frames; at
# SCHED_FIFO 50 (qfusiond's) the daemon cannot preempt it between taking
# LastSampleAge and the write (which would shift that batch's instants).
qfusion-sim-feed --config "$CFG" --gpio-pull "$SIM_PULL" --truth "$T/truth.txt" --fifo 2> "$T/feed.err" &
FEED=$!
bg_add $FEED
wait $FEED || { cat "$T/feed.err"; die "feeder failed"; }
cat "$T/feed.err"
wait_quiet "$T/capture.log" || echo "hil-test: capture still growing"
stop $QF_PID || die "qfusiond exited with $?"
stop $CANDUMP_PID
sed 's/^/  /' "$T/qfusiond.err"
grep -E '^(cpu_s|wall_s|maxrss_kb|latency_|socket_drops|can_rx_|can_fd|can_max_batch|decode_|output_decimation|fused_sent|shots_|engine_|batch_stamp_)' \
  "$T/stats.txt" | sed 's/^/  stats: /'

# The batch frames' sample instants as the daemon reconstructs them (rx
# stamp - LastSampleAge, bytes 4-5): steps between frames (nominally 2 ms).
awk 'function hx(h,  i, v) { v = 0; for (i = 1; i <= length(h); i++) v = v * 16 + index("0123456789ABCDEF", substr(h, i, 1)) - 1; return v }
  $2 == "vcan1" && $3 ~ /^101##/ { d = substr($3, 7); t = substr($1, 2, length($1) - 2) * 1e6;
  age = hx(substr(d, 11, 2) substr(d, 9, 2)); s = t - age;
  if (n++) { st = s - p; if (st < 250) { back++; if (back <= 3) print "  backwards step " st " us at line " NR ": " prev " / " $0 " age " age }
             if (st > mx) mx = st; if (st < mn || n == 2) mn = st }; p = s; prev = $0 }
  END { printf "MEASURE fd4k_batch_instant_step min %.0f us max %.0f us, %d steps < 1 sample\n", mn, mx, back }' \
  "$T/rec/can.log" | tee -a /tmp/measure.txt

# Every frame the feeder sent reached the decoder and was accepted.
SENT=$(awk '$1 == "end" {print $3}' "$T/truth.txt")
ACC=$(stat_of "$T/stats.txt" decode_accepted)
FRAMES=$(stat_of "$T/stats.txt" decode_frames)
FD=$(stat_of "$T/stats.txt" can_rx_fd_frames)
BATCHES=$(count_id "$T/capture.log" 101)
echo "MEASURE fd_frames_sent $SENT frames (batch $BATCHES)" | tee -a /tmp/measure.txt
[ "$(stat_of "$T/stats.txt" can_fd)" = 1 ] || { echo "hil-test: qfusiond did not enable CAN FD"; rc=1; }
[ -n "$SENT" ] && [ "$ACC" = "$SENT" ] && [ "$FRAMES" = "$SENT" ] \
  || { echo "hil-test: decode_accepted $ACC, decode_frames $FRAMES, sent $SENT"; rc=1; }
[ "$BATCHES" -gt 10000 ] && [ "$FD" = "$BATCHES" ] \
  || { echo "hil-test: $FD FD frames received, $BATCHES batch frames on the bus"; rc=1; }
[ "$(stat_of "$T/stats.txt" socket_drops)" = 0 ] || { echo "hil-test: socket drops at 4 kHz"; rc=1; }

# The output against the truth, as in t20 (the CPU and latency MEASURE lines come from here).
# Shots accepted: 0.6 here, t20 has 0.8. With the 4 kHz window (cubic,
# the group delay) this run accepts 21 of 25 (0.84, as the simulated backend
# at 4 kHz); a host stall under TCG widens a window's prior (t50), and 25
# shots leave little room: 0.6 allows 10 refusals, while the 200 Hz-style
# prediction at 4 kHz gave 0.52-0.56. The bias bound is 3 sigma of the bias
# sigma at the last shot (0.86e-3 m/s^2 measured with 21 shots, 0.88e-3 with
# 14: 2.7e-3; t20's 1.5e-3 is for its ~20 shots at 200 Hz, whose prior is
# less noisy). The fringe and fused-error checks are t20's.
qfusion-hil-check nominal --config "$CFG" --truth "$T/truth.txt" --capture "$T/capture.log" \
  --stats "$T/stats.txt" --min-accepted 0.6 --max-bias-error 2.7e-3 > "$T/nominal.txt" || rc=1
cat "$T/nominal.txt"
grep '^MEASURE' "$T/nominal.txt" | sed 's/^MEASURE /MEASURE fd4k_/' >> /tmp/measure.txt

# Replay of the FD recording: the frames qfusiond sent, bit for bit.
qfusion-replay --config "$CFG" --candump "$T/rec/can.log" --gpio "$T/rec/gpio.log" --out-candump "$T/replay.log" \
  --expect "$T/rec/out.log" > "$T/replay.txt" 2>&1 || { cat "$T/replay.txt"; rc=1; }
grep -E '^(expect|outputs|decoder)' "$T/replay.txt" | sed 's/^/  replay: /'
grep -q '##' "$T/rec/can.log" || { echo "hil-test: no FD line (##) in the recording"; rc=1; }
qfusion-hil-check same --ids 0x200,0x210 "$T/capture.log" "$T/replay.log" || rc=1
exit $rc
