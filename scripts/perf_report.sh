#!/usr/bin/env bash
# Builds the micro-benchmarks in Release, runs each once into Google Benchmark JSON and writes
# docs/performance.md from them with scripts/perf_report.py (commit, date, machine, one table per
# program). The benchmarks that take minutes (bench_keys, bench_generate, bench_search, bench_refine, the DART
# comparison) are not run; the page lists each with its command.
# Usage: scripts/perf_report.sh [--quick] [--only NAME[,NAME...]] [--json-dir DIR] [--page FILE]
#   --quick      --benchmark_min_time=0.01 and no repetitions: checks the pipeline in seconds; the
#                figures are not fit to publish (write them with --page elsewhere)
#   --only       run only these programs (e.g. bench_synthesizer)
#   --json-dir   where the JSON files go (default out/perf)
#   --page       the page to write (default docs/performance.md)
# Environment: BUILD_DIR (default build/bench), JOBS (build jobs, default: number of cores),
# BENCH_PREFIX (a command put before each benchmark, e.g. "taskset -c 1"; default none).
# About 6 min of benchmarks on a 2-core machine after the build. Exit: 0 page written; 2 bad usage;
# otherwise the failing step's code.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build/bench}
JOBS=${JOBS:-$(nproc)}
JSON_DIR=out/perf
PAGE=docs/performance.md
QUICK=0
ONLY=""
while [[ $# -gt 0 ]]; do
  case "$1" in
    --quick) QUICK=1; shift ;;
    --only) ONLY=${2:?--only needs a name}; shift 2 ;;
    --json-dir) JSON_DIR=${2:?--json-dir needs a directory}; shift 2 ;;
    --page) PAGE=${2:?--page needs a file}; shift 2 ;;
    -h|--help) sed -n '2,17p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "perf_report.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done

# name | directory under bench/ | the arguments of a full run
FAST=(
  "bench_dynamics|dynamics|--benchmark_repetitions=5 --benchmark_report_aggregates_only=true"
  "bench_synthesizer|synthesizer|"
  "bench_database|database|"
  "bench_control|control|--benchmark_repetitions=5 --benchmark_report_aggregates_only=true"
  "bench_approach|planner|--benchmark_repetitions=3 --benchmark_report_aggregates_only=true"
  "bench_plan|planner|--benchmark_repetitions=3 --benchmark_report_aggregates_only=true"
)
ABOUT=(
  "bench_dynamics=The default chaser (bus + 7-joint arm + gripper, 8 bodies, 11 frames): forward kinematics (all bodies and frames, spatial inertias), CRBA (13x13 mass matrix), RNEA (free-floating inverse dynamics), J_g with M^ after FK + CRBA, FK + CRBA + J_g + the dynamically consistent J_g*, forward dynamics (CRBA + RNEA + Cholesky). The DART comparison: [dart-comparison.md](dart-comparison.md)."
  "bench_synthesizer=The real-time calls, 10^5 random queries each: select on a full grid and on a kd-tree of 10^3 to 10^5 entries, start (Eq. 16 + the exact limit check, 7 joints), evaluate (q, qd, qdd), reference. The counters and the goals (select median <= 1 us, start <= 2 us, evaluate <= 200 ns, worst case max_min3_ns <= 20 us): [synthesizer.md](synthesizer.md#performance)."
  "bench_database=Loading a database of 10^4 entries into a Table, by approach samples per entry (16 or 151), and the open with quick_check alone; bytes_per_entry is the file size over the entries. Method: [database.md](database.md#performance)."
  "bench_control=The controllers' update calls: EKF predict (1 ms step), EKF update of a frame captured 70 ms earlier, visual servo + Cartesian impedance, joint PD+ on the compound; and a whole closed loop on the synthetic entry (simulated_s_per_wall_s). max_ns, the single-call maxima, are preemption on a shared machine, not the code. Laws: [control.md](control.md)."
  "bench_approach=One evaluation of the approach NLP (the default scenario without its collision section, 42 variables, 458 constraints) at the bench's key and initial guess: cost and constraints, and with exact derivatives; the same with the default scenario's collision section (pruned soft minimum); the signed distances of every checked pair at one instant without (/0) and with (/1) gradients; the differenced Hessian of the Lagrangian (43 derivative evaluations) without and with the collision rows, whose pairs it freezes over its steps, and the structured Hessian that the bundled scenario uses per Ipopt iteration (rel_diff: its largest difference from the differenced one, relative to the latter's largest entry). [planner.md](planner.md#the-structured-approach-hessian), [collision.md](collision.md#in-the-differenced-hessian)."
  "bench_plan=One whole entry (plan_entry, one start, the default scenario: collision rows on, 8 deg from the joint limits) at 0, 1 and 2 deg/s about the Target's z axis, wall time with the phases' times and iterations as counters; the rigidization NLP: one evaluation, one with exact derivatives, and the Hessian of the Lagrangian per Ipopt iteration, differenced (/0) against structured (/1). [planner.md](planner.md), [design.md](design.md)."
)
BY_HAND=(
  "bench_keys=cmake --build $BUILD_DIR --target bench_keys && $BUILD_DIR/bench/planner/bench_keys --benchmark_counters_tabular=true"
  "bench_search=cmake --build $BUILD_DIR --target bench_search && $BUILD_DIR/bench/planner/bench_search --benchmark_counters_tabular=true"
  "bench_generate=cmake --build $BUILD_DIR --target bench_generate && $BUILD_DIR/bench/generator/bench_generate --benchmark_counters_tabular=true"
  "bench_refine=cmake --build $BUILD_DIR --target bench_refine && $BUILD_DIR/bench/online/bench_refine --benchmark_counters_tabular=true"
  "bench_dynamics_dart=scripts/bench-dart.sh"
)

selected=()
targets=()
for spec in "${FAST[@]}"; do
  name=${spec%%|*}
  if [[ -n "$ONLY" && ",$ONLY," != *",$name,"* ]]; then continue; fi
  selected+=("$spec")
  targets+=("$name")
done
if [[ ${#selected[@]} -eq 0 ]]; then
  echo "perf_report.sh: --only '$ONLY' names none of the fast benchmarks (${FAST[*]%%|*})" >&2
  exit 2
fi

scripts/install-deps.sh
# shellcheck source=scripts/ccache-env.sh
source scripts/ccache-env.sh
cmake -S . -B "$BUILD_DIR" -G Ninja "${CCACHE_LAUNCHER[@]}" -DCMAKE_BUILD_TYPE=Release -DBUILD_TESTING=OFF \
  -DBUILD_BENCHMARKS=ON -DBUILD_EXAMPLES=OFF >/dev/null
cmake --build "$BUILD_DIR" --target "${targets[@]}" -j "$JOBS"

mkdir -p "$JSON_DIR"
files=()
for spec in "${selected[@]}"; do
  IFS='|' read -r name dir bench_args <<<"$spec"
  exe="$BUILD_DIR/bench/$dir/$name"
  if [[ $QUICK == 1 ]]; then bench_args="--benchmark_min_time=0.01${bench_args:+ $(sed -E 's/--benchmark_(repetitions|report_aggregates_only)=[^ ]*//g' <<<"$bench_args" | xargs)}"; fi
  out="$JSON_DIR/$name.json"
  echo "== $exe $bench_args" >&2
  # shellcheck disable=SC2086
  ${BENCH_PREFIX:-} "$exe" $bench_args --benchmark_out="$out" --benchmark_out_format=json >&2
  echo "cmake --build $BUILD_DIR --target $name && ${BENCH_PREFIX:+$BENCH_PREFIX }$exe${bench_args:+ $bench_args}" >"$out.cmd"
  files+=("$out")
done

command="scripts/perf_report.sh"
note=()
if [[ $QUICK == 1 ]]; then
  command+=" --quick"
  note=(--note "A quick run (--benchmark_min_time=0.01, no repetitions): it checks the pipeline; its figures are not fit to publish.")
fi
if [[ -n "$ONLY" ]]; then command+=" --only $ONLY"; fi
by_hand=()
for item in "${BY_HAND[@]}"; do by_hand+=(--by-hand "$item"); done
for item in "${ABOUT[@]}"; do by_hand+=(--about "$item"); done
/usr/bin/python3 scripts/perf_report.py --out "$PAGE" --command "$command" "${note[@]}" "${by_hand[@]}" "${files[@]}"
