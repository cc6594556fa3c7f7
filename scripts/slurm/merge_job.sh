#!/bin/bash
# The merge job (submitted by submit.sh / resubmit.sh with --dependency=afterany on the shard array):
#   merge_job.sh BINARY SCENARIO DIR N
# 1. merges the shard files DIR/shard-0.db ... shard-(N-1).db that exist into a fresh DIR/merged.db,
# 2. writes the coverage report DIR/coverage.json (tumblegrasp db coverage --json),
# 3. if in-range nodes are missing: writes "missing RANGES" to DIR/merge.status, prints the ranges
#    and exits 2 (scripts/slurm/resubmit.sh DIR resubmits the shards that hold them),
# 4. otherwise runs generate on the merged database (plans nothing, runs the neighbour sweep, the
#    same sweep an unsharded run makes), validates it, writes "ok" to DIR/merge.status, exits 0.
# Any other failure writes "error WHAT" to DIR/merge.status and exits 1.
set -uo pipefail
bin=$1 scenario=$2 dir=$3 n=$4
jobs=${SLURM_CPUS_PER_TASK:-1}
status() { echo "$*" >"$dir/merge.status.tmp" && mv -f "$dir/merge.status.tmp" "$dir/merge.status"; }
fail() { echo "merge: $*" >&2; status "error $*"; exit 1; }
echo "merge of $n shards in $dir on $(hostname) (job ${SLURM_JOB_ID:-?}), $(date -u +%FT%TZ)"

shards=()
for ((i = 0; i < n; i++)); do
  [[ -f "$dir/shard-$i.db" ]] && shards+=("$dir/shard-$i.db")
done
if ((${#shards[@]} == 0)); then
  echo "merge: no shard database in $dir; missing: every node" >&2
  status "missing all"
  exit 2
fi

# A fresh file each time: the merge is then a function of the shard files only. (Into its final
# name: a renamed SQLite file would leave its -wal and -shm companions behind.)
rm -f "$dir/merged.db" "$dir/merged.db-wal" "$dir/merged.db-shm"
"$bin" db merge -o "$dir/merged.db" "${shards[@]}" || fail "db merge failed"

"$bin" db coverage --json "$dir/merged.db" >"$dir/coverage.json.tmp"
rc=$?
[[ $rc == 0 || $rc == 2 ]] || fail "db coverage failed (exit $rc)"
mv -f "$dir/coverage.json.tmp" "$dir/coverage.json"
"$bin" db coverage "$dir/merged.db"
if [[ $rc == 2 ]]; then
  missing=$("$bin" db info --list missing "$dir/merged.db") || fail "db info --list missing failed"
  echo "merge: in-range nodes missing: $missing (run scripts/slurm/resubmit.sh $dir)" >&2
  status "missing $missing"
  exit 2
fi

"$bin" generate --scenario "$scenario" --db "$dir/merged.db" --jobs "$jobs" --quiet --json >"$dir/sweep.json"
rc=$?
[[ $rc == 0 ]] || fail "generate (sweep) on merged.db exited $rc"
"$bin" db validate "$dir/merged.db" || fail "db validate failed"
"$bin" db coverage --json "$dir/merged.db" >"$dir/coverage.json.tmp" && mv -f "$dir/coverage.json.tmp" "$dir/coverage.json"
status "ok"
echo "merge: $dir/merged.db complete and valid, $(date -u +%FT%TZ)"
