# qfusiond's CPU and classical -> fused latency as ratios to a raw echo
# doing the same I/O (qfusion-hil-raw-echo, tests/hil/hil_raw_echo.cpp: the
# same socket, filter, trigger line, epoll wakeups and real-time set-up,
# one write per frame qfusiond would send, none of its decoding, fusion or
# helper threads), in this boot, on the same scenario: 200 Hz classical +
# 1 Hz shots on vcan0 (hil.toml, 2 x 6 s) and 4 kHz over CAN FD on vcan1
# (hil_fd.toml: 8-sample batch frames, output decimated to 200 Hz, 2 x 5 s).
# Each of the eight runs: candump, the process under test, the feeder;
# CPU = the run time of all its threads (/proc/PID/task/*/schedstat) from
# the feeder's start to the capture going quiet, over the guest time of that
# span (the guest's clock counts instructions, scripts/hil/run.sh: the same
# work gives the same CPU whatever the host's load); latency by
# qfusion-hil-check io-latency (nominal's pairing by order) on each capture.
# Asserted: both processes answered every block and every shot (the same
# output frame counts), CPU ratio <= 1.5 and p50 latency ratio <= 1.3 at
# both rates (the goals), p99 latency ratio <= 8 (at compare, below).
. "$HIL_DATA/lib.sh"
T=$HIL_TMP
rc=0
M=$T/measure.txt
: > "$M"
HZ_TICKS=100   # USER_HZ: /proc/PID/stat's clock ticks, 100 on every Linux ABI

# thread_ns PID: "comm ns" per thread (/proc/PID/task/*/schedstat: run time in ns).
thread_ns() {
  for d in /proc/$1/task/*; do echo "$(cat "$d/comm") $(cut -d' ' -f1 "$d/schedstat")"; done
}
# user_sys PID: "utime stime" in ticks.
user_sys() { awk '{print $14, $15}' "/proc/$1/stat"; }

# run_one NAME CONFIG TARGET [FEEDER ARGS...]: one run against TARGET
# (qfusiond or raw-echo); MEASURE lines NAME_cpu_percent, NAME_latency_*.
run_one() {
  name=$1; cfg=$2; target=$3; shift 3
  start_candump "$HIL_CAN_IF" "$T/$name.log"
  if [ "$target" = qfusiond ]; then
    start_qfusiond "$cfg" "$T/$name.stats"
    PID=$QF_PID
  else
    before=$(can_receivers "$HIL_CAN_IF")
    qfusion-hil-raw-echo --config "$cfg" 2> "$T/$name.err" &
    PID=$!
    bg_add $PID
    wait_for more_receivers "$HIL_CAN_IF" "$before" || die "raw echo did not bind its CAN socket"
    wait_for line_used_by "$SIM_CHIP" "$SIM_LINE" qfusion-hil-raw-echo || die "raw echo did not request the trigger line"
  fi
  c0=$(proc_cpu_ticks $PID)
  us0=$(user_sys $PID)
  thread_ns $PID > "$T/$name.threads0"
  w0=$(cut -d' ' -f1 /proc/uptime)
  qfusion-sim-feed --config "$cfg" --gpio-pull "$SIM_PULL" --truth "$T/$name.truth" "$@" 2> "$T/$name.feed" \
    || { cat "$T/$name.feed"; die "feeder failed ($name)"; }
  wait_quiet "$T/$name.log" || echo "hil-test: capture still growing ($name)"
  c1=$(proc_cpu_ticks $PID)
  us1=$(user_sys $PID)
  thread_ns $PID > "$T/$name.threads1"
  w1=$(cut -d' ' -f1 /proc/uptime)
  stop $PID || die "$target exited with $? ($name)"
  stop $CANDUMP_PID
  if [ "$target" = qfusiond ]; then
    cp "$T/qfusiond.err" "$T/$name.err"
    grep -E '^(wakeups|can_rx_frames|can_tx_frames|socket_drops|gpio_events) ' "$T/$name.stats" | sed 's/^/  stats: /'
  fi
  sed 's/^/  /' "$T/$name.err" | tail -n 3
  # CPU: the threads' run time (schedstat, ns; a thread started meanwhile
  # counts from 0) over the span -- the clock ticks (10 ms) are too coarse
  # for the ~50-100 ms a run takes in the instruction-counted guest.
  awk -v a="$w0" -v b="$w1" -v n="$name" -v c=$((c1 - c0)) -v hz=$HZ_TICKS \
    'NR == FNR {t0[$1] = $2; next} {ns += $2 - t0[$1]}
     END { printf "MEASURE %s_cpu_percent %.3f %% (%.1f ms run time in %.2f s; %d ticks)\n", n, 100 * ns / 1e9 / (b - a), ns / 1e6, b - a, c / 1 }' \
    "$T/$name.threads0" "$T/$name.threads1" | tee -a "$M"
  # Where it goes: user / system time, and per thread (schedstat, ns).
  echo "$us0 $us1" | awk -v n="$name" '{printf "MEASURE %s_user_ticks %d\nMEASURE %s_system_ticks %d\n", n, $3 - $1, n, $4 - $2}' \
    | tee -a "$M"
  awk -v n="$name" 'NR == FNR {a[$1] = $2; next} {printf "MEASURE %s_thread_%s_ms %.1f ms\n", n, $1, ($2 - a[$1]) / 1e6}' \
    "$T/$name.threads0" "$T/$name.threads1" | tee -a "$M"
  qfusion-hil-check io-latency --config "$cfg" --capture "$T/$name.log" --name "${name}_latency" > "$T/$name.lat" || rc=1
  cat "$T/$name.lat"
  grep '^MEASURE' "$T/$name.lat" >> "$M"
  echo "MEASURE ${name}_status_frames $(count_id "$T/$name.log" 210) frames" | tee -a "$M"
}

# combine NAME A B: NAME's MEASURE lines from runs A and B of one process:
# CPU %, latency p50 and p99 each from the less disturbed of the two runs
# (the smaller value), the counts summed. Under TCG a host stall mostly
# pushes a run up: the vCPU's lost time is charged to whatever task was
# running (CPU 15 % for the echo against 6.9 % in its other run, same boot)
# and the frames queued meanwhile are answered late (p50 3.9 ms against
# 221 us); one such run per process is outvoted, whichever process it hits.
# A long stall can also batch the frames and lower a run's CPU (2.1 %
# against 3.9 %, 1111 wakeups for 2506 frames): the wakeup counts are
# printed (stats, hil-raw-echo's line) to tell such a run apart.
combine() {
  awk -v n="$1" -v a="$2" -v b="$3" '
    function lo(x, y) { return (y == "" || x < y) ? x : y }
    $1 != "MEASURE" { next }
    $2 == a "_cpu_percent" || $2 == b "_cpu_percent" { c = lo($3 + 0, c) }
    $2 == a "_latency_median" || $2 == b "_latency_median" { p50 = lo($3 + 0, p50) }
    $2 == a "_latency_p99" || $2 == b "_latency_p99" { p99 = lo($3 + 0, p99) }
    $2 == a "_latency_count" || $2 == b "_latency_count" { k += $3 }
    $2 == a "_status_frames" || $2 == b "_status_frames" { s += $3 }
    END {
      printf "MEASURE %s_cpu_percent %.3f %%\n", n, c
      printf "MEASURE %s_latency_median %.1f us\nMEASURE %s_latency_p99 %.1f us\n", n, p50, n, p99
      printf "MEASURE %s_latency_count %d\nMEASURE %s_status_frames %d frames\n", n, k, n, s
    }' "$M" | tee -a "$M"
}

# compare RATE MAX_CPU MAX_P50 MAX_P99: the ratios of qfusiond's run over
# the echo's at RATE; the output frame counts must match.
compare() {
  q=qfusiond_$1; e=raw_echo_$1
  for k in latency_count status_frames; do
    a=$(awk -v k="${q}_$k" '$2 == k {print $3}' "$M"); b=$(awk -v k="${e}_$k" '$2 == k {print $3}' "$M")
    [ -n "$a" ] && [ "$a" = "$b" ] || { echo "hil-test: $k: qfusiond $a, raw echo $b (not the same I/O)"; rc=1; }
  done
  qfusion-hil-check ratio --measurements "$M" --of "${q}_cpu_percent" --over "${e}_cpu_percent" \
    --name "cpu_ratio_qfusiond_over_raw_echo_$1" --max "$2" > "$T/r.txt" || rc=1
  qfusion-hil-check ratio --measurements "$M" --of "${q}_latency_median" --over "${e}_latency_median" \
    --name "latency_p50_ratio_qfusiond_over_raw_echo_$1" --max "$3" >> "$T/r.txt" || rc=1
  qfusion-hil-check ratio --measurements "$M" --of "${q}_latency_p99" --over "${e}_latency_p99" \
    --name "latency_p99_ratio_qfusiond_over_raw_echo_$1" --max "$4" >> "$T/r.txt" || rc=1
  cat "$T/r.txt"
  grep '^MEASURE' "$T/r.txt" >> "$M"
}

# The clock source (under TCG not always the TSC: then every clock_gettime
# is a system call), for reading the system-time split.
echo "clocksource: $(cat /sys/devices/system/clocksource/clocksource0/current_clocksource)"
# Each rate in the order qfusiond, echo, echo, qfusiond (half-length runs):
# host load drifts within a boot, and A-B-B-A hits both processes alike to
# first order (A then B gave CPU ratios 1.12-1.92 for one build).
# 200 Hz classical + 1 Hz shots on vcan0 (as t20, shorter).
run_one qfusiond_200Hz_a "$HIL_DATA/hil.toml" qfusiond --duration 6
run_one raw_echo_200Hz_a "$HIL_DATA/hil.toml" raw-echo --duration 6
run_one raw_echo_200Hz_b "$HIL_DATA/hil.toml" raw-echo --duration 6
run_one qfusiond_200Hz_b "$HIL_DATA/hil.toml" qfusiond --duration 6
combine qfusiond_200Hz qfusiond_200Hz_a qfusiond_200Hz_b
combine raw_echo_200Hz raw_echo_200Hz_a raw_echo_200Hz_b

# 4 kHz over CAN FD on vcan1 (as t60, shorter; --fifo: the feeder stamps its
# batch frames at SCHED_FIFO 50, see t60).
ip link show vcan1 >/dev/null 2>&1 || ip link add dev vcan1 type vcan || die "cannot create vcan1"
ip link set vcan1 mtu 72 && ip link set up vcan1 || die "cannot set vcan1 to MTU 72"
HIL_CAN_IF=vcan1; export HIL_CAN_IF
run_one qfusiond_4kHz_a "$HIL_DATA/hil_fd.toml" qfusiond --duration 5 --fifo
run_one raw_echo_4kHz_a "$HIL_DATA/hil_fd.toml" raw-echo --duration 5 --fifo
run_one raw_echo_4kHz_b "$HIL_DATA/hil_fd.toml" raw-echo --duration 5 --fifo
run_one qfusiond_4kHz_b "$HIL_DATA/hil_fd.toml" qfusiond --duration 5 --fifo
combine qfusiond_4kHz qfusiond_4kHz_a qfusiond_4kHz_b
combine raw_echo_4kHz raw_echo_4kHz_a raw_echo_4kHz_b

# p99: the runs of a rate are seconds apart, so host stalls under TCG
# hit them unevenly: p99 ratios 0.32-1.31 seen here at load 3-7 with one
# run each (4.6 and 7.9 at load 9-10, where the other checks fail too),
# 0.46-4.3 with A-B-B-A at load 5-10, and 0.35-5.1 for
# qfusiond against the echo measured apart (t20 vs t10, docs); 8 is ~1.5x
# the worst of the latter. It catches a stall on >= 1 % of the blocks longer
# than 8x the echo's p99 (~3-5 ms at 200 Hz, ~20-35 ms at 4 kHz): 20 ms
# every 50th frame gave 50 (200 Hz) and 8.9 (4 kHz).
compare 200Hz 1.5 1.3 8.0
compare 4kHz 1.5 1.3 8.0
cat "$M" >> /tmp/measure.txt
exit $rc
