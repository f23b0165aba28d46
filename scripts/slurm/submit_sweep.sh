#!/bin/bash
# Submits a qfusion-sim sweep to Slurm as a job array of N shards and a merge
# job that runs when all of them succeeded (docs/slurm.md).
#   submit_sweep.sh [-n N] [-s QFUSION_SIM] [-d OUTDIR] [-o PREFIX] [-a "SBATCH ARGS"] -- SWEEP-ARGS...
#     -n N        shards (array tasks) [default 4]
#     -s PATH     qfusion-sim, on a path every node sees [default: qfusion-sim on PATH]
#     -d OUTDIR   shard files [default ./sweep-shards]
#     -o PREFIX   merged PREFIX.json and PREFIX.csv [default ./sweep]
#     -a ARGS     extra sbatch arguments for both jobs (partition, time, account), word-split
# Prints "array JOBID" and "merge JOBID".
set -euo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)
N=4
SIM=$(command -v qfusion-sim || true)
OUTDIR=$PWD/sweep-shards
PREFIX=$PWD/sweep
EXTRA=""
while getopts "n:s:d:o:a:" opt; do
  case $opt in
    n) N=$OPTARG ;;
    s) SIM=$OPTARG ;;
    d) OUTDIR=$OPTARG ;;
    o) PREFIX=$OPTARG ;;
    a) EXTRA=$OPTARG ;;
    *) sed -n '2,11p' "$0" >&2; exit 2 ;;
  esac
done
shift $((OPTIND - 1))
[ "${1:-}" = "--" ] && shift
if ! [[ $N =~ ^[1-9][0-9]*$ ]] || [ -z "$SIM" ] || [ $# -eq 0 ]; then
  sed -n '2,11p' "$0" >&2
  exit 2
fi
mkdir -p "$OUTDIR" "$(dirname "$PREFIX")"
# shellcheck disable=SC2086 # EXTRA is a list of sbatch arguments
array=$(sbatch --parsable $EXTRA --array="0-$((N - 1))" --output="$OUTDIR/shard.%a.log" \
  "$HERE/sweep_shard.sbatch" "$SIM" "$OUTDIR" "$N" "$@")
array=${array%%;*}
# shellcheck disable=SC2086
merge=$(sbatch --parsable $EXTRA --dependency="afterok:$array" --kill-on-invalid-dep=yes \
  --output="$OUTDIR/merge.log" "$HERE/merge.sbatch" "$SIM" "$OUTDIR" "$N" "$PREFIX")
merge=${merge%%;*}
echo "array $array"
echo "merge $merge"
