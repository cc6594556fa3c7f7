#!/usr/bin/env bash
# Sanitizer runs of the test suite (docs/fault-tests.md, "Sanitizers"), each in its own build directory:
#  1. ASan + UBSan (clang-14, -fsanitize=address,undefined, UBSan errors fatal): every test that is
#     not labelled slow (the fast suite; the fuzz tests are skipped: they carry their own sanitizers;
#     so are the Python tests: an instrumented extension does not load into the uninstrumented
#     interpreter, and the C++ it binds is tested directly),
#     leaks included (LeakSanitizer; third-party leaks in scripts/lsan_suppressions.txt, each with
#     its evidence; the OMPL seed tests with full unwinding on malloc so their frames are seen);
#  2. TSan (clang-14, -fsanitize=thread): the planner's two-thread workspace tests (Workspace.*).
# Not part of scripts/test.sh: the two builds take longer than CI's budget leaves.
# Environment: ASAN_BUILD_DIR (default build/asan), TSAN_BUILD_DIR (default build/tsan), JOBS
# (default: number of cores), CTEST_ARGS (extra), ONLY=asan|tsan (run one of the two).
# Exit: 0 when both runs are clean, 1 otherwise; prints the figures of each run.
set -euo pipefail
cd "$(dirname "$0")/.."
REPO=$(pwd)
ASAN_BUILD_DIR=${ASAN_BUILD_DIR:-build/asan}
TSAN_BUILD_DIR=${TSAN_BUILD_DIR:-build/tsan}
JOBS=${JOBS:-$(nproc)}
ONLY=${ONLY:-}
command -v clang++-14 >/dev/null || { echo "sanitize.sh: clang++-14 not found (scripts/install-deps.sh installs it)" >&2; exit 1; }
# shellcheck source=scripts/ccache-env.sh
source scripts/ccache-env.sh

configure() {  # DIR FLAGS
  cmake -S . -B "$1" -G Ninja "${CCACHE_LAUNCHER[@]}" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14 \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g $2" -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -g $2" \
    -DCMAKE_EXE_LINKER_FLAGS="$2" -DCMAKE_SHARED_LINKER_FLAGS="$2" \
    -DBUILD_TESTING=ON -DBUILD_BENCHMARKS=OFF -DBUILD_EXAMPLES=OFF -DTUMBLEGRASP_FUZZ=OFF \
    -DTUMBLEGRASP_WARNINGS_AS_ERRORS=OFF >/dev/null
}

status=0
if [[ -z "$ONLY" || "$ONLY" == asan ]]; then
  configure "$ASAN_BUILD_DIR" "-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer"
  t0=$SECONDS
  cmake --build "$ASAN_BUILD_DIR" -j "$JOBS"
  echo "sanitize.sh: ASan+UBSan build $((SECONDS - t0)) s"
  t0=$SECONDS
  # shellcheck disable=SC2086
  # Full unwinding on malloc (slow) only for the OMPL seed tests, whose suppressed third-party leak
  # is recognised by a frame inside libompl (no frame pointers there); the rest unwinds fast.
  asan="detect_leaks=1:abort_on_error=1:detect_stack_use_after_return=1:strict_string_checks=1"
  if (cd "$ASAN_BUILD_DIR" &&
      export LSAN_OPTIONS=suppressions=$REPO/scripts/lsan_suppressions.txt:print_suppressions=0 \
             UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 &&
      ASAN_OPTIONS=$asan ctest --output-on-failure -j "$JOBS" -LE 'slow|fuzz|python' -E '^OmplSeed\.' ${CTEST_ARGS:-} &&
      ASAN_OPTIONS=$asan:fast_unwind_on_malloc=0 ctest --output-on-failure -j "$JOBS" -LE 'slow|fuzz|python' \
        -R '^OmplSeed\.' ${CTEST_ARGS:-}); then
    echo "sanitize.sh: ASan+UBSan: fast suite clean ($((SECONDS - t0)) s)"
  else
    echo "sanitize.sh: ASan+UBSan: failures above ($((SECONDS - t0)) s)"
    status=1
  fi
fi
if [[ -z "$ONLY" || "$ONLY" == tsan ]]; then
  configure "$TSAN_BUILD_DIR" "-fsanitize=thread -fno-omit-frame-pointer"
  t0=$SECONDS
  cmake --build "$TSAN_BUILD_DIR" -j "$JOBS" --target test_planner
  echo "sanitize.sh: TSan build $((SECONDS - t0)) s"
  if TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1 \
     "$TSAN_BUILD_DIR/tests/planner/test_planner" --gtest_filter='Workspace.*'; then
    echo "sanitize.sh: TSan: Workspace.* clean"
  else
    echo "sanitize.sh: TSan: failures above"
    status=1
  fi
fi
exit "$status"
