# The raw vcan reference alone: a minimal echo process (one recvmsg, one
# write, SCHED_FIFO 50) answers 1000 frames at 200 Hz; latency from a
# candump capture (lib.sh measure_vcan_echo). Reported; t20 bounds
# qfusiond's latency against the same echo running alongside it.
. "$HIL_DATA/lib.sh"
measure_vcan_echo "$HIL_TMP"
