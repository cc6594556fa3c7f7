#!/usr/bin/env bash
# Installs what is missing, builds in Release and runs the main job on the bundled default scenario.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
BUILD_DIR=${BUILD_DIR:-build/release}
OUT_DIR=${OUT_DIR:-out/demo}
cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release -DBUILD_TESTING=OFF \
  -DBUILD_BENCHMARKS=OFF -DBUILD_EXAMPLES=OFF >/dev/null
cmake --build "$BUILD_DIR" --target tumblegrasp -j "$(nproc)"
mkdir -p "$OUT_DIR"
TG="$BUILD_DIR/cli/tumblegrasp"
SCENARIO=models/default_scenario.yaml

echo "== tumblegrasp model: the default chaser at its initial configuration (scenario $SCENARIO)"
"$TG" model --scenario "$SCENARIO" --json > "$OUT_DIR/model.json"
"$TG" model --scenario "$SCENARIO"
echo "wrote $OUT_DIR/model.json (mass matrix, generalized inertia and Jacobian, EE pose, CoM)"
