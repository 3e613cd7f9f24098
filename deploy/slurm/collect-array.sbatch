#!/usr/bin/env bash
# Collection of Table 3's suite spread over 8 Slurm array tasks, one shard each, then one
# training job on the merged folders once the array is done:
#   jobid=$(sbatch --parsable deploy/slurm/collect-array.sbatch)
#   sbatch --dependency=afterok:$jobid deploy/slurm/train.sbatch
# OUT must be on a file system every node sees. Each task uses 2 cores (`--jobs 2`); a task
# killed by preemption resumes where it stopped when requeued (collect resumes from its ledger).
#SBATCH --job-name=bbsea-collect
#SBATCH --array=0-7
#SBATCH --cpus-per-task=2
#SBATCH --mem=4G
#SBATCH --time=02:00:00
#SBATCH --requeue
set -euo pipefail
OUT=${OUT:-$PWD/bbsea-shards}
TASKS=${TASKS:-suites/table3.json}
deploy/collect-shard.sh "$SLURM_ARRAY_TASK_ID" "$SLURM_ARRAY_TASK_COUNT" "$OUT" "$TASKS" --jobs 2
