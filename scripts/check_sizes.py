#!/usr/bin/python3
"""Room sizes of the product code (docs/design.md, "Sizes"): source files over MAX_FILE lines and
functions over MAX_FUNCTION lines, measured with Universal Ctags (its `end` field: the line of a
function's closing brace; lambdas count as part of the function that holds them and as their own).

Product code: the C++ sources under the component folders (tests/, bench/ and examples/ are not
product). Usage: check_sizes.py [--max-file N] [--max-function N] [--list] [ROOT]
Prints one line per violation; exit 0 when there is none, 1 otherwise, 2 when ctags is missing.
"""
import argparse
import json
import pathlib
import shutil
import subprocess
import sys

PRODUCT = ["core", "dynamics", "collision", "planner", "synthesizer", "database", "generator", "online",
           "simulation", "control", "cli", "python/src"]
SUFFIXES = {".cpp", ".hpp", ".h", ".c"}


def product_files(root: pathlib.Path):
    for room in PRODUCT:
        base = root / room
        if base.is_dir():
            yield from sorted(p for p in base.rglob("*") if p.suffix in SUFFIXES and p.is_file())


def functions(files, root):
    """(file, first line, last line, name) of every function definition ctags finds."""
    ctags = shutil.which("ctags-universal") or shutil.which("ctags")
    if ctags is None:
        sys.exit("check_sizes.py: ctags not found (scripts/install-deps.sh installs universal-ctags)")
    out = subprocess.run([ctags, "--output-format=json", "--fields=+ne", "--c++-kinds=f",
                          "--c-kinds=f", "--language-force=C++", "-o", "-"] +
                         [str(f.relative_to(root)) for f in files],
                         cwd=root, check=True, capture_output=True, text=True).stdout
    for line in out.splitlines():
        tag = json.loads(line)
        if tag.get("_type") != "tag" or "end" not in tag:
            continue
        name = tag["name"]
        if name.startswith("__anon"):
            name = "lambda in " + tag.get("scope", "?").split("::")[-1]
        elif "scope" in tag:
            name = tag["scope"].split("::")[-1] + "::" + name if tag.get("scopeKind") in ("class", "struct") else name
        yield tag["path"], tag["line"], tag["end"], name


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("root", nargs="?", default=pathlib.Path(__file__).resolve().parent.parent, type=pathlib.Path)
    ap.add_argument("--max-file", type=int, default=500)
    ap.add_argument("--max-function", type=int, default=80)
    ap.add_argument("--list", action="store_true", help="also print the ten longest functions")
    args = ap.parse_args()
    root = args.root.resolve()
    files = list(product_files(root))
    bad = 0
    for f in files:
        n = sum(1 for _ in f.open(encoding="utf-8", errors="replace"))
        if n > args.max_file:
            print(f"file {f.relative_to(root)}: {n} lines (at most {args.max_file})")
            bad += 1
    funcs = sorted(functions(files, root), key=lambda t: t[1] - t[2])
    for path, first, last, name in funcs:
        length = last - first + 1
        if length > args.max_function:
            print(f"function {path}:{first} {name}: {length} lines (at most {args.max_function})")
            bad += 1
    if args.list:
        for path, first, last, name in funcs[:10]:
            print(f"  {last - first + 1:4d}  {path}:{first} {name}")
    print(f"check_sizes.py: {len(files)} files, {len(funcs)} functions, {bad} over the limits")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
