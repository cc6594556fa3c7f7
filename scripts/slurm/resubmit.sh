#!/bin/bash
# Resubmits the shards of a submit.sh run that have missing nodes, and a new merge job.
#
#   scripts/slurm/resubmit.sh DIR [--dry-run] [--force]
#
# Shard s of N holds the in-range grid indices i with i mod N == s. A shard is resubmitted when its
# file DIR/shard-s.db does not exist or lists a node of its own in `tumblegrasp db info --list
# missing`; the shards go to `sbatch --array` as ranges (e.g. 1,3-5). The tasks resume their shard
# files. Prints "ARRAY_JOB_ID MERGE_JOB_ID", or "nothing to resubmit" (exit 0) when no shard misses
# a node. Refuses (exit 75) while a job of DIR's latest submission is still pending or running,
# unless --force. Exit: 0, 64 usage, 66 DIR has no submission.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd -P)
source "$here/lib.sh"

dir="" dry_run=0 force=0
while (($#)); do
  case "$1" in
    --dry-run) dry_run=1; shift ;;
    --force) force=1; shift ;;
    -h|--help) awk 'NR > 1 && /^#/ { sub(/^# ?/, ""); print; next } NR > 1 { exit }' "$0"; exit 0 ;;
    -*) slurm_die "unknown option '$1'" ;;
    *) [[ -z "$dir" ]] || slurm_die "one DIR only"; dir=$1; shift ;;
  esac
done
[[ -n "$dir" ]] || slurm_die "usage: resubmit.sh DIR [--dry-run] [--force]"
[[ -f "$dir/submission.env" ]] || { echo "resubmit: $dir/submission.env: no submission (run submit.sh first)" >&2; exit 66; }
dir=$(cd "$dir" && pwd -P)
source "$dir/submission.env"
[[ -x "$tg_binary" ]] || slurm_die "$tg_binary (from $dir/submission.env) is not executable"

if ((!force)) && [[ -f "$dir/jobs.tsv" ]]; then
  last=$(tail -n 1 "$dir/jobs.tsv")
  IFS=$'\t' read -r _ _ array_id _ merge_id <<<"$last"
  active=""
  for j in "$array_id" "$merge_id"; do  # one query each: squeue fails on a purged id
    active+=$(squeue -h -o '%i %T' -j "$j" 2>/dev/null | grep -E 'PENDING|RUNNING|CONFIGURING|COMPLETING|REQUEUED|SUSPENDED|RESIZING' || true)
  done
  if [[ -n "$active" ]]; then
    echo "resubmit: jobs of the latest submission are still active (use --force to resubmit anyway):" >&2
    echo "$active" >&2
    exit 75
  fi
fi

todo=()
for ((s = 0; s < tg_shards; s++)); do
  f="$dir/shard-$s.db"
  if [[ ! -f "$f" ]]; then todo+=("$s"); continue; fi
  if ! ranges=$("$tg_binary" db info --list missing "$f"); then
    echo "resubmit: cannot read $f; resubmitting shard $s (generate will report the problem)" >&2
    todo+=("$s"); continue
  fi
  for i in $(slurm_expand_ranges "$ranges"); do
    if ((i % tg_shards == s)); then todo+=("$s"); break; fi
  done
done
if ((${#todo[@]} == 0)); then
  echo "nothing to resubmit: every shard of $dir has all its nodes"
  exit 0
fi
spec=$(slurm_compress_ranges "${todo[*]}")
echo "resubmit: shards $spec of $tg_shards have missing nodes" >&2
slurm_submit_jobs "$dir" "$spec" resubmit
