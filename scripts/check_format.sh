#!/usr/bin/env bash
# Checks that the C and C++ sources git tracks are formatted as .clang-format says, with
# clang-format 14 (Debian bookworm's `clang-format`, which scripts/install-deps.sh installs; other
# versions break lines differently, so they are not used). Exit 0 when all are, 1 with the files
# that are not (and the first lines of the difference), 77 when clang-format 14 is missing.
# Usage: scripts/check_format.sh [--fix] [FILE...]
#   --fix   rewrite the files in place instead of checking them
#   FILE    check these files only (default: every tracked *.c *.h *.cpp *.hpp)
set -euo pipefail
cd "$(dirname "$0")/.."

fix=0
if [[ "${1:-}" == "--fix" ]]; then fix=1; shift; fi

cf=""
for c in clang-format-14 clang-format; do
  if command -v "$c" >/dev/null && "$c" --version | grep -q "version 14\."; then cf=$c; break; fi
done
if [[ -z "$cf" ]]; then
  echo "check_format.sh: clang-format 14 not found (scripts/install-deps.sh installs it); not checked" >&2
  exit 77
fi

if (($#)); then
  files=("$@")
elif git rev-parse --is-inside-work-tree >/dev/null 2>&1; then
  mapfile -t files < <(git ls-files '*.c' '*.h' '*.cpp' '*.hpp')
else
  mapfile -t files < <(find . -path ./build -prune -o -type f \( -name '*.c' -o -name '*.h' -o -name '*.cpp' -o -name '*.hpp' \) -print | sort)
fi

if ((fix)); then
  "$cf" -i --style=file "${files[@]}"
  echo "check_format.sh: formatted ${#files[@]} files with $cf"
  exit 0
fi

bad=0
for f in "${files[@]}"; do
  if ! out=$("$cf" --style=file "$f" | diff -u --label "$f" --label "$f (clang-format)" "$f" -); then
    echo "$out" | head -20
    bad=$((bad + 1))
  fi
done
if ((bad)); then
  echo "check_format.sh: $bad of ${#files[@]} files differ from .clang-format ($cf); scripts/check_format.sh --fix FILE... formats them" >&2
  exit 1
fi
echo "check_format.sh: ${#files[@]} files formatted as .clang-format says ($cf)"
