#!/usr/bin/env bash
# One `rigcast batch` manifest spread over a Slurm job array: task I of N runs shard I/N.
# Shards own disjoint output files, so tasks need no coordination; a task that is killed or
# preempted resumes where it stopped when resubmitted (finished outputs are skipped).
# Usage: sbatch --array=1-8 samples/slurm_batch.sh batch.json
#SBATCH --job-name=rigcast-batch
#SBATCH --cpus-per-task=8
#SBATCH --mem=4G
#SBATCH --time=04:00:00
#SBATCH --output=rigcast-batch-%A_%a.log
#SBATCH --requeue
set -euo pipefail
manifest=${1:?usage: sbatch --array=1-N slurm_batch.sh MANIFEST.json}
shards=${SLURM_ARRAY_TASK_COUNT:?run as a job array: sbatch --array=1-N}
rigcast=${RIGCAST:-rigcast}
# Exit code 2 when an item failed: the shard's report (report.shardIofN.json/.html in the
# output folder) names it.
exec "$rigcast" batch "$manifest" --jobs "${SLURM_CPUS_PER_TASK:-1}" \
  --shard "${SLURM_ARRAY_TASK_ID}/${shards}"
