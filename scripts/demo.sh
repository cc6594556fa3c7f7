#!/usr/bin/env bash
# Installs what is missing, builds in Release and runs the main job on a bundled scenario: generates
# the look-up database of the fine grid (models/fine_grid.yaml: 21 tumble states 0.75 deg/s apart
# within the 2 deg/s limit, 4 starts each, then the neighbour sweep) with one worker per core, looks
# up a tumble state between the grid nodes as the real-time controller would, plots the entry and
# the grid, renders the entry in 3D (scripts/replay.py), and grades the database by a short seeded
# closed-loop Monte Carlo (MC_RUNS runs).
# Rerunning it resumes the database (nothing to do when nothing changed); a database made for an
# older scenario is regenerated.
# Environment: BUILD_DIR (default build/release), OUT_DIR (default out/demo), SCENARIO (default
# models/fine_grid.yaml), KEY (rad/s, default 0.004,0.009,0: 0.23 and 0.52 deg/s, off the nodes),
# JOBS (default: one per core), MC_RUNS (default 20; 0 skips the closed loop).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
BUILD_DIR=${BUILD_DIR:-build/release}
OUT_DIR=${OUT_DIR:-out/demo}
SCENARIO=${SCENARIO:-models/fine_grid.yaml}
KEY=${KEY:-0.004,0.009,0}
JOBS=${JOBS:-$(nproc)}
MC_RUNS=${MC_RUNS:-20}
# shellcheck source=scripts/ccache-env.sh
source scripts/ccache-env.sh
cmake -S . -B "$BUILD_DIR" -G Ninja "${CCACHE_LAUNCHER[@]}" -DCMAKE_BUILD_TYPE=Release -DBUILD_TESTING=OFF \
  -DBUILD_BENCHMARKS=OFF -DBUILD_EXAMPLES=OFF >/dev/null
cmake --build "$BUILD_DIR" --target tumblegrasp tumblegrasp_python -j "$(nproc)"
mkdir -p "$OUT_DIR"
TG="$BUILD_DIR/cli/tumblegrasp"
DB="$OUT_DIR/grid.db"

echo "== tumblegrasp model: the chaser at its initial configuration (scenario $SCENARIO)"
"$TG" model --scenario "$SCENARIO" --json > "$OUT_DIR/model.json"
echo "wrote $OUT_DIR/model.json (mass matrix, generalized inertia and Jacobian, EE pose, CoM)"

echo "== tumblegrasp generate: the grid of $SCENARIO into $DB (--jobs $JOBS)"
status=0
"$TG" generate --scenario "$SCENARIO" --db "$DB" --jobs "$JOBS" || status=$?
if [ "$status" -eq 65 ]; then
  echo "$DB was made for another scenario or grid: regenerating it"
  rm -f "$DB" "$DB-wal" "$DB-shm"
  status=0
  "$TG" generate --scenario "$SCENARIO" --db "$DB" --jobs "$JOBS" || status=$?
fi
[ "$status" -eq 0 ] || exit "$status"
"$TG" db coverage "$DB" || true

echo "== tumblegrasp lookup: what the 1 kHz controller gets for tumble state $KEY rad/s"
"$TG" lookup --db "$DB" --key "$KEY"
"$TG" lookup --db "$DB" --key "$KEY" --json > "$OUT_DIR/lookup.json"
INDEX=$(/usr/bin/python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["entry"]["grid_index"])' "$OUT_DIR/lookup.json")
echo "wrote $OUT_DIR/lookup.json (the entry of grid node $INDEX)"

echo "== scripts/plot_entry.py and scripts/plot_grid.py"
/usr/bin/python3 scripts/plot_entry.py --db "$DB" --index "$INDEX" --tumblegrasp "$TG" --out "$OUT_DIR/entry.png"
echo "wrote $OUT_DIR/entry.png"
/usr/bin/python3 scripts/plot_grid.py "$DB" "$OUT_DIR/grid.png"
echo "== scripts/replay.py: the looked-up entry in 3D (an MP4, or a GIF without ffmpeg)"
PYTHONPATH="$BUILD_DIR/python" /usr/bin/python3 scripts/replay.py --db "$DB" --key "$KEY" --out "$OUT_DIR/replay.mp4" \
  --strip "$OUT_DIR/replay_strip.png"
mc_result=""
if [ "$MC_RUNS" -gt 0 ]; then
  mc_result=", $OUT_DIR/mc/monte_carlo.json (closed loop)"
  echo "== tumblegrasp simulate: $MC_RUNS seeded closed-loop runs on $DB (model errors, camera noise)"
  "$TG" simulate --db "$DB" --random "$MC_RUNS" --seed 1 --out "$OUT_DIR/mc" 2>/dev/null || true
fi
echo "result: $DB (database), $OUT_DIR/entry.png, $OUT_DIR/grid.png, $OUT_DIR/replay.mp4 (or .gif), $OUT_DIR/replay_strip.png$mc_result"
