#!/bin/bash
# THE KILL TEST (docs/checkpoints.md): qfusiond on the sim backend as fast as
# it runs, checkpointing every 20 ms with a slowed writer (test-only
# QFUSION_TEST_CHECKPOINT_STEP_DELAY_MS: a 5 ms sleep after the write, after
# fsync and after the rename), is SIGKILLed N times at random moments
# (fixed-seed delays of 0-200 ms after its start-up line, so the kills land
# anywhere in the write / fsync / rename cycle). After every kill:
#   - the kill hit a running qfusiond and `wait` reports SIGKILL (137): a
#     daemon that crashed or exited on its own fails the test;
#   - DIR/checkpoint is a valid, compatible checkpoint (qfusiond
#     --check-checkpoint exits 0): the old one or a newer one, never torn;
#   - its sequence number never goes back;
#   - nothing was refused (no checkpoint.bad);
#   - the next start logs "resumed from checkpoint" with that sequence.
# Over all rounds:
#   - the sequence advanced by >= 2 in at least MIN_ADVANCED rounds (the
#     writer keeps writing: one that stops after its first checkpoint, per
#     run or for good, advances by at most 1);
#   - at least MIN_MIDWRITE kills landed mid-write (a checkpoint.tmp left
#     behind), so the old-or-new property was exercised where it matters.
# The two minimums are derived below, next to their values.
#
#   checkpoint_kill_test.sh QFUSIOND WORKDIR [N=100] [SEED=20261212]
set -u
Q=$1
W=$2
N=${3:-100}
SEED=${4:-20261212}

# Slowed writer: each write spends >= 3 x 5 ms in its steps, 10 ms of them
# with checkpoint.tmp present (between its creation and the rename).
STEP_MS=5
export QFUSION_TEST_CHECKPOINT_STEP_DELAY_MS=$STEP_MS

# MIN_ADVANCED: a run's first checkpoint is taken 20 ms after its loop
# starts and is on disk >= 15 ms later, its second is taken at 40 ms and on
# disk by ~60 ms; 71 of the 100 seeded delays are >= 60 ms. Half of the
# rounds (50) leaves room for 21 of those to be stalled by a loaded machine,
# while a writer that stops after its first checkpoint (per run or for good)
# makes 0 such rounds. (Measured: 76-83 of 100.)
MIN_ADVANCED=$((N / 2))
# MIN_MIDWRITE: the temp file exists >= 2 x 5 ms of each ~20 ms cycle
# (snapshots come every 20 ms, a write takes >= 15 ms), so a kill after the
# first write has started (>= 25 ms: 86 of the 100 seeded delays) is
# mid-write with p >= 0.5: >= 43 expected, sd ~4.6. 30 is ~2.8 sd below that
# conservative mean. (Measured: 61-64 of 100; 22-29 without the slowed
# writer, whose window is the fsync alone.)
MIN_MIDWRITE=$((N * 30 / 100))

pid=
fail() {
  echo "FAIL: $*"
  [ -n "$pid" ] && kill -KILL "$pid" 2>/dev/null
  echo "run.log:"; cat "$W/run.log"
  exit 1
}

rm -rf "$W"
mkdir -p "$W" || fail "cannot create $W"
cat >"$W/kill.toml" <<TOML
[paths]
state_dir = "$W/state"
checkpoint_period_s = 0.02
[sim]
pacing = 0
duration_s = 1e7
TOML

# Waits (up to 10 s) for qfusiond's start-up decision line in run.log.
wait_started() {
  local pid=$1 k
  for k in $(seq 1 2000); do
    grep -qE "resumed from checkpoint|no checkpoint at|checkpoint refused" "$W/run.log" 2>/dev/null && return 0
    kill -0 "$pid" 2>/dev/null || return 1
    sleep 0.005
  done
  return 1
}

RANDOM=$SEED
prev_seq=0
midwrite=0
advanced=0
t0=$(date +%s.%N)
for i in $(seq 1 "$N"); do
  rm -f "$W/run.log"  # the child's redirection may come after our first look
  "$Q" --config "$W/kill.toml" --print none >/dev/null 2>"$W/run.log" &
  pid=$!
  wait_started "$pid" || fail "run $i: no start-up line"
  if [ "$i" -eq 1 ]; then
    grep -q "no checkpoint at" "$W/run.log" || fail "run 1 should start fresh"
    sleep 0.2  # the first run must get at least one checkpoint out
  else
    line=$(grep "resumed from checkpoint" "$W/run.log") || fail "run $i did not resume from the checkpoint left by kill $((i - 1))"
    case "$line" in
      *"checkpoint #$prev_seq") ;;
      *) fail "run $i resumed from another checkpoint than #$prev_seq: $line" ;;
    esac
  fi
  delay=$((RANDOM % 201))
  sleep "$(printf '0.%03d' "$delay")"
  # A zombie can still be signalled, so a daemon that died on its own shows
  # up in wait's status rather than here; a reaped one fails here.
  kill -KILL "$pid" 2>/dev/null || fail "run $i: no qfusiond to kill at +${delay} ms (it exited on its own)"
  wait "$pid" 2>/dev/null
  st=$?
  [ "$st" -eq 137 ] || fail "run $i: qfusiond ended with status $st, not by the SIGKILL (137) at +${delay} ms"
  pid=
  out=$("$Q" --check-checkpoint "$W/state/checkpoint" --config "$W/kill.toml") ||
    fail "after kill $i (at +${delay} ms): checkpoint not valid: $out"
  seq=$(echo "$out" | awk '$1 == "sequence" { print $2 }')
  [ -n "$seq" ] && [ "$seq" -ge "$prev_seq" ] || fail "after kill $i: sequence went from $prev_seq to '$seq'"
  [ -e "$W/state/checkpoint.bad" ] && fail "after kill $i: a checkpoint was refused"
  # A temp file left behind: this kill hit between its creation and the rename.
  tmp=0
  [ -e "$W/state/checkpoint.tmp" ] && tmp=1 && midwrite=$((midwrite + 1))
  [ "$seq" -ge $((prev_seq + 2)) ] && advanced=$((advanced + 1))
  echo "$i $delay $((seq - prev_seq)) $tmp" >>"$W/rounds.txt"  # round, kill delay ms, advance, mid-write
  prev_seq=$seq
done
t1=$(date +%s.%N)
[ "$advanced" -ge "$MIN_ADVANCED" ] ||
  fail "the sequence advanced by >= 2 in only $advanced of $N rounds (at least $MIN_ADVANCED required): does the writer stop writing?"
[ "$midwrite" -ge "$MIN_MIDWRITE" ] ||
  fail "only $midwrite of $N kills landed mid-write (at least $MIN_MIDWRITE required): is the slowed writer (QFUSION_TEST_CHECKPOINT_STEP_DELAY_MS) in effect?"
echo "kill test: $N SIGKILLs, each ended by SIGKILL; $midwrite mid-write; sequence advanced by >= 2 in $advanced rounds;" \
  "every checkpoint valid, every restart resumed; last checkpoint #$prev_seq;" \
  "$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.1f s", b - a }')"
