# Helpers for the HIL tests (sourced; busybox ash).
# Never rely on fixed sleeps under emulation: poll for the state instead.

# wait_for CMD...: retry for up to ~10 s.
wait_for() {
  i=0
  until "$@"; do
    i=$((i + 1))
    [ $i -ge 200 ] && return 1
    sleep 0.05
  done
}

# can_receivers IF: number of receivers registered on IF, over every list of
# the CAN core (all: no filter; fil/sff/eff/inv: id filters; err: error frames).
can_receivers() {
  awk -v i="$1" '$1 == i {n++} END {print n + 0}' /proc/net/can/rcvlist_all /proc/net/can/rcvlist_fil \
    /proc/net/can/rcvlist_sff /proc/net/can/rcvlist_eff /proc/net/can/rcvlist_inv /proc/net/can/rcvlist_err 2>/dev/null
}

# more_receivers IF N: more than N receivers registered on IF.
more_receivers() { [ "$(can_receivers "$1")" -gt "$2" ]; }

# Background processes of a test are ended when it exits, whatever happens.
BG_PIDS=""
bg_add() { BG_PIDS="$BG_PIDS $1"; }
cleanup() { for p in $BG_PIDS; do kill -TERM "$p" 2>/dev/null; done; wait 2>/dev/null; }
trap cleanup EXIT

# die MSG: fail the test with a message (and the daemon's stderr, if any).
die() {
  echo "hil-test: $*"
  [ -s "$HIL_TMP/qfusiond.err" ] && sed 's/^/  qfusiond: /' "$HIL_TMP/qfusiond.err" | tail -n 20
  exit 1
}

# count_id FILE ID: frames with that id (hex, as candump prints it) in a capture.
count_id() { grep -c " $2#" "$1" 2>/dev/null; true; }

# line_used_by CHIP LINE CONSUMER: the GPIO line is requested by CONSUMER.
line_used_by() { gpioinfo "$1" | grep -E "^[[:space:]]+line[[:space:]]+$2:.*\"$3\"" >/dev/null; }

# start_candump IF FILE: candump -L (log format, kernel rx stamps) in the
# background; waits until its socket is bound. Sets CANDUMP_PID.
start_candump() {
  before=$(can_receivers "$1")
  candump -L -r 4194304 "$1" > "$2" 2>/dev/null &   # 4 MiB: a capture must not drop
  CANDUMP_PID=$!
  bg_add $CANDUMP_PID
  wait_for more_receivers "$1" "$before" || die "candump did not bind on $1"
}

# start_qfusiond CONFIG STATS [ARGS...]: qfusiond in the background; waits
# until it has bound its CAN socket and requested the trigger line. Sets QF_PID.
start_qfusiond() {
  cfg=$1; stats=$2; shift 2
  before=$(can_receivers "$HIL_CAN_IF")
  # The VM runs everything as root: --allow-root (capabilities are still dropped).
  # QF_ALLOC_COUNT=FILE: with the allocation counter preloaded (snapshots to FILE).
  env ${QF_ALLOC_COUNT:+LD_PRELOAD=$ALLOC_SO QFUSION_ALLOC_COUNT_FILE=$QF_ALLOC_COUNT} \
    qfusiond --config "$cfg" --backend linux --allow-root --stats "$stats" "$@" 2> "$HIL_TMP/qfusiond.err" &
  QF_PID=$!
  bg_add $QF_PID
  wait_for more_receivers "$HIL_CAN_IF" "$before" || die "qfusiond did not bind its CAN socket"
  wait_for line_used_by "$SIM_CHIP" "$SIM_LINE" qfusiond || die "qfusiond did not request the trigger line"
}

# stop PID: SIGTERM and wait (clean shutdown); returns the process's status.
stop() { kill -TERM "$1" 2>/dev/null; wait "$1"; }

# wait_quiet FILE: the file stopped growing (0.3 s without a new line; at
# most ~10 s): the daemon has answered whatever it will answer.
wait_quiet() {
  i=0
  n=$(wc -l < "$1")
  while [ $i -lt 30 ]; do
    sleep 0.3
    m=$(wc -l < "$1")
    [ "$m" = "$n" ] && return 0
    n=$m
    i=$((i + 1))
  done
  return 1
}

# stat_of FILE KEY: a value from a "key value" stats file.
stat_of() { awk -v k="$2" '$1 == k {print $2}' "$1"; }

# proc_cpu_ticks PID: utime + stime of a process, in clock ticks.
proc_cpu_ticks() { awk '{print $14 + $15}' "/proc/$1/stat"; }

# proc_rss_kb PID
proc_rss_kb() { awk '/^VmRSS:/ {print $2}' "/proc/$1/status"; }

# qfusiond's max RSS bound in the HIL runs (t20, t30): 6.0-6.2 MiB measured,
# ~1 MiB of margin (docs/linux-backend.md, "Footprint").
QF_MAXRSS_LIMIT_KB=7168

# proc_hwm_kb PID: the peak resident set (VmHWM, what getrusage's ru_maxrss reports).
proc_hwm_kb() { awk '/^VmHWM:/ {print $2}' "/proc/$1/status"; }

# proc_smaps_rss_kb PID: the resident set counted page by page
# (/proc/PID/smaps_rollup). VmRSS / VmHWM come from counters that lag: with
# every page locked (MCL_CURRENT without MCL_ONFAULT) they read 6.4 MiB where
# the page walk finds 8.0 MiB.
proc_smaps_rss_kb() { awk '/^Rss:/ {print $2}' "/proc/$1/smaps_rollup"; }

# check_footprint NAME MAXRSS_KB SMAPS_RSS_KB: both within QF_MAXRSS_LIMIT_KB;
# MEASURE lines to /tmp/measure.txt; returns 1 if either is above.
check_footprint() {
  echo "MEASURE ${1}_maxrss $2 KiB" | tee -a /tmp/measure.txt
  echo "MEASURE ${1}_smaps_rss $3 KiB" | tee -a /tmp/measure.txt
  if [ "${2:-999999}" -le "$QF_MAXRSS_LIMIT_KB" ] && [ "${3:-999999}" -le "$QF_MAXRSS_LIMIT_KB" ]; then
    echo "check: ok   $1 max RSS $2 KiB, resident at the end $3 KiB (smaps): both <= $QF_MAXRSS_LIMIT_KB KiB"
    return 0
  fi
  echo "check: FAIL $1 max RSS $2 KiB, resident at the end $3 KiB (smaps): above $QF_MAXRSS_LIMIT_KB KiB"
  return 1
}

# rss_parts PID: resident KiB per mapping from /proc/PID/smaps, largest first
# ("KiB name": the file, [heap], [stack], or "[anon START-END]" for other
# anonymous memory: thread stacks, large allocations).
rss_parts() {
  awk '/^[0-9a-f]+-[0-9a-f]+ / { name = $6; if (name == "") name = "[anon " $1 "]"; next }
       /^Rss:/ { rss[name] += $2 }
       END { for (n in rss) if (rss[n] > 0) print rss[n], n }' "/proc/$1/smaps" | sort -rn
}

# The LD_PRELOAD allocation counter (tests/hil/alloc_count.cpp).
ALLOC_SO=/usr/bin/libqfusion_hil_alloc_count.so

# alloc_snapshot PID FILE: the preloaded counter appends a per-thread
# snapshot to FILE on SIGUSR1; returns once it is complete.
snapshots_in() { [ "$(grep -c '^end' "$1" 2>/dev/null)" -ge "$2" ]; }
alloc_snapshot() {
  n=$(grep -c '^end' "$2" 2>/dev/null)
  kill -USR1 "$1" || return 1
  wait_for snapshots_in "$2" $((n + 1))
}

# wait_status_sets FILE N: N status sets (4 frames of id 210 each) are in
# the capture (at most ~20 s): the warm-up marker of the allocation check.
has_status_sets() { [ "$(count_id "$1" 210)" -ge $(($2 * 4)) ]; }
wait_status_sets() { wait_for has_status_sets "$1" "$2" || wait_for has_status_sets "$1" "$2"; }

# start_echo_server: the raw vcan reference, a minimal echo process (one
# recvmsg, one write per frame, SCHED_FIFO like qfusiond) answering 0x7E0
# with 0x7E8; waits until it is bound. Sets ECHO_PID.
start_echo_server() {
  ebefore=$(can_receivers "$HIL_CAN_IF")
  qfusion-hil-echo server "$HIL_CAN_IF" 0x7E0 0x7E8 --fifo 50 &
  ECHO_PID=$!
  bg_add $ECHO_PID
  wait_for more_receivers "$HIL_CAN_IF" "$ebefore" || die "echo server did not bind"
}

# echo_latency CAPTURE NAME DIR: request -> reply latency of the echo from a
# candump capture (the same method as qfusiond's classical -> fused latency);
# MEASURE lines also to /tmp/measure.txt.
echo_latency() {
  qfusion-hil-check latency --capture "$1" --request 0x7E0 --reply 0x7E8 --name "$2" > "$3/$2.txt"
  erc=$?
  cat "$3/$2.txt"
  grep '^MEASURE' "$3/$2.txt" >> /tmp/measure.txt
  return $erc
}

# measure_vcan_echo DIR: the echo alone, 1000 frames at 200 Hz.
measure_vcan_echo() {
  start_candump "$HIL_CAN_IF" "$1/echo.log"
  start_echo_server
  qfusion-hil-echo client "$HIL_CAN_IF" 0x7E0 1000 200 || die "echo client failed"
  wait_quiet "$1/echo.log" || echo "hil-test: capture still growing"
  stop $ECHO_PID
  stop $CANDUMP_PID
  echo_latency "$1/echo.log" vcan_echo_latency "$1"
}

# softnet_drops: frames the kernel dropped before any socket (per-CPU input
# backlog full: /proc/net/softnet_stat column 2, hex), summed over CPUs.
softnet_drops() {
  s=0
  for h in $(awk '{print $2}' /proc/net/softnet_stat); do s=$((s + 0x$h)); done
  echo $s
}
