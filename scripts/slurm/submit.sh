#!/bin/bash
# Submits a scenario's grid to Slurm: one job array of N shard tasks and a merge job that depends on
# it (--dependency=afterany). docs/cluster.md describes sizing, resume, resubmit and merge.
#
#   scripts/slurm/submit.sh --scenario FILE --out DIR [--shards N] [--cpus-per-task C]
#       [--merge-cpus M] [--partition P] [--time T] [--binary PATH] [--sbatch-option OPT]...
#       [--generate-option OPT]... [--dry-run]
#
# Task i runs `tumblegrasp generate --shard i/N --jobs $SLURM_CPUS_PER_TASK --db DIR/shard-i.db`
# (scripts/slurm/shard_task.sh; requeue-safe, generate resumes). The merge job
# (scripts/slurm/merge_job.sh) merges the shards into DIR/merged.db, writes DIR/coverage.json and
# DIR/merge.status ("ok", "missing RANGES" or "error ..."), exits 2 with the missing ranges when
# nodes are missing, and otherwise sweeps and validates DIR/merged.db. The submission is recorded in
# DIR/submission.env (settings), DIR/jobs.tsv (one line per submission: time, kind, array job id,
# array indices, merge job id) and DIR/merge.job (the latest merge job id);
# scripts/slurm/resubmit.sh DIR resubmits only the shards with missing nodes.
# --dry-run prints the sbatch commands and changes nothing. Prints "ARRAY_JOB_ID MERGE_JOB_ID".
# Exit: 0 submitted, 64 usage, other: sbatch failed.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd -P)
source "$here/lib.sh"

scenario="" out="" shards=2 cpus=1 merge_cpus="" partition="" time_limit="" binary="" dry_run=0
sbatch_options=() generate_options=()
usage() { awk 'NR > 1 && /^#/ { sub(/^# ?/, ""); print; next } NR > 1 { exit }' "$0"; }
while (($#)); do
  case "$1" in
    --scenario) scenario=${2:?}; shift 2 ;;
    --out) out=${2:?}; shift 2 ;;
    --shards) shards=${2:?}; shift 2 ;;
    --cpus-per-task) cpus=${2:?}; shift 2 ;;
    --merge-cpus) merge_cpus=${2:?}; shift 2 ;;
    --partition) partition=${2:?}; shift 2 ;;
    --time) time_limit=${2:?}; shift 2 ;;
    --binary) binary=${2:?}; shift 2 ;;
    --sbatch-option) sbatch_options+=("${2:?}"); shift 2 ;;
    --generate-option) generate_options+=("${2:?}"); shift 2 ;;
    --dry-run) dry_run=1; shift ;;
    -h|--help) usage; exit 0 ;;
    *) usage >&2; slurm_die "unknown option '$1'" ;;
  esac
done
[[ -n "$scenario" && -n "$out" ]] || { usage >&2; slurm_die "--scenario and --out are required"; }
[[ -f "$scenario" ]] || slurm_die "$scenario: no such file"
[[ "$shards" =~ ^[1-9][0-9]*$ ]] || slurm_die "--shards must be a positive integer, not '$shards'"
[[ "$cpus" =~ ^[1-9][0-9]*$ ]] || slurm_die "--cpus-per-task must be a positive integer, not '$cpus'"
merge_cpus=${merge_cpus:-$cpus}
[[ "$merge_cpus" =~ ^[1-9][0-9]*$ ]] || slurm_die "--merge-cpus must be a positive integer, not '$merge_cpus'"
for o in "${sbatch_options[@]}" "${generate_options[@]}"; do
  [[ "$o" != *[[:space:]]* ]] || slurm_die "options may not contain spaces: '$o'"
done

tg_binary=$(slurm_find_binary "$binary")
tg_scenario=$(slurm_abspath "$scenario")
tg_shards=$shards tg_cpus=$cpus tg_merge_cpus=$merge_cpus tg_partition=$partition tg_time=$time_limit
tg_sbatch_options="${sbatch_options[*]}" tg_generate_options="${generate_options[*]}"

if ((!dry_run)); then
  mkdir -p "$out"
  out=$(cd "$out" && pwd -P)
  if [[ -f "$out/submission.env" ]]; then
    prev_shards=$(source "$out/submission.env" && echo "$tg_shards")
    prev_scenario=$(source "$out/submission.env" && echo "$tg_scenario")
    [[ "$prev_shards" == "$shards" && "$prev_scenario" == "$tg_scenario" ]] ||
      slurm_die "$out holds a submission of $prev_scenario in $prev_shards shards; use another --out or resubmit.sh"
  fi
  {
    echo "# written by scripts/slurm/submit.sh on $(date -u +%FT%TZ); read by resubmit.sh"
    for v in tg_binary tg_scenario tg_shards tg_cpus tg_merge_cpus tg_partition tg_time tg_sbatch_options tg_generate_options; do
      printf '%s=%q\n' "$v" "${!v}"
    done
  } >"$out/submission.env.tmp"
  mv -f "$out/submission.env.tmp" "$out/submission.env"
else
  [[ "$out" == /* ]] || out="$(pwd -P)/$out"
fi

slurm_submit_jobs "$out" "0-$((shards - 1))" submit
