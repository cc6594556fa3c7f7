#!/usr/bin/env bash
# Sourced by scripts/test.sh and scripts/demo.sh: when ccache is installed, sets CCACHE_LAUNCHER to
# the CMake arguments that compile through it, with the repository root as ccache's base directory
# (absolute paths under it are hashed as relative ones) and the working directory left out of the
# hash, so a clean clone in another folder reuses what an earlier clone compiled.
# Environment: TUMBLEGRASP_CCACHE=0 turns it off; CCACHE_DIR and CCACHE_MAXSIZE as ccache reads them.
CCACHE_LAUNCHER=()
if [[ "${TUMBLEGRASP_CCACHE:-1}" != 0 ]] && command -v ccache >/dev/null 2>&1; then
  CCACHE_BASEDIR=$(pwd -P)
  export CCACHE_BASEDIR
  export CCACHE_NOHASHDIR=1
  export CCACHE_MAXSIZE=${CCACHE_MAXSIZE:-5G}
  CCACHE_LAUNCHER=(-DCMAKE_C_COMPILER_LAUNCHER=ccache -DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
fi
