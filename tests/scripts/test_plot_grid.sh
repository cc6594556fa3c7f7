#!/bin/bash
# Test of scripts/plot_grid.py on synthetic databases (only the tables and columns the script reads,
# plus a few it must ignore). Usage: tests/scripts/test_plot_grid.sh path/to/scripts/plot_grid.py
set -euo pipefail

script=${1:?usage: $0 path/to/plot_grid.py}
[[ -f "$script" ]] || { echo "FAIL: $script: no such file" >&2; exit 1; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

fail() { echo "FAIL: $*" >&2; exit 1; }

# grid.db: 5 x 5 x 3 nodes of -2..2 deg/s (in rad/s), limit 2 deg/s -> 15 nodes in range (13 at
# omega_z = 0, one at omega_z = +-2), 60 out of range. The in-range nodes cycle through
# Optimal, Optimal, Acceptable, Infeasible, SolverFailed, NotSolved, no row:
# 5 optimal, 2 acceptable, 2 infeasible, 2 solver failed, 2 not solved, 2 missing.
# nokind.db: the same without entry.ms_best_kind. noentry.db: no entry rows.
python3 - "$tmp" <<'PY'
import itertools, math, os, sqlite3, sys

tmp = sys.argv[1]
d2 = math.radians(2.0)


def make(name, kind_column=True, with_entries=True):
    db = sqlite3.connect(os.path.join(tmp, name))
    db.execute("CREATE TABLE grid_dimension (dim INTEGER, name TEXT, unit TEXT, lower REAL, upper REAL, count INTEGER)")
    db.execute("CREATE TABLE meta (key TEXT, value TEXT)")
    db.execute("CREATE TABLE entry (grid_index INTEGER, status INTEGER, seed INTEGER, cost REAL, failure TEXT"
               + (", ms_best_kind INTEGER" if kind_column else "") + ", host TEXT)")
    for d, (n, k) in enumerate((("omega_x", 5), ("omega_y", 5), ("omega_z", 3))):
        db.execute("INSERT INTO grid_dimension VALUES (?, ?, 'rad/s', ?, ?, ?)", (d, n, -d2, d2, k))
    db.execute("INSERT INTO meta VALUES ('grid.max_key_norm', ?)", (repr(d2),))
    db.execute("INSERT INTO meta VALUES ('scenario.name', 'synthetic')")
    position = 0
    for index, (i, j, k) in enumerate(itertools.product(range(5), range(5), range(3))):
        key = (-d2 + i * d2 / 2, -d2 + j * d2 / 2, -d2 + k * d2)
        if math.sqrt(sum(v * v for v in key)) > d2 * (1 + 1e-9):
            continue
        status = (0, 0, 1, 2, 3, 4, None)[position % 7]
        cost = None if status not in (0, 1) else (1.0 + position) ** 2
        kind = position % 4 if status in (0, 1) else -1
        position += 1
        if status is None or not with_entries:
            continue
        row = dict(grid_index=index, status=status, seed=index, cost=cost, failure=None, host="test")
        if kind_column:
            row["ms_best_kind"] = kind
        db.execute("INSERT INTO entry (%s) VALUES (%s)" % (", ".join(row), ", ".join("?" * len(row))),
                   tuple(row.values()))
    assert position == 15, position
    db.commit()
    db.close()


make("grid.db")
make("nokind.db", kind_column=False)
make("noentry.db", with_entries=False)
PY

# 1. The mixed grid: PNG written, counts right, database untouched.
before=$(cksum < "$tmp/grid.db")
out=$("$script" "$tmp/grid.db" "$tmp/grid.png" --title "synthetic 5x5x3") || fail "plot_grid.py exited $? on grid.db"
[[ -s "$tmp/grid.png" ]] || fail "grid.png missing or empty"
[[ "$(head -c 8 "$tmp/grid.png" | od -An -tx1 | tr -d ' \n')" == 89504e470d0a1a0a ]] || fail "grid.png is not a PNG"
expected="$tmp/grid.png: nodes=75 optimal=5 acceptable=2 infeasible=2 solver_failed=2 not_solved=2 missing=2 out_of_range=60"
[[ "$out" == "$expected" ]] || fail "grid.db: printed '$out', expected '$expected'"
[[ "$(cksum < "$tmp/grid.db")" == "$before" ]] || fail "grid.db was modified"

# 2. No entry rows: still plots, every in-range node missing.
out=$("$script" "$tmp/noentry.db" "$tmp/noentry.png") || fail "plot_grid.py exited $? on noentry.db"
[[ -s "$tmp/noentry.png" ]] || fail "noentry.png missing or empty"
expected="$tmp/noentry.png: nodes=75 optimal=0 acceptable=0 infeasible=0 solver_failed=0 not_solved=0 missing=15 out_of_range=60"
[[ "$out" == "$expected" ]] || fail "noentry.db: printed '$out', expected '$expected'"

# 3. Errors: exit 1, message on stderr naming the file (and the missing column).
expect_error() {  # expect_error DB WORD...
    local db=$1 rc=0
    shift
    "$script" "$db" "$tmp/error.png" > "$tmp/stdout" 2> "$tmp/stderr" || rc=$?
    [[ $rc -eq 1 ]] || fail "$db: exit code $rc, expected 1 (stderr: $(cat "$tmp/stderr"))"
    [[ ! -e "$tmp/error.png" ]] || fail "$db: a PNG was written despite the error"
    for word in "$db" "$@"; do
        grep -qF -- "$word" "$tmp/stderr" || fail "$db: stderr lacks '$word': $(cat "$tmp/stderr")"
    done
}
expect_error "$tmp/nokind.db" ms_best_kind
expect_error "$tmp/absent.db" "no such file"
: > "$tmp/empty.db"
expect_error "$tmp/empty.db" "not an SQLite database"
echo "plot_grid_test: all checks passed"
