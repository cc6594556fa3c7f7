#!/usr/bin/env bash
# Installs what is missing, builds in Release and runs the main job on the bundled default scenario:
# plans one tumble state (approach NLP, tracking, rigidization NLP), writes its entry into a
# database, looks it up as the real-time controller would, and plots it.
# Environment: BUILD_DIR (default build/release), OUT_DIR (default out/demo), KEY (rad/s, default
# 0,0,0: the Target at rest).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
BUILD_DIR=${BUILD_DIR:-build/release}
OUT_DIR=${OUT_DIR:-out/demo}
KEY=${KEY:-0,0,0}
cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release -DBUILD_TESTING=OFF \
  -DBUILD_BENCHMARKS=OFF -DBUILD_EXAMPLES=OFF >/dev/null
cmake --build "$BUILD_DIR" --target tumblegrasp -j "$(nproc)"
mkdir -p "$OUT_DIR"
TG="$BUILD_DIR/cli/tumblegrasp"
SCENARIO=models/default_scenario.yaml
DB="$OUT_DIR/entry.db"

echo "== tumblegrasp model: the default chaser at its initial configuration (scenario $SCENARIO)"
"$TG" model --scenario "$SCENARIO" --json > "$OUT_DIR/model.json"
echo "wrote $OUT_DIR/model.json (mass matrix, generalized inertia and Jacobian, EE pose, CoM)"

echo "== tumblegrasp plan-one: tumble key $KEY rad/s"
rm -f "$DB" "$DB-wal" "$DB-shm"
status=0
"$TG" plan-one --scenario "$SCENARIO" --key "$KEY" --db "$DB" --json > "$OUT_DIR/plan.json" || status=$?
echo "wrote $DB (exit $status; summary in $OUT_DIR/plan.json)"
if [ "$status" -ne 0 ]; then
  echo "the entry is not usable (see the failure above); nothing to look up or plot" >&2
  exit "$status"
fi

echo "== tumblegrasp lookup: what the 1 kHz controller gets for that tumble state"
"$TG" lookup --db "$DB" --key "$KEY"
"$TG" lookup --db "$DB" --key "$KEY" --json > "$OUT_DIR/lookup.json"
echo "wrote $OUT_DIR/lookup.json"

echo "== scripts/plot_entry.py"
/usr/bin/python3 scripts/plot_entry.py --db "$DB" --tumblegrasp "$TG" --out "$OUT_DIR/entry.png"
echo "wrote $OUT_DIR/entry.png"
