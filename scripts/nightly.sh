#!/bin/bash
# Nightly regeneration of a look-up database with a regression gate (docs/cluster.md).
#
#   scripts/nightly.sh --scenario FILE --published DB --workdir DIR [--keep K] [--tolerance T]
#       [--jobs N] [--date STAMP] [--binary PATH]
#       [--slurm [--shards N] [--cpus-per-task C] [--partition P] [--time T] [--poll S]]
#
# 1. Regenerates the grid into DIR/<STAMP>.db (STAMP: --date, default the UTC date YYYY-MM-DD) with
#    `tumblegrasp generate` (locally with --jobs N workers, or with --slurm through
#    scripts/slurm/submit.sh into DIR/<STAMP>.slurm/, waiting for its merge job). Resumable: a rerun
#    continues the same dated database (or resubmits the missing shards). A dated database of
#    another scenario (generate exit 65) is moved aside to <STAMP>.db.superseded-<time>.
# 2. Compares it with the published database (`db diff --json`) and writes DIR/report.md and
#    DIR/report.json (also kept as DIR/reports/<STAMP>-<time>.{md,json}): nodes added, removed and
#    changed, status changes, cost changes beyond the tolerance, coverage, code_version and scenario
#    signature of both sides.
# 3. A regression is a node that was usable (Optimal/Acceptable) in the published database and is
#    unusable or absent in the new one, or a usable node whose cost rose by more than T relative
#    (--tolerance, default 1e-3: cost_new > cost_published * (1 + T)).
#    No regression and a difference: publishes (db export to a temporary file next to DB, a hard
#    link kept as DB.versions/<STAMP>-<time>.db, atomic mv onto DB; the newest K versions are kept,
#    --keep, default 7). No difference: publishes nothing. Regression: keeps the published database.
#    No published database yet: the first run publishes (if the new one has usable nodes).
# Exit: 0 published or unchanged, 1 regression (report path on stderr), 3 the new database is
# incomplete (rerun to resume), 130/143 interrupted (rerun to resume), 64 usage, other: a failed step.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd -P)
source "$here/slurm/lib.sh"

scenario="" published="" workdir="" keep=7 tolerance=1e-3 jobs="" stamp="" binary="" slurm=0 poll=10
submit_options=()
die() { echo "nightly: $*" >&2; exit 64; }
while (($#)); do
  case "$1" in
    --scenario) scenario=${2:?}; shift 2 ;;
    --published) published=${2:?}; shift 2 ;;
    --workdir) workdir=${2:?}; shift 2 ;;
    --keep) keep=${2:?}; shift 2 ;;
    --tolerance) tolerance=${2:?}; shift 2 ;;
    --jobs) jobs=${2:?}; shift 2 ;;
    --date) stamp=${2:?}; shift 2 ;;
    --binary) binary=${2:?}; shift 2 ;;
    --slurm) slurm=1; shift ;;
    --shards|--cpus-per-task|--merge-cpus|--partition|--time) submit_options+=("$1" "${2:?}"); shift 2 ;;
    --poll) poll=${2:?}; shift 2 ;;
    -h|--help) awk 'NR > 1 && /^#/ { sub(/^# ?/, ""); print; next } NR > 1 { exit }' "$0"; exit 0 ;;
    *) die "unknown option '$1' (see --help)" ;;
  esac
done
[[ -n "$scenario" && -n "$published" && -n "$workdir" ]] || die "--scenario, --published and --workdir are required"
[[ -f "$scenario" ]] || die "$scenario: no such file"
[[ "$keep" =~ ^[1-9][0-9]*$ ]] || die "--keep must be a positive integer"
python3 -c 'import sys; float(sys.argv[1]) >= 0 or sys.exit(1)' "$tolerance" 2>/dev/null || die "--tolerance must be a number >= 0"
[[ -z "$jobs" || "$jobs" =~ ^[1-9][0-9]*$ ]] || die "--jobs must be a positive integer"
stamp=${stamp:-$(date -u +%Y-%m-%d)}
[[ "$stamp" =~ ^[A-Za-z0-9._-]+$ ]] || die "--date may hold letters, digits, '.', '_' and '-' only"
bin=$(slurm_find_binary "$binary")
scenario=$(slurm_abspath "$scenario")
mkdir -p "$workdir" "$(dirname "$published")"
workdir=$(cd "$workdir" && pwd -P)
published=$(cd "$(dirname "$published")" && pwd -P)/$(basename "$published")

# One nightly run per work directory at a time.
exec 9>"$workdir/.nightly.lock"
flock -n 9 || { echo "nightly: another run holds $workdir/.nightly.lock" >&2; exit 75; }

now() { date -u +%Y%m%dT%H%M%SZ; }
new=$workdir/$stamp.db

# ---- 1. regenerate --------------------------------------------------------------------------------
if ((!slurm)); then
  gen=("$bin" generate --scenario "$scenario" --db "$new" --quiet --json)
  [[ -n "$jobs" ]] && gen+=(--jobs "$jobs")
  echo "nightly: generating $new" >&2
  set +e
  "${gen[@]}" >"$workdir/$stamp.generate.json"
  rc=$?
  if [[ $rc == 65 ]]; then
    aside="$new.superseded-$(now)"
    echo "nightly: $new belongs to another scenario or grid; moved aside to $aside, starting afresh" >&2
    for f in "$new" "$new-wal" "$new-shm"; do [[ -e "$f" ]] && mv "$f" "${f/$new/$aside}"; done
    "${gen[@]}" >"$workdir/$stamp.generate.json"
    rc=$?
  fi
  set -e
  case $rc in
    0) ;;
    130|143) echo "nightly: interrupted (exit $rc); rerun the same command to resume $new" >&2; exit "$rc" ;;
    *) echo "nightly: generate exited $rc" >&2; exit "$rc" ;;
  esac
else
  sdir=$workdir/$stamp.slurm
  if [[ ! -f "$sdir/submission.env" ]]; then
    "$here/slurm/submit.sh" --scenario "$scenario" --out "$sdir" --binary "$bin" "${submit_options[@]}" >&2
  elif [[ "$(cat "$sdir/merge.status" 2>/dev/null)" != ok ]]; then
    # A rerun: resubmit the shards with missing nodes unless the latest jobs are still active.
    set +e; "$here/slurm/resubmit.sh" "$sdir" >&2; rc=$?; set -e
    [[ $rc == 0 || $rc == 75 ]] || exit "$rc"
  fi
  merge_job=$(cat "$sdir/merge.job" 2>/dev/null || true)
  echo "nightly: waiting for merge job ${merge_job:-?} of $sdir" >&2
  while [[ ! -f "$sdir/merge.status" ]]; do
    st=$(scontrol show job "$merge_job" 2>/dev/null | grep -o 'JobState=[A-Z_]*' | head -n 1 || true)
    case "$st" in
      ""|JobState=COMPLETED|JobState=FAILED|JobState=CANCELLED|JobState=TIMEOUT|JobState=NODE_FAIL|JobState=OUT_OF_MEMORY)
        sleep 2; [[ -f "$sdir/merge.status" ]] || { echo "nightly: merge job $merge_job ended (${st:-gone}) without a status; rerun to resubmit" >&2; exit 3; } ;;
    esac
    sleep "$poll"
  done
  ms=$(cat "$sdir/merge.status")
  [[ "$ms" == ok ]] || { echo "nightly: the Slurm run is incomplete ($ms); rerun to resubmit the missing shards" >&2; exit 3; }
  new=$sdir/merged.db
fi

# ---- 2. compare ---------------------------------------------------------------------------------
tmpd=$(mktemp -d "$workdir/.nightly.XXXXXX")
trap 'rm -rf "$tmpd"' EXIT
set +e
"$bin" db coverage --json "$new" >"$tmpd/coverage_new.json"; rc=$?
set -e
[[ $rc == 0 || $rc == 2 ]] || { echo "nightly: db coverage of $new failed" >&2; exit 1; }
"$bin" db info --json "$new" >"$tmpd/info_new.json"
if [[ -f "$published" ]]; then
  "$bin" db info --json "$published" >"$tmpd/info_pub.json"
  set +e; "$bin" db coverage --json "$published" >"$tmpd/coverage_pub.json"; set -e
  set +e; "$bin" db diff --json "$published" "$new" >"$tmpd/diff.json"; rc=$?; set -e
  [[ $rc == 0 || $rc == 1 ]] || { echo "nightly: db diff failed (exit $rc)" >&2; exit 1; }
fi

run_stamp=$(now)
mkdir -p "$workdir/reports"
set +e
python3 - "$tmpd" "$published" "$new" "$tolerance" "$workdir/report" "$stamp" "$run_stamp" <<'PY'
import json, os, sys
tmpd, published, new, tol, out, stamp, run_stamp = sys.argv[1:8]
tol = float(tol)
USABLE = {"Optimal", "Acceptable"}

def load(name):
    p = os.path.join(tmpd, name)
    if not os.path.exists(p) or os.path.getsize(p) == 0:
        return None
    with open(p) as f:
        return json.load(f)

info_new, info_pub = load("info_new.json"), load("info_pub.json")
cov_new, cov_pub = load("coverage_new.json"), load("coverage_pub.json")
diff = load("diff.json")
first = info_pub is None

def side(info, cov, path):
    if info is None:
        return {"file": path, "exists": False}
    return {
        "file": path, "exists": True,
        "code_version": info.get("code_version"),
        "scenario_signature": info.get("scenario", {}).get("signature"),
        "scenario_source": info.get("scenario", {}).get("source"),
        "created_utc": info.get("created_utc"),
        "entries": info.get("entries"),
        "coverage": None if cov is None else {
            "complete": cov.get("complete"), "usable": cov.get("usable"), "in_range": cov.get("in_range"),
            "missing": cov.get("missing"), "failed": cov.get("failed"),
            "statuses": cov.get("statuses")},
    }

regressions, status_changes, cost_changes, changed, added, removed = [], [], [], [], [], []
if diff is not None:
    added = [{"grid_index": e["grid_index"], "status": e["status_b"], "cost": e["cost_b"]} for e in diff["added"]]
    for e in diff["removed"]:
        removed.append({"grid_index": e["grid_index"], "status": e["status_a"], "cost": e["cost_a"]})
        if e["status_a"] in USABLE:
            regressions.append({"grid_index": e["grid_index"], "kind": "removed",
                                "detail": "usable (%s) in the published database, absent in the new one" % e["status_a"]})
    for e in diff["changed"]:
        i, sa, sb, ca, cb = e["grid_index"], e["status_a"], e["status_b"], e["cost_a"], e["cost_b"]
        changed.append({"grid_index": i, "status_a": sa, "status_b": sb, "cost_a": ca, "cost_b": cb})
        if sa != sb:
            status_changes.append({"grid_index": i, "from": sa, "to": sb})
            if sa in USABLE and sb not in USABLE:
                regressions.append({"grid_index": i, "kind": "became_unusable", "detail": "%s -> %s" % (sa, sb)})
        if sa in USABLE and sb in USABLE and ca is not None and cb is not None:
            rel = (cb - ca) / abs(ca) if ca != 0 else (float("inf") if cb > ca else 0.0)
            if abs(rel) > tol:
                cost_changes.append({"grid_index": i, "cost_a": ca, "cost_b": cb, "relative": rel})
                if rel > tol:
                    regressions.append({"grid_index": i, "kind": "cost_rose",
                                        "detail": "cost %.6g -> %.6g (%+.3g%%, tolerance %.3g%%)" % (ca, cb, 100 * rel, 100 * tol)})

usable_new = (cov_new or {}).get("usable", 0)
if first:
    decision = "publish" if usable_new > 0 else "keep"
    reason = ("first publication" if usable_new > 0 else "no published database and no usable node in the new one")
elif regressions:
    decision, reason = "keep", "%d regression(s)" % len(regressions)
elif not (diff["added"] or diff["removed"] or diff["changed"]):
    decision, reason = "unchanged", "no entry differs from the published database"
else:
    decision, reason = "publish", "changes without regression"

report = {
    "date": stamp, "run_utc": run_stamp, "tolerance_relative": tol,
    "decision": decision, "reason": reason,
    "published": side(info_pub, cov_pub, published), "new": side(info_new, cov_new, new),
    "metadata_changes": [] if diff is None else diff.get("metadata_changes", []),
    "added": added, "removed": removed, "changed": changed,
    "status_changes": status_changes, "cost_changes_beyond_tolerance": cost_changes,
    "regressions": regressions,
    "counts": {"added": len(added), "removed": len(removed), "changed": len(changed),
               "status_changes": len(status_changes), "cost_changes_beyond_tolerance": len(cost_changes),
               "regressions": len(regressions)},
}
with open(out + ".json.tmp", "w") as f:
    json.dump(report, f, indent=2, sort_keys=True)
    f.write("\n")

def g(x):
    return "-" if x is None else ("%.6g" % x if isinstance(x, float) else str(x))

L = ["# Nightly regeneration %s (%s)" % (stamp, run_stamp), "",
     "**Decision: %s** (%s). Tolerance on cost rises: %g relative." % (decision, reason, tol), ""]
L += ["| | published | new |", "|---|---|---|"]
P, N = report["published"], report["new"]
for label, key in (("file", "file"), ("code_version", "code_version"), ("scenario signature", "scenario_signature"),
                   ("scenario source", "scenario_source"), ("created", "created_utc"), ("entries", "entries")):
    L.append("| %s | %s | %s |" % (label, g(P.get(key)) if P["exists"] else "(none)", g(N.get(key))))
for s, name in ((P, "published"), (N, "new")):
    pass
def cov_text(s):
    c = s.get("coverage") if s.get("exists") else None
    if not c:
        return "-"
    return "%s usable of %s in range, missing %s%s, failed %s%s" % (
        c["usable"], c["in_range"], c["missing"]["count"], (" (" + c["missing"]["ranges"] + ")") if c["missing"]["ranges"] else "",
        c["failed"]["count"], (" (" + c["failed"]["ranges"] + ")") if c["failed"]["ranges"] else "")
L.append("| coverage | %s | %s |" % (cov_text(P), cov_text(N)))
L.append("")
L.append("Nodes: %(added)d added, %(removed)d removed, %(changed)d changed; %(status_changes)d status changes, "
         "%(cost_changes_beyond_tolerance)d cost changes beyond the tolerance, **%(regressions)d regressions**." % report["counts"])
if report["metadata_changes"]:
    L += ["", "## Metadata changes", ""] + ["- %s" % json.dumps(m) if not isinstance(m, str) else "- " + m for m in report["metadata_changes"]]
if regressions:
    L += ["", "## Regressions", "", "| node | kind | detail |", "|---|---|---|"]
    L += ["| %d | %s | %s |" % (r["grid_index"], r["kind"], r["detail"]) for r in regressions]
if status_changes:
    L += ["", "## Status changes", "", "| node | published | new |", "|---|---|---|"]
    L += ["| %d | %s | %s |" % (s["grid_index"], s["from"], s["to"]) for s in status_changes]
if cost_changes:
    L += ["", "## Cost changes beyond the tolerance", "", "| node | published | new | relative |", "|---|---|---|---|"]
    L += ["| %d | %s | %s | %+.3g%% |" % (c["grid_index"], g(c["cost_a"]), g(c["cost_b"]), 100 * c["relative"]) for c in cost_changes]
if added:
    L += ["", "## Added", "", "| node | status | cost |", "|---|---|---|"] + ["| %d | %s | %s |" % (a["grid_index"], a["status"], g(a["cost"])) for a in added]
if removed:
    L += ["", "## Removed", "", "| node | status | cost |", "|---|---|---|"] + ["| %d | %s | %s |" % (a["grid_index"], a["status"], g(a["cost"])) for a in removed]
if changed:
    L += ["", "## Changed", "", "| node | status | cost published | cost new |", "|---|---|---|---|"]
    L += ["| %d | %s | %s | %s |" % (c["grid_index"], c["status_a"] if c["status_a"] == c["status_b"] else "%s -> %s" % (c["status_a"], c["status_b"]), g(c["cost_a"]), g(c["cost_b"])) for c in changed]
with open(out + ".md.tmp", "w") as f:
    f.write("\n".join(L) + "\n")
sys.exit({"publish": 10, "unchanged": 11, "keep": 12}[decision])
PY
decision=$?
set -e
[[ $decision -ge 10 && $decision -le 12 ]] || { echo "nightly: the report failed (exit $decision)" >&2; exit 1; }
mv -f "$workdir/report.json.tmp" "$workdir/report.json"
mv -f "$workdir/report.md.tmp" "$workdir/report.md"
cp "$workdir/report.json" "$workdir/reports/$stamp-$run_stamp.json"
cp "$workdir/report.md" "$workdir/reports/$stamp-$run_stamp.md"

# ---- 3. publish or keep -------------------------------------------------------------------------
case $decision in
  11) echo "nightly: no change against $published; nothing published. Report: $workdir/report.md"; exit 0 ;;
  12)
    if [[ -f "$published" ]]; then
      echo "nightly: REGRESSION: kept $published. Report: $workdir/report.md" >&2
    else
      echo "nightly: nothing usable to publish; $published not created. Report: $workdir/report.md" >&2
    fi
    exit 1 ;;
esac
tmp_pub="$(dirname "$published")/.$(basename "$published").tmp-$$"
rm -f "$tmp_pub"
"$bin" db export "$new" -o "$tmp_pub" >/dev/null
"$bin" db validate "$tmp_pub" >/dev/null || { rm -f "$tmp_pub"; echo "nightly: the export does not validate; nothing published" >&2; exit 1; }
versions="$published.versions"
mkdir -p "$versions"
ln "$tmp_pub" "$versions/$stamp-$run_stamp.db" 2>/dev/null || cp "$tmp_pub" "$versions/$stamp-$run_stamp.db"
mv -f "$tmp_pub" "$published"
# Keep the newest K versions (names sort by date and time).
mapfile -t all < <(ls -1 "$versions" | grep -E '\.db$' | sort)
while ((${#all[@]} > keep)); do rm -f "$versions/${all[0]}"; all=("${all[@]:1}"); done
echo "nightly: published $published (from $new; kept ${#all[@]} versions in $versions). Report: $workdir/report.md"
