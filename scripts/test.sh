#!/usr/bin/env bash
# Installs what is missing, builds (optimized, assertions on) and runs the whole test suite with ctest,
# slow end-to-end cases (label "slow") included at small sizes.
# Environment: BUILD_DIR (default build/test), JOBS (default: number of cores), CTEST_ARGS (extra).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
BUILD_DIR=${BUILD_DIR:-build/test}
JOBS=${JOBS:-$(nproc)}
# RelWithDebInfo without NDEBUG: optimized code, but Eigen's EIGEN_RUNTIME_NO_MALLOC assertions and
# our own asserts stay active, which the real-time proofs rely on.
# shellcheck source=scripts/ccache-env.sh
source scripts/ccache-env.sh
cmake -S . -B "$BUILD_DIR" -G Ninja "${CCACHE_LAUNCHER[@]}" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -g" -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O2 -g" \
  -DBUILD_TESTING=ON -DBUILD_BENCHMARKS=ON -DBUILD_EXAMPLES=ON -DTUMBLEGRASP_WARNINGS_AS_ERRORS=ON >/dev/null
cmake --build "$BUILD_DIR" -j "$JOBS"
cd "$BUILD_DIR"
# shellcheck disable=SC2086
ctest --output-on-failure -j "$JOBS" ${CTEST_ARGS:-}
