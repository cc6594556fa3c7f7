#!/bin/sh
# Grid-spacing study (issue 14): success rate of the closed loop against the distance of the true
# tumble state from the nearest planned node, so a user can choose the grid's resolution.
# Runs `tumblegrasp simulate --random N` with growing key spreads around the database's nodes
# (--errors key_spread_deg_s; plant model errors +-10%, camera noise and 2% outliers) and bins the
# runs of all spreads by their key distance (monte_carlo.json).
# Usage: scripts/grid_spacing_study.sh DB OUTDIR [N per spread] [spreads in deg/s...]
# TG=path/to/tumblegrasp overrides the binary (default build/test/cli/tumblegrasp).
set -eu
db=$1
out=$2
n=${3:-10}
shift 3 2>/dev/null || shift $#
spreads=${*:-0.25 0.5 1 2}
tg=${TG:-build/test/cli/tumblegrasp}
mkdir -p "$out"
for s in $spreads; do
  echo "{\"key_spread_deg_s\": $s}" > "$out/errors_$s.json"
  "$tg" simulate --db "$db" --random "$n" --seed 1 --errors "$out/errors_$s.json" --out "$out/spread_$s" 2>/dev/null || true
done
/usr/bin/python3 - "$out" $spreads <<'PY'
import json, math, sys
out, spreads = sys.argv[1], sys.argv[2:]
runs = []
for s in spreads:
    runs += json.load(open(f"{out}/spread_{s}/monte_carlo.json"))["details"]
edges = [0.0, 0.25, 0.5, 1.0, 1.5, 2.0, 3.0, 1e9]
print("key distance to the nearest node (deg/s) | runs | success | failures")
def true_distance(r):  # the true key against the node the run used (deg/s)
    node = r["key_selected_rad_s"] or [0.0, 0.0, 0.0]
    return math.degrees(math.dist(r["key_rad_s"], node))
for lo, hi in zip(edges, edges[1:]):
    sel = [r for r in runs if lo <= true_distance(r) < hi]
    if not sel:
        continue
    ok = sum(r["success"] for r in sel)
    reasons = {}
    for r in sel:
        if not r["success"]:
            reasons[r["failure"]] = reasons.get(r["failure"], 0) + 1
    label = f"{lo:g}-{hi:g}" if hi < 1e8 else f">= {lo:g}"
    print(f"{label} | {len(sel)} | {ok}/{len(sel)} | {reasons or ''}")
PY
