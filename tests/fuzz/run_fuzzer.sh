#!/usr/bin/env bash
# Runs a libFuzzer binary with its working corpus in a fresh temporary directory (removed at the
# end, also on failure or SIGTERM) over a read-only seed directory, and prints the run's figures.
#   run_fuzzer.sh FUZZER SEED_DIR ARTIFACT_DIR [libFuzzer options...]
# Exit: the fuzzer's (0: the runs ended without a crash, a sanitizer report, a leak or a timeout).
set -uo pipefail
fuzzer=${1:?usage: run_fuzzer.sh FUZZER SEED_DIR ARTIFACT_DIR [options]}
seeds=${2:?seed directory}
artifacts=${3:?artifact directory}
shift 3
[[ -x "$fuzzer" ]] || { echo "run_fuzzer.sh: $fuzzer: not built (clang-14 missing?)" >&2; exit 1; }
[[ -d "$seeds" ]] || { echo "run_fuzzer.sh: $seeds: no seed directory" >&2; exit 1; }
mkdir -p "$artifacts" || exit 1
corpus=$(mktemp -d "${TMPDIR:-/tmp}/tumblegrasp-fuzz-corpus.XXXXXX") || exit 1
trap 'rm -rf "$corpus"' EXIT
trap 'exit 143' TERM
"$fuzzer" -print_final_stats=1 -artifact_prefix="$artifacts/" "$@" "$corpus" "$seeds"
