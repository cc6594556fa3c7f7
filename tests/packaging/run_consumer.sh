#!/usr/bin/env bash
# Installs the build tree into a scratch prefix, then configures, builds and runs a consumer project
# that finds it with find_package(tumblegrasp): a C++ program and a C program of the C ABI.
set -euo pipefail
build_dir=$1; source_dir=$2; work=$3
rm -rf "$work"; mkdir -p "$work"
cmake --install "$build_dir" --prefix "$work/prefix" >/dev/null
cmake -S "$source_dir/tests/packaging/consumer" -B "$work/build" -G Ninja \
  -DCMAKE_PREFIX_PATH="$work/prefix" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$work/build" >/dev/null
"$work/build/consumer"
"$work/build/c_consumer"
