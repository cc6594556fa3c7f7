#!/usr/bin/env bash
# The README's "Hessian options of the rigidization" table: plans the acceptance set (the first
# usable start: scripts/plan_keys.sh --first-usable) once per choice of
# planner.rigidization.hessian and planner.rigidization.ipopt_options, each on a copy of the
# bundled default scenario that differs in those two lines only, and prints per option the
# rigidizations converged, their iterations and times (median, worst), the time per iteration and
# the entry cost against the first option's.
# Usage: scripts/rigidization_hessian_options.sh [OUT_DIR (default out/rigid-hessian)]
# Environment: TG (default build/release/cli/tumblegrasp), JOBS (default 1: timings without a
# neighbour on the other core), OPTIONS (a subset of the names below).
set -euo pipefail
cd "$(dirname "$0")/.."
OUT_DIR=${1:-out/rigid-hessian}
TG=${TG:-build/release/cli/tumblegrasp}
JOBS=${JOBS:-1}
[ -x "$TG" ] || { echo "rigidization_hessian_options.sh: $TG not found; build it (scripts/demo.sh) or set TG" >&2; exit 2; }
src=models/default_scenario.yaml
section='/^  rigidization:/,/^  [a-z_]*:/'  # planner.rigidization's lines (sed address range)
rigid_lines() { sed -n "${section}p" "$1"; }
if ! rigid_lines "$src" | grep -q '^    hessian: structured' ||
  ! rigid_lines "$src" | grep -q '^    ipopt_options: {mu_oracle: probing}'; then
  echo "rigidization_hessian_options.sh: $src has no 'hessian: structured' /" \
    "'ipopt_options: {mu_oracle: probing}' lines in planner.rigidization" >&2
  exit 2
fi

# name -> the two replacement lines (hessian, ipopt_options); the first is the reference.
declare -A HESSIAN OPTS
HESSIAN[difference]=difference;       OPTS[difference]='{}'
HESSIAN[structured]=structured;       OPTS[structured]='{}'
HESSIAN[structured-probing]=structured; OPTS[structured-probing]='{mu_oracle: probing}'
HESSIAN[difference-probing]=difference; OPTS[difference-probing]='{mu_oracle: probing}'
HESSIAN[gauss-newton]=gauss-newton;   OPTS[gauss-newton]='{}'
HESSIAN[limited-memory]=limited-memory; OPTS[limited-memory]='{}'
names=${OPTIONS:-difference structured structured-probing difference-probing gauss-newton limited-memory}

mkdir -p "$OUT_DIR/scenario"
cp models/chaser.urdf models/target.urdf "$OUT_DIR/scenario/"
for n in $names; do
  [ -n "${HESSIAN[$n]:-}" ] || { echo "rigidization_hessian_options.sh: unknown option name '$n'" >&2; exit 2; }
  # Within planner.rigidization only: the approach's planner.solver has a hessian line too.
  sed -e "${section} s/^    hessian: structured.*/    hessian: ${HESSIAN[$n]}/" \
      -e "${section} s/^    ipopt_options: {mu_oracle: probing}.*/    ipopt_options: ${OPTS[$n]}/" \
      "$src" >"$OUT_DIR/scenario/$n.yaml"
  rigid_lines "$OUT_DIR/scenario/$n.yaml" | grep -qx "    hessian: ${HESSIAN[$n]}" ||
    { echo "rigidization_hessian_options.sh: planner.rigidization.hessian not set in $n.yaml" >&2; exit 2; }
  echo "== $n: planner.rigidization.hessian ${HESSIAN[$n]}, ipopt_options ${OPTS[$n]}" >&2
  TG=$TG JOBS=$JOBS scripts/plan_keys.sh "$OUT_DIR/$n" --first-usable --scenario "$OUT_DIR/scenario/$n.yaml" \
    >"$OUT_DIR/$n.txt"
done

/usr/bin/python3 - "$OUT_DIR" $names <<'EOF'
import json, os, statistics, sys
out, names = sys.argv[1], sys.argv[2:]
keys = "rest 1deg_x 1deg_y 1deg_z 1deg_s111 1deg_s1m21 2deg_x 2deg_y 2deg_z 2deg_s111 2deg_s1m21".split()
def load(n):
    rs = {}
    for k in keys:
        p = f"{out}/{n}/{k}.json"
        if os.path.exists(p):
            rs[k] = json.load(open(p))
    return rs
ref = load(names[0])
print(f"{'option':20} {'converged':>9} {'it median':>9} {'it worst':>8} {'s median':>8} {'s worst':>8} {'ms/it':>6} {'entry s med':>11} {'cost vs ' + names[0] + ' (worst)':>26}")
for n in names:
    rs = load(n)
    it, s, e, rel = [], [], [], []
    ok = 0
    for k, r in rs.items():
        rg = r.get("rigidization") or {}
        if rg.get("status") in ("Solve_Succeeded", "Solved_To_Acceptable_Level"):
            ok += 1
        if rg.get("iterations") is not None:
            it.append(rg["iterations"]); s.append(rg["wall_time_s"])
        e.append(r["wall_time_s"])
        if k in ref and r["status"] == "Optimal" and ref[k]["status"] == "Optimal":
            rel.append((r["cost"] - ref[k]["cost"]) / ref[k]["cost"])
    per = statistics.median([a / b for a, b in zip(s, it) if b]) * 1e3 if it else float("nan")
    worst = max(rel, key=abs) if rel else float("nan")
    print(f"{n:20} {ok:>5} of {len(rs):<2} {statistics.median(it):>9.0f} {max(it):>8} {statistics.median(s):>8.2f} {max(s):>8.2f} {per:>6.1f} {statistics.median(e):>11.2f} {worst:>+26.2e}")
EOF
