#!/bin/bash
# OptiWorld dataset run as a Slurm job array: one shard per array task.
#
#   optiworld dataset cases scenes/ --variants full,no-safety --sweep safe=0:4:5 --out cases.jsonl
#   sbatch --array=0-99 assets/cluster/slurm_array.sh cases.jsonl /shared/run1
#   optiworld dataset status /shared/run1 --shards 100     # while it runs
#   optiworld dataset merge /shared/run1                   # when every task is done
#
# Each task runs shard SLURM_ARRAY_TASK_ID of SLURM_ARRAY_TASK_COUNT (read by
# `dataset run` itself). A pre-empted or failed task can be resubmitted as is: complete
# cases are skipped. OUT must be on a filesystem every node sees.
#SBATCH --job-name=optiworld-dataset
#SBATCH --cpus-per-task=4
#SBATCH --mem=8G
#SBATCH --time=02:00:00
#SBATCH --requeue
#SBATCH --output=optiworld-%A_%a.log
set -euo pipefail
CASES=${1:?usage: sbatch --array=0-N slurm_array.sh CASES.jsonl OUT}
OUT=${2:?usage: sbatch --array=0-N slurm_array.sh CASES.jsonl OUT}
OPTIWORLD=${OPTIWORLD:-optiworld}
exec "$OPTIWORLD" dataset run "$CASES" --out "$OUT" --das --jobs "${SLURM_CPUS_PER_TASK:-1}"
