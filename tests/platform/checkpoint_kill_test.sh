#!/bin/bash
# THE KILL TEST (docs/checkpoints.md): qfusiond on the sim backend as fast as
# it runs, checkpointing every 20 ms, is SIGKILLed N times at random moments
# (fixed-seed delays of 0-200 ms after its start-up line, so the kills land
# anywhere in the write / fsync / rename cycle). After every kill:
#   - DIR/checkpoint is a valid, compatible checkpoint (qfusiond
#     --check-checkpoint exits 0): the old one or a newer one, never torn;
#   - its sequence number never goes back;
#   - nothing was refused (no checkpoint.bad);
#   - the next start logs "resumed from checkpoint" with that sequence.
#
#   checkpoint_kill_test.sh QFUSIOND WORKDIR [N=100] [SEED=20261212]
set -u
Q=$1
W=$2
N=${3:-100}
SEED=${4:-20261212}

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
  kill -KILL "$pid" 2>/dev/null
  wait "$pid" 2>/dev/null
  out=$("$Q" --check-checkpoint "$W/state/checkpoint" --config "$W/kill.toml") ||
    fail "after kill $i (at +${delay} ms): checkpoint not valid: $out"
  seq=$(echo "$out" | awk '$1 == "sequence" { print $2 }')
  [ -n "$seq" ] && [ "$seq" -ge "$prev_seq" ] || fail "after kill $i: sequence went from $prev_seq to '$seq'"
  [ -e "$W/state/checkpoint.bad" ] && fail "after kill $i: a checkpoint was refused"
  # A temp file left behind: this kill hit between its creation and the rename.
  [ -e "$W/state/checkpoint.tmp" ] && midwrite=$((midwrite + 1))
  prev_seq=$seq
done
t1=$(date +%s.%N)
echo "kill test: $N SIGKILLs ($midwrite of them mid-write), every checkpoint valid, every restart resumed;" \
  "last checkpoint #$prev_seq;" \
  "$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.1f s", b - a }')"
