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
# The Python package, when the build has it: importable from the prefix alone (run outside both trees).
py_dir=$(sed -n 's/^TUMBLEGRASP_PYTHON_INSTALL_DIR:STRING=//p' "$build_dir/CMakeCache.txt")
if [ -n "$py_dir" ] && [ -d "$build_dir/python/tumblegrasp" ]; then
  python=$(sed -n 's/^Python_EXECUTABLE:FILEPATH=//p' "$build_dir/CMakeCache.txt")
  (cd "$work" && PYTHONPATH="$work/prefix/$py_dir" "$python" -c \
    'import tumblegrasp as tg, sys; assert tg.__file__.startswith(sys.argv[1]), tg.__file__; print("python:", tg.Scenario.default().name, "from", tg.__file__)' \
    "$work/prefix")
fi
