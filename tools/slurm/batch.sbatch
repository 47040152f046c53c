#!/bin/bash
# One shard of a transformable batch per task of a Slurm job array; submitted by submit.sh:
#   sbatch --array=0-$((N-1)) batch.sbatch TRANSFORMABLE MANIFEST OUT N
# Task I runs the manifest's jobs k with k mod N = I into OUT/<job>/. A job whose report.json
# is complete is skipped, so resubmitting resumes. The task's CPUs reach TBB through
# SLURM_CPUS_PER_TASK (the default of --threads; a manifest job's "threads" wins).
# Options on sbatch's command line override these defaults.
#SBATCH --job-name=transformable
#SBATCH --cpus-per-task=2
#SBATCH --ntasks=1
set -euo pipefail
if [ $# -ne 4 ] || [ -z "${SLURM_ARRAY_TASK_ID:-}" ]; then
  echo "usage: sbatch --array=0-\$((N-1)) batch.sbatch TRANSFORMABLE MANIFEST OUT N" >&2
  exit 2
fi
bin=$1 manifest=$2 out=$3 shards=$4
echo "transformable batch: shard $SLURM_ARRAY_TASK_ID/$shards on $(hostname) with ${SLURM_CPUS_PER_TASK:-all} CPUs" >&2
exec "$bin" batch "$manifest" --out "$out" --shard "$SLURM_ARRAY_TASK_ID/$shards" --quiet
