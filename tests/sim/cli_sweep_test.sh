#!/bin/bash
# qfusion-sim sweep and merge: the same bytes for any --threads; the shards
# of N = 1, 2, 3, 4, 5, 7 (unequal blocks, and for 7 > 6 points an empty
# one) merge, in any order, into the JSON and CSV of the unsharded sweep;
# refusals (missing, duplicate, foreign or truncated shard, K out of range,
# a key the parser does not know or a value out of its range, a grid past
# 10^5 points) exit 2 with
# their message.
#   cli_sweep_test.sh QFUSION_SIM SCENARIO.toml WORKDIR
set -u
SIM=$1
CONF=$2
WORK=$3
rm -rf "$WORK" && mkdir -p "$WORK" || exit 1
cd "$WORK" || exit 1
cp "$CONF" scenario.toml
fail=0
GRID=(--config scenario.toml --vary engine.atom.half_interrogation_s=5e-4,1e-3 --vary sim.shot_period_s=0.5,1,2
      --runs 6 --at 5,20 --quiet)

"$SIM" sweep "${GRID[@]}" --threads 1 --json ref.json --csv ref.csv || { echo "FAIL: sweep exit $?"; exit 1; }
"$SIM" sweep "${GRID[@]}" --threads 2 --json t2.json --csv t2.csv || { echo "FAIL: sweep --threads 2 exit $?"; fail=1; }
cmp ref.json t2.json && cmp ref.csv t2.csv || { echo "FAIL: --threads 1 and 2 differ"; fail=1; }
[ "$(wc -l <ref.csv)" = 7 ] || { echo "FAIL: ref.csv has $(wc -l <ref.csv) lines, want header + 6 points"; fail=1; }
grep -q '"velocity_rms": [0-9]' ref.json || { echo "FAIL: no velocity_rms number in ref.json"; fail=1; }

for n in 1 2 3 4 5 7; do
  files=()
  for ((k = n - 1; k >= 0; k--)); do  # merged in reverse order
    "$SIM" sweep "${GRID[@]}" --threads 2 --shard "$k/$n" --shard-file "s$n.$k.shard" ||
      { echo "FAIL: shard $k/$n exit $?"; fail=1; }
    files+=("s$n.$k.shard")
  done
  "$SIM" merge "${files[@]}" --json "m$n.json" --csv "m$n.csv" || { echo "FAIL: merge of $n shards exit $?"; fail=1; }
  cmp ref.json "m$n.json" || { echo "FAIL: merged JSON of $n shards differs from the unsharded sweep"; fail=1; }
  cmp ref.csv "m$n.csv" || { echo "FAIL: merged CSV of $n shards differs from the unsharded sweep"; fail=1; }
done
# N = 7 > 6 points: one shard holds no point.
grep -q '^point ' s7.0.shard && { echo "FAIL: shard 0/7 of 6 points should be empty"; fail=1; }

# expect_refusal WHAT MESSAGE-REGEX COMMAND...: exit 2 and the message on stderr.
expect_refusal() {
  local what=$1 re=$2
  shift 2
  "$@" >/dev/null 2>err.txt
  local rc=$?
  if [ "$rc" != 2 ] || ! grep -qE -- "$re" err.txt; then
    echo "FAIL: $what: exit $rc, stderr: $(cat err.txt) (want exit 2 and /$re/)"
    fail=1
  fi
}
expect_refusal "missing shard" 'missing shard 1/3 \(have 2 of 3\)' "$SIM" merge s3.0.shard s3.2.shard --json x.json
expect_refusal "duplicate shard" 'duplicate shard 2/3: s3.2.shard and s3.2.shard' \
  "$SIM" merge s3.0.shard s3.1.shard s3.2.shard s3.2.shard --json x.json
"$SIM" sweep "${GRID[@]}" --seed 8 --shard 1/3 --shard-file other.shard || fail=1
expect_refusal "shards of different sweeps" 'other.shard is a shard of a different sweep \(fingerprint [0-9a-f]{16}\) than s3.0.shard' \
  "$SIM" merge s3.0.shard other.shard s3.2.shard --json x.json
expect_refusal "different N" 's2.1.shard is shard 1/2 but s3.0.shard is one of 3 shards' \
  "$SIM" merge s3.0.shard s2.1.shard s3.2.shard --json x.json
head -c 300 s3.1.shard >cut.shard
expect_refusal "truncated shard" 'cut.shard: not a sweep shard file' "$SIM" merge s3.0.shard cut.shard s3.2.shard --json x.json
expect_refusal "not a shard" 'ref.csv: not a sweep shard file' "$SIM" merge ref.csv --json x.json
expect_refusal "no such shard file" 'cannot read shard file nope.shard' "$SIM" merge nope.shard --json x.json
expect_refusal "K out of range" 'K out of range \(0 <= K < N = 3' "$SIM" sweep "${GRID[@]}" --shard 3/3 --shard-file x.shard
expect_refusal "N = 0" 'N must be 1' "$SIM" sweep "${GRID[@]}" --shard 0/0 --shard-file x.shard
expect_refusal "bad --shard" 'must be K/N' "$SIM" sweep "${GRID[@]}" --shard 1 --shard-file x.shard
expect_refusal "unknown key" "--vary engine.atom.bogus=1: unknown key 'engine.atom.bogus'" \
  "$SIM" sweep --config scenario.toml --vary engine.atom.bogus=1 --json x.json
expect_refusal "value out of range" 'engine.atom.half_interrogation_s=20: engine.atom.half_interrogation_s = 20: must be > 0 and <= 10 s' \
  "$SIM" sweep --config scenario.toml --vary engine.atom.half_interrogation_s=1e-3,20 --json x.json
expect_refusal "--at past the end" '--at 30 s is not within the duration' "$SIM" sweep "${GRID[@]}" --at 30 --json x.json
v50=$(seq -s, 1 50)
# (its first point is invalid too: without the size check that is refused instead, at once)
expect_refusal "grid too large" 'the grid has more than 100000 points' \
  "$SIM" sweep --config scenario.toml --vary sim.duration_s=-1,$v50 --vary sim.run_index=$v50 --vary sim.pacing=$v50 --json x.json
[ -e x.json ] && { echo "FAIL: a refused sweep wrote x.json"; fail=1; }

[ $fail = 0 ] && echo "sweep, shards and merge: OK"
exit $fail
