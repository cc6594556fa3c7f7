#!/bin/bash
# Test of scripts/nightly.sh on the tiny grid (tests/cli/data/tiny_grid.yaml), run locally:
#   tests/slurm/test_nightly.sh path/to/tumblegrasp SOURCE_DIR
#  1. no published database: the run publishes it (report decision "publish", one version kept);
#  2. unchanged scenario, a fresh dated regeneration: the report says no change, the published file
#     is untouched and no version is added;
#  3. a scenario with a tighter limit (REGRESSION_EDIT below) that makes nodes infeasible: the
#     report lists the regression, the published database is kept, the exit is non-zero;
#  plus a rerun of run 3's date, which resumes its complete dated database (plans nothing).
set -uo pipefail

bin=${1:?usage: $0 path/to/tumblegrasp SOURCE_DIR}
src=${2:?usage: $0 path/to/tumblegrasp SOURCE_DIR}
bin=$(cd "$(dirname "$bin")" && pwd -P)/$(basename "$bin")
src=$(cd "$src" && pwd -P)
nightly=$src/scripts/nightly.sh
t0=$SECONDS
log() { echo "[nightly_test $((SECONDS - t0))s] $*"; }
fail() { log "FAIL: $*" >&2; exit 1; }
tmp=$(mktemp -d /tmp/tg-nightly-test.XXXXXX)
trap 'rm -rf "$tmp"' EXIT
# A private copy of the binary: the jobs and runs then never see a relink of the build tree midway.
for _ in $(seq 1 30); do
  [[ -x "$bin" ]] && cp "$bin" "$tmp/tumblegrasp" 2>/dev/null && "$tmp/tumblegrasp" --help >/dev/null 2>&1 && break
  rm -f "$tmp/tumblegrasp"; sleep 2
done
[[ -x "$tmp/tumblegrasp" ]] || fail "cannot copy $bin"
bin=$tmp/tumblegrasp

# The scenario, copied with absolute model paths so that it can be edited.
sed -e "s#\.\./\.\./\.\./models/#$src/models/#" "$src/tests/cli/data/tiny_grid.yaml" >"$tmp/scenario.yaml"
grep -q "urdf: $src/models/chaser.urdf" "$tmp/scenario.yaml" || fail "could not rewrite the model paths"

pub=$tmp/pub/tiny.db
work=$tmp/work
jq_() { python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); print(eval(sys.argv[2], {"d": d}))' "$@"; }
run() {  # DATE: nightly.sh on the current scenario; sets rc
  "$nightly" --scenario "$tmp/scenario.yaml" --published "$pub" --workdir "$work" --keep 3 \
    --tolerance 1e-3 --jobs 2 --date "$1" --binary "$bin" >"$tmp/out.txt" 2>&1
  rc=$?
  cat "$tmp/out.txt"
}

# ---- 1. first publication ----
log "run 1: first publication"
run day1
[[ $rc == 0 ]] || fail "run 1 exited $rc"
[[ -f "$pub" ]] || fail "run 1 did not publish $pub"
"$bin" db validate "$pub" >/dev/null || fail "published database does not validate"
"$bin" db coverage "$pub" >/dev/null || fail "published database is incomplete"
[[ "$(jq_ "$work/report.json" 'd["decision"]')" == publish ]] || fail "run 1 decision: $(jq_ "$work/report.json" 'd["decision"]')"
[[ -f "$work/report.md" ]] || fail "no report.md"
[[ $(ls "$pub.versions" | wc -l) == 1 ]] || fail "run 1 kept $(ls "$pub.versions" | wc -l) versions"
"$bin" db diff "$pub" "$work/day1.db" >/dev/null || fail "published database differs from the regenerated one"
ino1=$(stat -c %i "$pub")

# ---- 2. unchanged scenario, fresh regeneration: no change ----
log "run 2: unchanged scenario (fresh regeneration into day2.db)"
run day2
[[ $rc == 0 ]] || fail "run 2 exited $rc"
[[ "$(jq_ "$work/report.json" 'd["decision"]')" == unchanged ]] || fail "run 2 decision: $(jq_ "$work/report.json" 'd["decision"]')"
[[ "$(jq_ "$work/report.json" 'd["counts"]["changed"] + d["counts"]["added"] + d["counts"]["removed"]')" == 0 ]] || fail "run 2 reports changes"
grep -q "no change" "$tmp/out.txt" || fail "run 2 does not say 'no change'"
[[ "$(stat -c %i "$pub")" == "$ino1" ]] || fail "run 2 replaced the published database"
[[ $(ls "$pub.versions" | wc -l) == 1 ]] || fail "run 2 added a version"
grep -q "code_version" "$work/report.md" && grep -q "scenario signature" "$work/report.md" || fail "report.md lacks the versions"

# ---- 3. a tighter limit: regression ----
REGRESSION_EDIT='s/velocity_fraction: 0\.9 /velocity_fraction: 0.08 /'
sed -i -e "$REGRESSION_EDIT" "$tmp/scenario.yaml"
grep -q 'velocity_fraction: 0.08 ' "$tmp/scenario.yaml" || fail "the regression edit did not apply"
log "run 3: planner.limits.velocity_fraction 0.9 -> 0.08"
run day3
[[ $rc != 0 ]] || fail "run 3 (regression) exited 0"
grep -q "REGRESSION" "$tmp/out.txt" && grep -q "$work/report.md" "$tmp/out.txt" || fail "run 3 does not print the regression and the report path"
[[ "$(jq_ "$work/report.json" 'd["decision"]')" == keep ]] || fail "run 3 decision: $(jq_ "$work/report.json" 'd["decision"]')"
n_unusable=$(jq_ "$work/report.json" 'len([r for r in d["regressions"] if r["kind"] == "became_unusable"])')
((n_unusable >= 1)) || fail "run 3 reports no node that became unusable: $(jq_ "$work/report.json" 'd["regressions"]')"
[[ "$(jq_ "$work/report.json" 'd["published"]["scenario_signature"] != d["new"]["scenario_signature"]')" == True ]] || fail "run 3: the scenario signatures do not differ"
[[ "$(stat -c %i "$pub")" == "$ino1" ]] || fail "run 3 replaced the published database"
"$bin" db diff "$pub" "$work/day1.db" >/dev/null || fail "run 3 changed the published content"
grep -q "## Regressions" "$work/report.md" || fail "report.md has no Regressions section"
log "run 3: $n_unusable node(s) became unusable; published database kept"

# ---- rerun of day 3: resumes the complete dated database, plans nothing, same verdict ----
run day3
[[ $rc == 1 ]] || fail "the rerun of run 3 exited $rc"
[[ "$(jq_ "$work/day3.generate.json" 'd["planned"]')" == 0 ]] || fail "the rerun of run 3 planned nodes again"
log "PASS in $((SECONDS - t0)) s"
