#!/usr/bin/env bash
# Side-by-side dynamics benchmark: tumblegrasp vs DART on models/chaser.urdf (docs/dart-comparison.md).
# Installs the optional DART packages, builds a Release tree in build/bench-dart, runs
# bench_dynamics_dart (which first checks that both libraries agree, then times both) and
# bench_dynamics, and prints ns/call and the DART/tumblegrasp ratio per algorithm.
# Environment: MIN_TIME (s per benchmark, default 0.5), REPETITIONS (default 5; the table shows
# the median), JOBS (build parallelism, default 2).
set -euo pipefail
cd "$(dirname "$0")/.."

scripts/install-deps.sh --with-dart

build=build/bench-dart
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release \
  -DTUMBLEGRASP_BENCH_DART=ON -DBUILD_TESTING=OFF -DBUILD_EXAMPLES=OFF
cmake --build "$build" -j "${JOBS:-2}" --target bench_dynamics bench_dynamics_dart

args=(--benchmark_min_time="${MIN_TIME:-0.5}" --benchmark_repetitions="${REPETITIONS:-5}"
      --benchmark_report_aggregates_only=true --benchmark_out_format=json)
"$build/bench/dynamics/bench_dynamics_dart" "${args[@]}" --benchmark_out="$build/bench_dynamics_dart.json"
"$build/bench/dynamics/bench_dynamics" "${args[@]}" --benchmark_out="$build/bench_dynamics.json"

python3 - "$build/bench_dynamics_dart.json" "$build/bench_dynamics.json" <<'EOF'
import json
import sys

scale = {"ns": 1.0, "us": 1e3, "ms": 1e6, "s": 1e9}

def medians(path):
    with open(path) as f:
        doc = json.load(f)
    out = {}
    for b in doc["benchmarks"]:
        if b.get("run_type") == "aggregate" and b.get("aggregate_name") != "median":
            continue
        out[b["run_name"]] = b["cpu_time"] * scale[b["time_unit"]]
    return doc["context"], out

ctx, side = medians(sys.argv[1])
_, ref = medians(sys.argv[2])

print()
print(f"host: {ctx.get('num_cpus')} CPUs @ {ctx.get('mhz_per_cpu')} MHz, "
      f"load avg {ctx.get('load_avg')}, {ctx.get('date')}")
print("median CPU ns/call, every iteration on a new state (positions/velocities alternate):")
print(f"{'algorithm':<24}{'tumblegrasp':>14}{'DART 6.12':>14}{'DART/tg':>10}")
rows = [r[: -len("/tumblegrasp")] for r in side if r.endswith("/tumblegrasp")]
for r in rows:
    t, d = side[r + "/tumblegrasp"], side.get(r + "/dart")
    ratio = f"{d / t:9.1f}x" if d else "       -"
    dart = f"{d:14.0f}" if d else f"{'-':>14}"
    print(f"{r:<24}{t:14.0f}{dart}{ratio}")
print()
print("bench_dynamics (existing, fixed state, forward_kinematics outside the loop):")
for name, t in ref.items():
    print(f"  {name:<38}{t:10.0f} ns")
EOF
