# The raw vcan reference: a minimal echo process (one recvmsg, one write per
# frame, SCHED_FIFO like qfusiond) at 200 Hz; latency from the candump
# capture, the same method as for qfusiond's classical -> fused latency.
. "$HIL_DATA/lib.sh"
start_candump "$HIL_CAN_IF" "$HIL_TMP/echo.log"
before=$(can_receivers "$HIL_CAN_IF")
qfusion-hil-echo server "$HIL_CAN_IF" 0x7E0 0x7E8 --fifo 50 &
E=$!
bg_add $E
wait_for more_receivers "$HIL_CAN_IF" "$before" || die "echo server did not bind"
qfusion-hil-echo client "$HIL_CAN_IF" 0x7E0 1000 200 || die "echo client failed"
wait_quiet "$HIL_TMP/echo.log" || echo "hil-test: capture still growing"
stop $E
stop $CANDUMP_PID
set -o pipefail 2>/dev/null || true
qfusion-hil-check latency --capture "$HIL_TMP/echo.log" --request 0x7E0 --reply 0x7E8 --name vcan_echo_latency \
  | tee -a /tmp/measure.txt
