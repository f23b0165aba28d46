#!/bin/bash
# One shard of a qfusion-sim sweep, as one task of a Slurm job array
# (docs/slurm.md). Task K of an array 0..N-1 runs shard K/N and writes
# OUTDIR/shard.K.of.N for merge.sbatch.
#   sbatch --array=0-$((N-1)) sweep_shard.sbatch QFUSION_SIM OUTDIR N SWEEP-ARGS...
# SWEEP-ARGS are qfusion-sim sweep's (--config FILE --vary KEY=... --runs ...),
# the same for every task: that is what makes the shards one sweep.
#SBATCH --job-name=qfusion-sweep
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
set -euo pipefail
if [ $# -lt 4 ] || [ -z "${SLURM_ARRAY_TASK_ID:-}" ]; then
  echo "usage: sbatch --array=0-<N-1> $0 QFUSION_SIM OUTDIR N SWEEP-ARGS..." >&2
  exit 2
fi
SIM=$1
OUTDIR=$2
N=$3
shift 3
K=$SLURM_ARRAY_TASK_ID
mkdir -p "$OUTDIR"
# Written under a temporary name and renamed: a shard file that exists is complete.
"$SIM" sweep "$@" --quiet --threads "${SLURM_CPUS_PER_TASK:-1}" --shard "$K/$N" --shard-file "$OUTDIR/shard.$K.of.$N.tmp"
mv "$OUTDIR/shard.$K.of.$N.tmp" "$OUTDIR/shard.$K.of.$N"
