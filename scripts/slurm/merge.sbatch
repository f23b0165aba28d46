#!/bin/bash
# The merge step of a sharded qfusion-sim sweep (docs/slurm.md): after every
# task of the array succeeded (sbatch --dependency=afterok:ARRAY_JOB), merge
# OUTDIR/shard.K.of.N for K = 0..N-1 into PREFIX.json and PREFIX.csv.
#   sbatch --dependency=afterok:JOBID merge.sbatch QFUSION_SIM OUTDIR N PREFIX
#SBATCH --job-name=qfusion-merge
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
set -euo pipefail
if [ $# -ne 4 ]; then
  echo "usage: sbatch --dependency=afterok:JOBID $0 QFUSION_SIM OUTDIR N PREFIX" >&2
  exit 2
fi
SIM=$1
OUTDIR=$2
N=$3
PREFIX=$4
shards=()
for ((k = 0; k < N; k++)); do shards+=("$OUTDIR/shard.$k.of.$N"); done
# merge names any missing, duplicate or foreign shard and fails.
"$SIM" merge "${shards[@]}" --json "$PREFIX.json" --csv "$PREFIX.csv"
