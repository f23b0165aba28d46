# Fault session: known numbers of bad CRCs, wrong DLCs, unknown ids, counter
# gaps, lost cycles (missing trigger), readouts without their trigger, double
# triggers (glitches), and a burst that overflows qfusiond's socket queue.
# Every counter must equal the injected number exactly; the burst is
# accounted for exactly too (its frames carry reserved bits: each one either
# reaches the decoder as OutOfRange or is a counted socket drop). The fused
# output is compared with the truth within its own sigma, the overflow must
# show in the status health flags, the fusion must recover, the session must
# replay bit-identically, and no thread but the checkpoint writer may
# allocate after warm-up (periodic checkpoints on: STATE_DIRECTORY).
. "$HIL_DATA/lib.sh"
CFG=$HIL_DATA/hil_faults.toml
T=$HIL_TMP
# After the warm-up (2 shots, ~2.5 s = sample 500): every fault falls in the
# counted steady state. Shots run 0..19, samples 0..3999. The burst starts
# mid-cycle (sample 2300 = 11.5 s): the feeder is busy sending it for
# 80-150 ms of guest time, and an edge due meanwhile (sample 2200 is 1.3 ms
# before shot 11's) would go out late, just before its own readout, and
# count as a readout without its trigger.
FAULTS="--fault bad-crc@800 --fault bad-crc@1300 --fault bad-crc@3100
        --fault wrong-dlc@1000 --fault wrong-dlc@2900
        --fault unknown-id@1100 --fault unknown-id@1500 --fault unknown-id@2700 --fault unknown-id@3300
        --fault counter-gap@1700 --fault counter-gap@3000
        --fault missing-trigger@6 --fault orphan-readout@9
        --fault double-trigger@12 --fault double-trigger@15
        --fault burst@2300:3000"
# vcan hands every frame to the CPU's input backlog; when the burst at
# SCHED_FIFO 80 outruns the softirq (deferred to ksoftirqd on a busy CPU),
# what overflows the backlog (net.core.netdev_max_backlog) is lost before any
# socket. The kernel counts it (/proc/net/softnet_stat): with the default
# 1000 some runs lost ~2000 frames there; the guest sets 10000 (init) and
# the test asserts 0 there too, naming the count if not.
BACKLOG0=$(softnet_drops)
start_candump "$HIL_CAN_IF" "$T/capture.log"
STATE_DIRECTORY=$T/state:$T; export STATE_DIRECTORY   # checkpoints to $T/state; stats and recording in $T
QF_ALLOC_COUNT=$T/alloc.txt
start_qfusiond "$CFG" "$T/stats.txt" --record "$T/rec"
QF_ALLOC_COUNT=; unset STATE_DIRECTORY
# shellcheck disable=SC2086  # FAULTS is a list of arguments
qfusion-sim-feed --config "$CFG" --gpio-pull "$SIM_PULL" --truth "$T/truth.txt" $FAULTS &
FEED=$!
bg_add $FEED
wait_status_sets "$T/capture.log" 2 || die "no status sets after warm-up"
alloc_snapshot $QF_PID "$T/alloc.txt" || die "no allocation snapshot (counter not preloaded?)"
wait $FEED || die "feeder failed"
wait_quiet "$T/capture.log" || echo "hil-test: capture still growing"
alloc_snapshot $QF_PID "$T/alloc.txt" || die "no allocation snapshot at the end"
HWM=$(proc_hwm_kb $QF_PID)
SMAPS_RSS=$(proc_smaps_rss_kb $QF_PID)
rss_parts $QF_PID > "$T/rss_parts.txt"
stop $QF_PID || die "qfusiond exited with $?"
stop $CANDUMP_PID
sed 's/^/  /' "$T/qfusiond.err"
rc=0
echo "MEASURE fault_run_qfusiond_vmhwm $HWM KiB" | tee -a /tmp/measure.txt
sed 's/^/  rss: /' "$T/rss_parts.txt"
# Footprint with both helper threads (recorder, checkpoint writer) and the burst.
check_footprint fault_run_qfusiond_linux "$(stat_of "$T/stats.txt" maxrss_kb)" "$SMAPS_RSS" || rc=1
# Edges the feeder wrote > 100 ms late (host stalls under TCG): each one
# can look like a missed cycle to the trigger rules; named, not hidden.
awk '$1 == "end" {print "MEASURE feeder_late_edges " $11 " edges, max " $13 " ms"}' "$T/truth.txt" \
  | tee -a /tmp/measure.txt
# What the feeder put on the bus: "end sent N skipped S edges E burst B"
# (N = frames other than the burst, incl. the bad and unknown-id ones).
SENT=$(awk '$1 == "end" {print $3}' "$T/truth.txt")
EDGES=$(awk '$1 == "end" {print $7}' "$T/truth.txt")
BURST=$(awk '$1 == "end" {print $9}' "$T/truth.txt")
DROPS=$(stat_of "$T/stats.txt" socket_drops)
BACKLOG=$(($(softnet_drops) - BACKLOG0))
[ -n "$SENT" ] && [ -n "$BURST" ] && [ -n "$DROPS" ] || die "no feeder totals or socket_drops"
# Exact counts: bad CRC 3, wrong DLC 2, unknown id 4 (9 frames sent and
# refused); classical gaps 7 = 2 samples not sent + the 5 refused classical
# frames (none adjacent); the readout gap: shot 6's readout never sent;
# missing triggers 2 = the lost cycle (6) + the orphan's lost edge (9);
# glitches 2; one readout without its trigger (9); every edge sent seen.
# Burst: every frame sent reaches the decoder (no socket or backlog drop),
# and every burst frame is OutOfRange (decode_accepted holds every other
# frame); the receive buffer held the burst (can_rcvbuf_frames).
qfusion-hil-check stats "$T/stats.txt" \
  --expect 'decode_reject_bad_crc==3' --expect 'decode_reject_wrong_dlc==2' \
  --expect 'decode_reject_unknown_id==4' --expect 'decode_reject_bad_counter==0' \
  --expect 'decode_classical_gaps==7' --expect 'decode_readout_gaps==1' \
  --expect 'trigger_missing==2' --expect 'trigger_glitches==2' --expect "trigger_edges==$EDGES" \
  --expect 'engine_readouts_no_trigger==1' \
  --expect "decode_accepted==$((SENT - 9))" \
  --expect 'socket_drops==0' \
  --expect "can_rcvbuf_frames>=$BURST" \
  --expect "decode_frames==$((SENT + BURST - BACKLOG))" \
  --expect "decode_reject_out_of_range==$((BURST - BACKLOG))" \
  --expect 'shots_accepted>=10' || rc=1
if [ "$BACKLOG" -ne 0 ]; then
  echo "check: FAIL $BACKLOG frames lost in the kernel's input backlog (netdev_max_backlog $(cat /proc/sys/net/core/netdev_max_backlog))"
  rc=1
fi
# The burst's rejects show in the status sets (decode-rejects flag), and the
# flags clear again.
qfusion-hil-check health --config "$CFG" --capture "$T/capture.log" --flag 6 --recovered 3 || rc=1
[ $rc -eq 0 ] || grep -E '^(decode_|trigger_|engine_|shots_|socket_|can_rx|can_rcvbuf)' "$T/stats.txt" | sed 's/^/  stats: /'
# The fused output against the truth, within its own sigma (bounds derived
# in hil_check_fused.cpp).
qfusion-hil-check fused --config "$CFG" --truth "$T/truth.txt" --capture "$T/capture.log" > "$T/fused.txt" || rc=1
cat "$T/fused.txt"
grep '^MEASURE' "$T/fused.txt" >> /tmp/measure.txt
# Faults included, nothing allocates after warm-up but the checkpoint writer
# (off the loop: it builds its file paths per write).
qfusion-hil-check alloc --file "$T/alloc.txt" --pid $QF_PID --allow qf-checkpoint > "$T/alloc_check.txt" || rc=1
cat "$T/alloc_check.txt"
grep '^MEASURE' "$T/alloc_check.txt" | sed 's/ steady_state_/ fault_run_steady_state_/' >> /tmp/measure.txt
[ -s "$T/state/checkpoint" ] || { echo "hil-test: no checkpoint written"; rc=1; }
# The faulty session replays bit-identically too (rejects, glitches, gaps and
# the recorded health flags included).
qfusion-replay --config "$CFG" --candump "$T/rec/can.log" --gpio "$T/rec/gpio.log" --out-candump "$T/replay.log" \
  --expect "$T/rec/out.log" > "$T/replay.txt" 2>&1 || { cat "$T/replay.txt"; rc=1; }
qfusion-hil-check same --ids 0x200,0x210 "$T/capture.log" "$T/replay.log" || rc=1
echo "MEASURE fault_run_socket_drops $DROPS frames" | tee -a /tmp/measure.txt
echo "MEASURE fault_run_backlog_drops $BACKLOG frames" | tee -a /tmp/measure.txt
exit $rc
