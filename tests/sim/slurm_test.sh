#!/bin/bash
# A sharded sweep through a real Slurm: a single-node cluster on localhost
# (munged, slurmctld and slurmd started here, on their own socket and ports,
# all state in a temporary directory), scripts/slurm/submit_sweep.sh submits
# a job array of 3 shards of a 2-key sweep and the dependent merge, and the
# merged JSON and CSV must be byte-identical to the sweep run directly.
# The daemons are always stopped. Without Slurm or munge this fails under
# CI=true and skips (77) elsewhere, saying why.
#   slurm_test.sh QFUSION_SIM SCENARIO.toml SCRIPTS_SLURM_DIR WORKDIR
set -u
SIM=$1
CONF=$2
SLURM_DIR=$3
WORK=$4
TIMEOUT_S=${SLURM_TEST_TIMEOUT_S:-50}

for tool in munged slurmctld slurmd sbatch sinfo squeue scontrol; do
  if ! command -v "$tool" >/dev/null 2>&1 && ! [ -x "/usr/sbin/$tool" ]; then
    if [ "${CI:-}" = true ]; then
      echo "FAIL: $tool not found: install slurm-wlm and munge (scripts/bootstrap.sh)"
      exit 1
    fi
    echo "SKIP: $tool not found: this test needs slurm-wlm and munge (scripts/bootstrap.sh); it cannot run here"
    exit 77
  fi
done
PATH=$PATH:/usr/sbin

rm -rf "$WORK" && mkdir -p "$WORK" || exit 1
WORK=$(cd "$WORK" && pwd)
D=$(mktemp -d /tmp/qfusion-slurm.XXXXXX) || exit 1  # short: unix socket paths are limited to 108 bytes
chmod 711 "$D"  # munged wants its socket directory reachable
mkdir -p "$D/state" "$D/spool" "$D/munge"
pids=()
cleanup() {
  local p
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null; done
  for p in "${pids[@]}"; do
    for _ in 1 2 3 4 5 6 7 8 9 10; do kill -0 "$p" 2>/dev/null || break; sleep 0.2; done
    kill -9 "$p" 2>/dev/null
  done
  rm -rf "$D"
}
trap cleanup EXIT
logs() {
  local f
  for f in "$D"/munged.log "$D"/slurmctld.log "$D"/slurmctld.out "$D"/slurmd.log "$D"/slurmd.out "$WORK"/shards/*.log; do
    [ -e "$f" ] || continue
    echo "----- $f (last 40 lines)"
    tail -n 40 "$f"
  done
}
die() {
  echo "FAIL: $*"
  logs
  exit 1
}

# munge: a fresh key, its own socket.
dd if=/dev/urandom of="$D/munge/munge.key" bs=1024 count=1 2>/dev/null && chmod 400 "$D/munge/munge.key"
munged --force --foreground --socket="$D/munge/munge.socket" --key-file="$D/munge/munge.key" \
  --pid-file="$D/munge/munged.pid" --seed-file="$D/munge/munged.seed" --log-file="$D/munged.log" 2>>"$D/munged.log" &
pids+=($!)
for _ in $(seq 50); do [ -S "$D/munge/munge.socket" ] && break; sleep 0.1; done
[ -S "$D/munge/munge.socket" ] || die "munged did not create its socket"

# Ports: a free pair from the PID (other test runs may have a cluster up too).
base=$((20000 + ($$ % 20000) * 2))
user=$(id -un)
cat >"$D/slurm.conf" <<CONF
ClusterName=qfusiontest
SlurmctldHost=localhost
SlurmctldPort=$base
SlurmdPort=$((base + 1))
SlurmUser=$user
SlurmdUser=$user
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$D/munge/munge.socket
StateSaveLocation=$D/state
SlurmdSpoolDir=$D/spool
SlurmctldPidFile=$D/slurmctld.pid
SlurmdPidFile=$D/slurmd.pid
SlurmctldLogFile=$D/slurmctld.log
SlurmdLogFile=$D/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
# A container: no cgroups, processes tracked by their parent.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/builtin
MpiDefault=none
ReturnToService=2
MinJobAge=300
NodeName=localhost NodeAddr=127.0.0.1 CPUs=2 State=UNKNOWN
PartitionName=test Nodes=localhost Default=YES MaxTime=10 State=UP
CONF
export SLURM_CONF=$D/slurm.conf

slurmctld -D -i -f "$D/slurm.conf" >"$D/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -N localhost -f "$D/slurm.conf" >"$D/slurmd.out" 2>&1 &
pids+=($!)

start=$SECONDS
state=""
while [ $((SECONDS - start)) -lt 20 ]; do
  state=$(sinfo -h -n localhost -o %T 2>/dev/null)
  [ "$state" = idle ] && break
  sleep 0.5
done
[ "$state" = idle ] || die "the node is not idle after 20 s (sinfo: '${state}'; $(cat "$D/slurmctld.out" "$D/slurmd.out"))"

# The sweep: 2 keys, 2 x 3 points, in 3 shards.
cp "$CONF" "$WORK/scenario.toml"
cd "$WORK" || exit 1
ARGS=(--config "$WORK/scenario.toml" --vary engine.atom.half_interrogation_s=5e-4,1e-3
      --vary sim.shot_period_s=0.5,1,2 --runs 6 --at 5,20)
"$SIM" sweep "${ARGS[@]}" --quiet --json direct.json --csv direct.csv || die "the direct sweep failed"
out=$(bash "$SLURM_DIR/submit_sweep.sh" -n 3 -s "$SIM" -d "$WORK/shards" -o "$WORK/merged" -- "${ARGS[@]}") ||
  die "submit_sweep.sh failed: $out"
array=$(echo "$out" | sed -n 's/^array //p')
merge=$(echo "$out" | sed -n 's/^merge //p')
[ -n "$array" ] && [ -n "$merge" ] || die "no job ids from submit_sweep.sh: $out"
echo "submitted array $array, merge $merge (after ok)"

while [ $((SECONDS - start)) -lt "$TIMEOUT_S" ]; do
  [ -z "$(squeue -h -j "$array,$merge" -o %i 2>/dev/null)" ] && [ -e merged.csv ] && break
  sleep 0.5
done
[ -z "$(squeue -h -j "$array,$merge" -o %i 2>/dev/null)" ] ||
  die "jobs still queued or running after ${TIMEOUT_S} s: $(squeue -j "$array,$merge" 2>&1)"
for k in 0 1 2; do
  [ -e "shards/shard.$k.of.3" ] || die "array task $k wrote no shard file"
done
[ -e merged.json ] && [ -e merged.csv ] || die "the merge job wrote no output"
cmp direct.json merged.json || die "merged JSON differs from the direct sweep"
cmp direct.csv merged.csv || die "merged CSV differs from the direct sweep"
echo "slurm: 3 array tasks and the dependent merge: byte-identical to the direct sweep ($((SECONDS - start)) s)"
exit 0
