# Shared helpers of scripts/slurm/*.sh (sourced, not run).

slurm_die() { echo "${0##*/}: $*" >&2; exit 64; }

# Absolute path of an existing file.
slurm_abspath() { (cd "$(dirname "$1")" && printf '%s/%s\n' "$(pwd -P)" "$(basename "$1")"); }

# The tumblegrasp binary: --binary, else $TUMBLEGRASP, else tumblegrasp on PATH, else the
# repository's build/release or build/test tree.
slurm_find_binary() {
  local given=$1 here
  here=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd -P)
  local c
  for c in "$given" "${TUMBLEGRASP:-}" "$(command -v tumblegrasp 2>/dev/null || true)" \
           "$here/build/release/cli/tumblegrasp" "$here/build/test/cli/tumblegrasp"; do
    if [[ -n "$c" && -x "$c" ]]; then slurm_abspath "$c"; return 0; fi
  done
  slurm_die "no tumblegrasp binary (give --binary PATH or set TUMBLEGRASP)"
}

# "0,2-3" -> "0 2 3"
slurm_expand_ranges() {
  local part out=()
  local IFS=,
  for part in $1; do
    [[ -z "$part" ]] && continue
    if [[ "$part" == *-* ]]; then
      local a=${part%-*} b=${part#*-} k
      for ((k = a; k <= b; k++)); do out+=("$k"); done
    else
      out+=("$part")
    fi
  done
  echo "${out[*]}"
}

# "0 2 3 4 7" (ascending) -> "0,2-4,7", the form sbatch --array accepts.
slurm_compress_ranges() {
  local out="" start="" prev="" v
  for v in $1; do
    if [[ -z "$start" ]]; then start=$v; prev=$v; continue; fi
    if ((v == prev + 1)); then prev=$v; continue; fi
    out+="${out:+,}$start"; ((prev > start)) && out+="-$prev"
    start=$v; prev=$v
  done
  if [[ -n "$start" ]]; then out+="${out:+,}$start"; ((prev > start)) && out+="-$prev"; fi
  echo "$out"
}

# Submits the array of shard tasks ARRAY_SPEC and the merge job that depends on it; appends a line
# to DIR/jobs.tsv and writes DIR/merge.job. Uses the variables of DIR/submission.env
# (tg_binary, tg_scenario, tg_shards, tg_cpus, tg_merge_cpus, tg_partition, tg_time, tg_sbatch_options,
# tg_generate_options) and dry_run. Prints "ARRAY_JOB_ID MERGE_JOB_ID".
slurm_submit_jobs() {
  local dir=$1 array_spec=$2 kind=$3
  local here
  here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd -P)
  local common=(--parsable --requeue)
  [[ -n "$tg_partition" ]] && common+=(--partition="$tg_partition")
  [[ -n "$tg_time" ]] && common+=(--time="$tg_time")
  local extra=()
  [[ -n "$tg_sbatch_options" ]] && read -r -a extra <<<"$tg_sbatch_options"
  local gen=()
  [[ -n "$tg_generate_options" ]] && read -r -a gen <<<"$tg_generate_options"
  local array_cmd=(sbatch "${common[@]}" "${extra[@]}" --job-name=tg-shard --array="$array_spec"
                   --cpus-per-task="$tg_cpus" --output="$dir/logs/shard-%a.%A.out"
                   "$here/shard_task.sh" "$tg_binary" "$tg_scenario" "$dir" "$tg_shards" "${gen[@]}")
  local merge_cmd_head=(sbatch "${common[@]}" "${extra[@]}" --job-name=tg-merge
                        --cpus-per-task="$tg_merge_cpus" --output="$dir/logs/merge.%j.out")
  local merge_cmd_tail=("$here/merge_job.sh" "$tg_binary" "$tg_scenario" "$dir" "$tg_shards")
  if ((dry_run)); then
    printf '%q ' "${array_cmd[@]}"; echo
    printf '%q ' "${merge_cmd_head[@]}" "--dependency=afterany:<ARRAY_JOB_ID>" "${merge_cmd_tail[@]}"; echo
    return 0
  fi
  mkdir -p "$dir/logs"
  rm -f "$dir/merge.status"   # the new merge job writes it
  local out array_id merge_id
  out=$("${array_cmd[@]}") || slurm_die "sbatch of the shard array failed"
  array_id=${out%%;*}
  out=$("${merge_cmd_head[@]}" --dependency=afterany:"$array_id" "${merge_cmd_tail[@]}") ||
    slurm_die "sbatch of the merge job failed (shard array $array_id is queued)"
  merge_id=${out%%;*}
  printf '%s\t%s\t%s\t%s\t%s\n' "$(date -u +%Y-%m-%dT%H:%M:%SZ)" "$kind" "$array_id" "$array_spec" "$merge_id" >>"$dir/jobs.tsv"
  echo "$merge_id" >"$dir/merge.job.tmp" && mv -f "$dir/merge.job.tmp" "$dir/merge.job"
  echo "$array_id $merge_id"
}
