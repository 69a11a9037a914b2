#!/bin/bash
# One shard of an eyeray dataset per Slurm array task, all writing into one shared directory
# (docs/datasets.md#a-slurm-job-array). Submit from the eyeray checkout:
#   export SPEC=examples/datasets/near-eye-gaze.json OUT=/shared/near-eye-gaze
#   jobid=$(sbatch --parsable --array=0-15 --export=ALL examples/datasets/slurm-array.sh)
#   sbatch --dependency=afterok:$jobid --export=ALL --wrap './build/eyeray dataset "$SPEC" -o "$OUT"'  # the manifest
# SPEC, OUT and EYERAY (the program) may be set in the environment (sbatch --export=ALL,SPEC=...).
#SBATCH --job-name=eyeray-dataset
#SBATCH --cpus-per-task=4
#SBATCH --mem=2G
#SBATCH --time=04:00:00
#SBATCH --output=eyeray-dataset-%A_%a.log
set -euo pipefail
SPEC=${SPEC:-examples/datasets/near-eye-gaze.json}
OUT=${OUT:-datasets/near-eye-gaze}
: "${SLURM_ARRAY_TASK_ID:?submit with sbatch --array=0-(N-1)}"
# The shard count: SHARDS, or the array's size (the array running from 0 to N - 1). Set SHARDS
# when resubmitting single tasks (sbatch --array=7 --export=ALL,SHARDS=16 ...): a one-task
# array's size is 1.
SHARDS=${SHARDS:-${SLURM_ARRAY_TASK_COUNT:?}}
if [ "$SLURM_ARRAY_TASK_ID" -ge "$SHARDS" ]; then
  echo "slurm-array.sh: task $SLURM_ARRAY_TASK_ID of $SHARDS shards; set SHARDS to the whole array's size" >&2
  exit 2
fi
exec "${EYERAY:-./build/eyeray}" dataset "$SPEC" -o "$OUT" --shard "${SLURM_ARRAY_TASK_ID}/${SHARDS}" \
  --threads "${SLURM_CPUS_PER_TASK:-1}"
