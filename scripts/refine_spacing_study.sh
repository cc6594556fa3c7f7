#!/usr/bin/env bash
# Grid spacing with and without online refinement: how coarse a grid refinement allows.
# For each spacing s (deg/s), a copy of models/fine_grid.yaml (4 starts, 8 deg joint margins, no
# collision section) whose grid is 3-D with nodes s apart over the 2 deg/s tumble-rate ball is
# generated (`generate` resumes; a database with no node missing is not touched again), then graded by the Monte
# Carlo with true tumble states uniform in the 2 deg/s ball (`--errors {"key_ball_deg_s": 2}`;
# plant model errors +-10%, CoM offsets, camera noise and 2% outliers), once with plain lookup and
# once with `--refine --refine-lead LEAD`. Prints one table row per spacing and mode: runs, grasps,
# the 95% Wilson interval, the failures by kind, and for refinement how many runs flew a refined entry.
# A rerun with more SEEDS runs only the Monte Carlos it has no result of, then tabulates them all.
# Usage: scripts/refine_spacing_study.sh OUTDIR [N runs per seed] [spacings in deg/s...]
# Environment: TG (default build/test/cli/tumblegrasp), SEEDS (default "1"), JOBS (generate's
# workers, default 2), LEAD (--refine-lead, default 4).
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:?usage: scripts/refine_spacing_study.sh OUTDIR [N] [spacings...]}
n=${2:-100}
shift 2 2>/dev/null || shift $#
spacings=${*:-1.5 1.0 0.5}
tg=${TG:-build/test/cli/tumblegrasp}
seeds=${SEEDS:-1}
jobs=${JOBS:-2}
lead=${LEAD:-4}
mkdir -p "$out"
cp models/chaser.urdf models/target.urdf "$out/"
echo '{"key_ball_deg_s": 2.0}' > "$out/ball.json"
for s in $spacings; do
  # nodes at multiples of s within +-2 deg/s per axis
  read -r k count < <(/usr/bin/python3 -c "import math; k = math.floor(2.0 / $s + 1e-9); print(k * $s, 2 * k + 1)")
  sc="$out/spacing_$s.yaml"
  /usr/bin/python3 - "$sc" "$s" "$k" "$count" <<'PY'
import re, sys
path, s, k, count = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4]
text = open("models/fine_grid.yaml").read()
text = re.sub(r"^name: .*$", f"name: spacing_{s}", text, count=1, flags=re.M)
for axis in ("x", "y", "z"):
    text, n = re.subn(rf"^  omega_{axis}_deg_s: .*$",
                      f"  omega_{axis}_deg_s: {{lower: -{k}, upper: {k}, count: {count}}}", text, count=1, flags=re.M)
    assert n == 1, axis
open(path, "w").write(text)
PY
  db="$out/spacing_$s.db"
  echo "== spacing $s deg/s: $sc -> $db" >&2
  # a database without missing nodes (db coverage exit 0) is graded as it is: no pass, no sweep
  if ! "$tg" db coverage "$db" > /dev/null 2>&1; then
    /usr/bin/time -f "generate: %e s wall, %U s user" "$tg" generate --scenario "$sc" --db "$db" --jobs "$jobs" \
      > "$out/generate_$s.log" 2>&1 || true
  fi
  tail -n 3 "$out/generate_$s.log" >&2
  for seed in $seeds; do
    # a Monte Carlo whose monte_carlo.json exists is not run again (delete its directory to redo it)
    [[ -f "$out/plain_${s}_seed_$seed/monte_carlo.json" ]] ||
      "$tg" simulate --db "$db" --random "$n" --seed "$seed" --errors "$out/ball.json" \
        --out "$out/plain_${s}_seed_$seed" > "$out/plain_${s}_seed_$seed.log" 2>&1 || true
    [[ -f "$out/refine_${s}_seed_$seed/monte_carlo.json" ]] ||
      "$tg" simulate --db "$db" --random "$n" --seed "$seed" --errors "$out/ball.json" --refine \
        --refine-lead "$lead" --out "$out/refine_${s}_seed_$seed" > "$out/refine_${s}_seed_$seed.log" 2>&1 || true
  done
done
/usr/bin/python3 - "$out" "$seeds" $spacings <<'PY'
import json, math, sys
out, seeds, spacings = sys.argv[1], sys.argv[2].split(), sys.argv[3:]
def wilson(k, n, z=1.96):
    p = k / n
    c = (p + z * z / (2 * n)) / (1 + z * z / n)
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return 100 * (c - h), 100 * (c + h)
print("| spacing (deg/s) | mode | runs | grasped | 95% Wilson interval | failures | refined entries flown |")
print("|---|---|---|---|---|---|---|")
for s in spacings:
    for mode in ("plain", "refine"):
        runs = []
        for seed in seeds:
            try:
                runs += json.load(open(f"{out}/{mode}_{s}_seed_{seed}/monte_carlo.json"))["details"]
            except (OSError, ValueError, KeyError):
                pass
        if not runs:
            print(f"| {s} | {mode} | 0 | - | - | no Monte Carlo output | - |")
            continue
        ok = sum(r["success"] for r in runs)
        fails = {}
        for r in runs:
            if not r["success"]:
                fails[r["failure"]] = fails.get(r["failure"], 0) + 1
        lo, hi = wilson(ok, len(runs))
        refined = sum(r.get("refine") == "refined" for r in runs) if mode == "refine" else "-"
        failures = ", ".join(f"{k} {v}" for k, v in sorted(fails.items())) or "-"
        print(f"| {s} | {mode} | {len(runs)} | {ok} ({100 * ok / len(runs):.1f}%) | {lo:.1f}-{hi:.1f}% | {failures} | {refined} |")
PY
