#!/bin/sh
# Grid-spacing study (issue 14): success rate of the closed loop against the distance of the true
# tumble state from the nearest planned node, so a user can choose the grid's resolution.
# Runs `tumblegrasp simulate --random N` with growing key spreads around the database's nodes
# (--errors key_spread_deg_s; plant model errors +-10%, camera noise and 2% outliers) and bins the
# runs of all spreads by their key distance (monte_carlo.json). On a one-node database the spread
# sets the distance in every axis; on a grid the keys fill the grid's box and the spread only
# widens its single-node axes, so the bins come from the grid itself (use more seeds there).
# Usage: scripts/grid_spacing_study.sh DB OUTDIR [N per spread and seed] [spreads in deg/s...]
# TG=path/to/tumblegrasp overrides the binary (default build/test/cli/tumblegrasp); SEEDS="1 2 ..."
# the Monte Carlo seeds (default 1).
set -eu
db=$1
out=$2
n=${3:-10}
shift 3 2>/dev/null || shift $#
spreads=${*:-0.25 0.5 1 2}
tg=${TG:-build/test/cli/tumblegrasp}
seeds=${SEEDS:-1}
mkdir -p "$out"
dirs=""
for s in $spreads; do
  echo "{\"key_spread_deg_s\": $s}" > "$out/errors_$s.json"
  for seed in $seeds; do
    d="$out/spread_${s}_seed_$seed"
    "$tg" simulate --db "$db" --random "$n" --seed "$seed" --errors "$out/errors_$s.json" --out "$d" 2>/dev/null || true
    dirs="$dirs $d"
  done
done
/usr/bin/python3 - $dirs <<'PY'
import json, math, sys
runs = []
for d in sys.argv[1:]:
    runs += json.load(open(f"{d}/monte_carlo.json"))["details"]
edges = [0.0, 0.25, 0.5, 1.0, 1.5, 2.0, 3.0, 1e9]
print("key distance to the nearest node (deg/s) | runs | success | failures")
def true_distance(r):  # the true key against the node the run used (deg/s)
    return math.degrees(math.dist(r["key_rad_s"], r["key_selected_rad_s"]))
def reasons_of(sel):
    reasons = {}
    for r in sel:
        if not r["success"]:
            reasons[r["failure"]] = reasons.get(r["failure"], 0) + 1
    return reasons or ""
used = [r for r in runs if r["key_selected_rad_s"]]
for lo, hi in zip(edges, edges[1:]):
    sel = [r for r in used if lo <= true_distance(r) < hi]
    if not sel:
        continue
    ok = sum(r["success"] for r in sel)
    label = f"{lo:g}-{hi:g}" if hi < 1e8 else f">= {lo:g}"
    print(f"{label} | {len(sel)} | {ok}/{len(sel)} | {reasons_of(sel)}")
none = [r for r in runs if not r["key_selected_rad_s"]]
if none:  # the lookup refused the estimate: no node was used
    print(f"no node selected | {len(none)} | {sum(r['success'] for r in none)}/{len(none)} | {reasons_of(none)}")
PY
