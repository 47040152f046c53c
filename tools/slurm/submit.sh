#!/usr/bin/env bash
# Submits a transformable batch as a Slurm job array, one shard per task, and a summary job.
# Usage: tools/slurm/submit.sh MANIFEST N OUT [SBATCH_OPTION...]
#   MANIFEST  the batch manifest (its scene paths are relative to it)
#   N         the number of shards: array tasks 0..N-1, task I runs the jobs k with k mod N = I
#   OUT       the folder of the job folders, on a filesystem every node shares
#   SBATCH_OPTION...  passed to the array's sbatch, e.g. --cpus-per-task=4 --time=2:00:00
# Environment: TRANSFORMABLE, the binary (default: build/transformable of this checkout), on a
# path every node shares; sbatch's own SBATCH_PARTITION, SBATCH_ACCOUNT, ... apply to both jobs.
# Prints "ARRAY_JOB_ID SUMMARY_JOB_ID" on stdout. The job logs go to OUT/slurm-logs/.
#
# The summary job depends on the array with afterany, not afterok: it runs when every task has
# ended, however they ended, so OUT/summary.md also shows the jobs that failed. A run whose check
# found collisions fails its task (batch exits 1) but has written its report, which the summary
# shows with collision_free false; a job that crashed or hit the time limit has no report.json and
# is missing from the summary (its task's log says why). Resubmitting the same command runs only
# the jobs without a complete report. Which tasks failed: sacct -j ARRAY_JOB_ID (or scontrol show
# job while the cluster keeps finished jobs).
set -euo pipefail
usage() {
  echo "usage: $0 MANIFEST N OUT [SBATCH_OPTION...]" >&2
  exit 2
}
[ $# -ge 3 ] || usage
manifest=$1 shards=$2 out=$3
shift 3
case $shards in '' | *[!0-9]* | 0*) echo "$0: N must be a positive whole number, got '$shards'" >&2; exit 2 ;; esac
[ -f "$manifest" ] || { echo "$0: $manifest: no such file" >&2; exit 2; }
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
bin=${TRANSFORMABLE:-$here/../../build/transformable}
[ -x "$bin" ] || { echo "$0: $bin: not an executable (build it, or set TRANSFORMABLE)" >&2; exit 2; }
command -v sbatch >/dev/null || { echo "$0: sbatch not found" >&2; exit 2; }
# Absolute paths: the jobs may start in another folder, on another node.
bin=$(realpath "$bin")
manifest=$(realpath "$manifest")
mkdir -p "$out/slurm-logs"  # Slurm opens the log files before the job starts
out=$(realpath "$out")

array=$(sbatch --parsable --array="0-$((shards - 1))" --output="$out/slurm-logs/batch-%A_%a.out" \
  "$@" "$here/batch.sbatch" "$bin" "$manifest" "$out" "$shards")
array=${array%%;*}  # "id;cluster" on a multi-cluster setup
summary=$(sbatch --parsable --dependency="afterany:$array" --kill-on-invalid-dep=yes --job-name=transformable-summary \
  --ntasks=1 --cpus-per-task=1 --output="$out/slurm-logs/summary-%j.out" \
  --wrap="$(printf '%q summarize %q --format md > %q && mv %q %q' "$bin" "$out" "$out/summary.md.partial" \
    "$out/summary.md.partial" "$out/summary.md")")
summary=${summary%%;*}
echo "transformable: submitted the array $array ($shards tasks) and the summary $summary (writes $out/summary.md)" >&2
echo "$array $summary"
