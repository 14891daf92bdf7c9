#!/bin/bash
# A trident sweep as a Slurm job array: array task K of N runs shard K/N of
# the sweep into one folder that every node sees (a shared file system).
# Cases already complete are skipped, so a task that is killed and requeued,
# or an array submitted again, resumes where it stopped.
#
#   sbatch --array=1-8 problems/cluster/sweep.sbatch PROBLEM.toml OUT
#   sbatch --dependency=afterany:JOBID --wrap "trident index OUT"   # sweep.csv of every shard
#
# TRIDENT names the binary (default: trident on PATH). Each task uses the
# cores Slurm gives it (--cpus-per-task), one case per core.
#SBATCH --job-name=trident-sweep
#SBATCH --cpus-per-task=1
#SBATCH --requeue
#SBATCH --output=trident-sweep-%A_%a.out
set -euo pipefail
if [ $# -ne 2 ]; then
  echo "usage: sbatch --array=1-N $0 PROBLEM.toml OUT" >&2
  exit 2
fi
: "${SLURM_ARRAY_TASK_ID:?submit as a job array: sbatch --array=1-N}"
shards=${SLURM_ARRAY_TASK_COUNT:?}
# Tasks may be numbered from any first index: --array=1-8 and --array=0-7 alike.
shard=$((SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN + 1))
exec "${TRIDENT:-trident}" run "$1" --out "$2" --shard "$shard/$shards" --jobs "${SLURM_CPUS_PER_TASK:-1}"
