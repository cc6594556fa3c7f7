#!/usr/bin/env bash
# Installs every Debian package tumblegrasp needs to build, test, benchmark and plot.
# Idempotent: when everything is present it only queries dpkg and exits.
# Options:
#   --with-dart  also install the optional DART group (reference benchmark, scripts/bench-dart.sh)
set -euo pipefail

with_dart=0
for arg in "$@"; do
  case "$arg" in
    --with-dart) with_dart=1 ;;
    *) echo "install-deps: unknown option '$arg' (known: --with-dart)" >&2; exit 2 ;;
  esac
done

packages=(
  # toolchain (a fresh Debian machine has none of these)
  build-essential cmake ninja-build pkg-config git ca-certificates
  # compiler cache: scripts/test.sh and scripts/demo.sh use it when present (scripts/ccache-env.sh)
  ccache
  clang-14 libclang-rt-14-dev clang-format
  # scripts/check_sizes.py measures functions with Universal Ctags
  universal-ctags
  # real-time sanitizer (-fsanitize=realtime) for the synthesizer's hot-path proof
  clang-22 libclang-rt-22-dev
  # numerics and models
  libeigen3-dev liburdfdom-dev liburdfdom-headers-dev
  # planner: NLP, integrators, sparse linear algebra, collision, sampling planner
  coinor-libipopt-dev libsundials-dev libsuitesparse-dev
  # an optimized BLAS/LAPACK under MUMPS (Debian's alternatives make it libblas.so.3): the reference
  # BLAS made the linear algebra a quarter of a planner solve; serial, as the generator runs one
  # process per core (README, "Hessian options")
  libopenblas0-serial
  libompl-dev libboost-serialization-dev libboost-filesystem-dev libboost-system-dev
  libboost-program-options-dev libfcl-dev libccd-dev liboctomap-dev
  # database
  libsqlite3-dev sqlite3
  # configuration, CLI, logging
  libcli11-dev libspdlog-dev libfmt-dev nlohmann-json3-dev libyaml-cpp-dev libvalijson-dev
  # tests and benchmarks
  libgtest-dev libgmock-dev libbenchmark-dev
  # plotting
  python3 python3-numpy python3-matplotlib
  # the Python module (python/, pybind11) and its tests; ffmpeg encodes scripts/replay.py's MP4 (docs/python.md)
  python3-dev pybind11-dev python3-pybind11 python3-pytest ffmpeg
  # cluster scripts and their test on a single-node Slurm (tests/slurm/)
  slurmctld slurmd slurm-client munge
)

# Optional: DART 6.12 and its URDF loader, only for bench/dynamics/bench_dynamics_dart.cpp.
dart_packages=(libdart-dev libdart-utils-urdf-dev)
if ((with_dart)); then
  packages+=("${dart_packages[@]}")
fi

missing=()
for p in "${packages[@]}"; do
  status=$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null || true)
  [[ "$status" == "install ok installed" ]] || missing+=("$p")
done

if ((${#missing[@]} == 0)); then
  exit 0
fi

SUDO=""
if [[ $(id -u) -ne 0 ]]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
# apt's and dpkg's progress goes to a log file, printed only when something fails, so a first run
# shows one line per step instead of pages of unpacking messages.
log=${INSTALL_DEPS_LOG:-${TMPDIR:-/tmp}/tumblegrasp-install-deps.log}
: >"$log"
run_logged() {
  if ! "$@" >>"$log" 2>&1; then
    echo "install-deps: '$*' failed; its output ($log):" >&2
    cat "$log" >&2
    exit 1
  fi
}
echo "install-deps: installing ${#missing[@]} packages (${missing[*]}); log: $log" >&2
run_logged $SUDO apt-get update -q
run_logged $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
echo "install-deps: done" >&2
