# Least privilege and checkpoints on the linux backend, on the real kernel
# stacks (vcan + gpio-sim): qfusiond (as root with --allow-root: the VM has
# no other users) must hold exactly CAP_NET_RAW + CAP_SYS_NICE (hil.toml has
# SCHED_FIFO 50) in the effective, permitted and bounding sets, nothing
# inheritable or ambient, NoNewPrivs 1, and still get SCHED_FIFO and
# mlockall; with a state directory it checkpoints, and the next start
# resumes from the checkpoint written at the clean stop.
. "$HIL_DATA/lib.sh"
T=$HIL_TMP
CFG=$T/hil-state.toml
mkdir -p "$T/logs"
{ cat "$HIL_DATA/hil.toml"; printf '\n[paths]\nstate_dir = "%s/state"\nlog_dir = "%s/logs"\ncheckpoint_period_s = 0.2\n' "$T" "$T"; } > "$CFG"
rc=0
expect() {  # expect FIELD VALUE
  got=$(awk -v k="$1:" '$1 == k { print $2 }' "/proc/$QF_PID/status")
  if [ "$got" = "$2" ]; then
    echo "hil-test: qfusiond $1 $got"
  else
    echo "hil-test: qfusiond $1 is '$got', expected '$2'"
    rc=1
  fi
}

start_qfusiond "$CFG" "$T/logs/stats1.txt"
expect CapInh 0000000000000000
expect CapPrm 0000000000802000
expect CapEff 0000000000802000
expect CapBnd 0000000000802000
expect CapAmb 0000000000000000
expect NoNewPrivs 1
wait_for test -s "$T/state/checkpoint" || { echo "hil-test: no periodic checkpoint"; rc=1; }
stop $QF_PID || die "qfusiond exited with $?"
grep -q "no checkpoint at $T/state/checkpoint: starting fresh" "$T/qfusiond.err" || { echo "hil-test: first start not fresh"; rc=1; }
grep 'privileges:' "$T/qfusiond.err" | sed 's/^/  /'
for k in rt_fifo rt_mlock; do
  grep -q "^$k 1" "$T/logs/stats1.txt" || { echo "hil-test: $k is not 1 after the drop"; rc=1; }
done
qfusiond --check-checkpoint "$T/state/checkpoint" --config "$CFG" > "$T/check.txt" || { cat "$T/check.txt"; rc=1; }
seq=$(awk '$1 == "sequence" { print $2 }' "$T/check.txt")

start_qfusiond "$CFG" "$T/logs/stats2.txt"
stop $QF_PID || die "qfusiond exited with $?"
grep "resumed from checkpoint $T/state/checkpoint: .*checkpoint #$seq\$" "$T/qfusiond.err" ||
  { echo "hil-test: the second start did not resume from checkpoint #$seq"; sed 's/^/  /' "$T/qfusiond.err"; rc=1; }

# A write path outside the state / log directories is refused.
qfusiond --config "$CFG" --allow-root --stats "$T/stats.txt" > "$T/outside.txt" 2>&1
code=$?
if [ $code -ne 2 ] || ! grep -q "refused: --stats = $T/stats.txt resolves to" "$T/outside.txt"; then
  echo "hil-test: --stats outside: exit $code"; cat "$T/outside.txt"; rc=1
fi
# Without --allow-root the linux backend refuses to run as root.
qfusiond --config "$CFG" --backend linux > "$T/refused.txt" 2>&1
code=$?
if [ $code -ne 2 ] || ! grep -q "refusing to run the linux backend as root" "$T/refused.txt"; then
  echo "hil-test: root without --user/--allow-root: exit $code"; cat "$T/refused.txt"; rc=1
fi
exit $rc
