#!/usr/bin/env bash
# A plan run as a Slurm job array, one shard per array task, then the merge.
#
#   host-sim plan robust --shift D2D3 --samples 4096 --out campaign.plan
#   N=64
#   jid=$(sbatch --parsable --array=1-$N --export=ALL,PLAN=campaign.plan,N=$N deploy/slurm-array.sh)
#   sbatch --dependency=afterok:$jid --wrap "host-sim merge campaign.plan.part-*-of-$N.jsonl --out runs.jsonl"
#
# Each task writes its part whole or not at all; a task that fails or is preempted leaves no
# part, and the merge names the missing cases. Re-running a task gives the same bytes.
#SBATCH --job-name=shift-campaign
#SBATCH --cpus-per-task=2
#SBATCH --time=01:00:00
#SBATCH --output=%x-%A_%a.log
set -euo pipefail
: "${PLAN:?set PLAN to the plan file}"
: "${N:?set N to the number of shards (the array's size)}"
K=${SLURM_ARRAY_TASK_ID:?run as an array task (sbatch --array=1-N)}
exec host-sim exec "$PLAN" --shard "$K/$N" --threads "${SLURM_CPUS_PER_TASK:-0}" --quiet \
  --out "$PLAN.part-$K-of-$N.jsonl"
