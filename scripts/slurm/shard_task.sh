#!/bin/bash
# One task of the shard array (submitted by submit.sh / resubmit.sh; not run by hand):
#   shard_task.sh BINARY SCENARIO DIR N [generate options...]
# plans shard $SLURM_ARRAY_TASK_ID of N into DIR/shard-$SLURM_ARRAY_TASK_ID.db with
# $SLURM_CPUS_PER_TASK workers. Requeue-safe: generate resumes its shard file (nodes already stored
# are skipped), so a requeued or preempted task continues where the previous attempt stopped.
set -uo pipefail
bin=$1 scenario=$2 dir=$3 n=$4
shift 4
id=${SLURM_ARRAY_TASK_ID:?shard_task.sh runs as a Slurm array task}
jobs=${SLURM_CPUS_PER_TASK:-1}
echo "shard $id/$n on $(hostname) (job ${SLURM_ARRAY_JOB_ID:-?}_$id, restart ${SLURM_RESTART_COUNT:-0}, $jobs workers), $(date -u +%FT%TZ)"
exec "$bin" generate --scenario "$scenario" --shard "$id/$n" --jobs "$jobs" --db "$dir/shard-$id.db" "$@"
