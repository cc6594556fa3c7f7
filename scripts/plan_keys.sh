#!/usr/bin/env bash
# Plans the planner issue's acceptance set of tumble states with `tumblegrasp plan-one` (the
# generator's global search; pass --first-usable for the quick mode), two at a time, and prints one
# line per key (entry status, iterations and wall time per phase of the stored start, failure):
# the Target at rest and 1 and 2 deg/s about x, y, z of T and about the skew axes (1,1,1) and
# (1,-2,0.5). This is the command behind the README's per-key table.
# For the global search a second table gives per key the starts run, usable starts, distinct
# minima, the winning start's kind and the stored cost relative to the first start's
# (docs/planner.md, "Global search").
# With --no-collision the bundled default scenario is copied to OUT_DIR/scenario/ without its collision
# section (models/default_scenario.yaml's last) and planned instead: the rows-free NLPs.
# Usage: scripts/plan_keys.sh [OUT_DIR (default out/keys)] [--no-collision] [extra plan-one options, e.g. --scenario F --first-usable]
# Environment: TG (default build/release/cli/tumblegrasp), JOBS (default 2), KEYS (a space-separated
# subset of the names below).
set -euo pipefail
cd "$(dirname "$0")/.."
OUT_DIR=${1:-out/keys}
shift || true
TG=${TG:-build/release/cli/tumblegrasp}
JOBS=${JOBS:-2}
[ -x "$TG" ] || { echo "plan_keys.sh: $TG not found; build it (scripts/demo.sh) or set TG" >&2; exit 2; }
mkdir -p "$OUT_DIR"

# name -> key in rad/s.
declare -A KEY
d=$(/usr/bin/python3 -c 'import math; print(math.radians(1.0))')
axes="x:1,0,0 y:0,1,0 z:0,0,1 s111:1,1,1 s1m21:1,-2,0.5"
KEY[rest]="0,0,0"
for rate in 1 2; do
  for a in $axes; do
    name=${a%%:*}; dir=${a#*:}
    KEY[${rate}deg_$name]=$(/usr/bin/python3 -c "
import math
v=[float(c) for c in '$dir'.split(',')]; n=math.sqrt(sum(c*c for c in v))
print(','.join(repr($rate*$d*c/n) for c in v))")
  done
done
names=${KEYS:-rest 1deg_x 1deg_y 1deg_z 1deg_s111 1deg_s1m21 2deg_x 2deg_y 2deg_z 2deg_s111 2deg_s1m21}

for name in $names; do
  [ -n "${KEY[$name]:-}" ] || { echo "plan_keys.sh: unknown key name '$name'" >&2; exit 2; }
done

run_one() {
  local name=$1 key=$2
  rm -f "$OUT_DIR/$name.db" "$OUT_DIR/$name.db-wal" "$OUT_DIR/$name.db-shm"
  # shellcheck disable=SC2086
  "$TG" plan-one --key "$key" --db "$OUT_DIR/$name.db" --json $EXTRA >"$OUT_DIR/$name.json" 2>"$OUT_DIR/$name.log" || true
}
export -f run_one
EXTRA=""
for arg in "$@"; do
  if [ "$arg" = --no-collision ]; then
    mkdir -p "$OUT_DIR/scenario"
    cp models/chaser.urdf models/target.urdf "$OUT_DIR/scenario/"
    grep -q '^collision:' models/default_scenario.yaml ||
      { echo "plan_keys.sh: models/default_scenario.yaml has no 'collision:' section to leave out" >&2; exit 2; }
    sed '/^collision:/,$d' models/default_scenario.yaml >"$OUT_DIR/scenario/rows_free_scenario.yaml"
    EXTRA="$EXTRA --scenario $OUT_DIR/scenario/rows_free_scenario.yaml"
  else
    EXTRA="$EXTRA $arg"
  fi
done
export TG OUT_DIR EXTRA
for name in $names; do echo "$name ${KEY[$name]}"; done | xargs -P "$JOBS" -L 1 bash -c 'run_one "$@"' _

/usr/bin/python3 - "$OUT_DIR" $names <<'EOF'
import json, sys
out, names = sys.argv[1], sys.argv[2:]
print(f"{'key':12} {'entry':13} {'approach':34} {'rigidization':34} failure")
for n in names:
    try:
        r = json.load(open(f"{out}/{n}.json"))
    except Exception as e:
        print(f"{n:12} no result ({out}/{n}.log)")
        continue
    def ph(p):
        s = r.get(p)
        if not s or not s.get("status"):
            return "not run"
        return f"{s['status']} {s['iterations']} it {s['wall_time_s']:.1f} s"
    print(f"{n:12} {r['status']:13} {ph('approach'):34} {ph('rigidization'):34} {r.get('failure','')}")
rows = []
for n in names:
    try:
        r = json.load(open(f"{out}/{n}.json"))
    except Exception:
        continue
    if len(r.get("starts", [])) > 1:
        rows.append((n, r))
if rows:
    print()
    print(f"{'key':12} {'starts':>6} {'usable':>6} {'minima':>6} {'winner':14} {'cost':>12} {'first start':>12} {'ratio':>8} {'wall s':>7}")
    for n, r in rows:
        ms, st = r["multistart"], r["starts"]
        first = st[0]["cost"] if st[0]["status"] in ("Optimal", "Acceptable") else None
        cost = r["cost"] if r["status"] in ("Optimal", "Acceptable") else None
        ratio = f"{cost / first:.4f}" if cost is not None and first else "-"
        best = ms["best_start"]
        winner = f"{ms['best_kind']} #{best + 1}" if best >= 0 else "-"
        fc = f"{first:.6g}" if first is not None else st[0]["status"]
        cs = f"{cost:.6g}" if cost is not None else r["status"]
        print(f"{n:12} {ms['starts']:6} {ms['usable_starts']:6} {ms['distinct_minima']:6} {winner:14} {cs:>12} {fc:>12} {ratio:>8} {r['wall_time_s']:7.0f}")
EOF
