#!/usr/bin/python3
"""Plot the planning grid of a tumblegrasp database: every node's status, cost and winning start.

Usage: scripts/plot_grid.py DB OUT.png [--title T]   (/usr/bin/python3 with Debian's numpy and matplotlib)

The database (schema version 3 or 4) is read directly with sqlite3, read-only; only grid_dimension
(dim, name, unit, lower, upper, count), meta (key grid.max_key_norm) and entry (grid_index, status,
cost, ms_best_kind) are read. One subplot per value of the last key dimension (omega_z slices),
axes the first two (omega_x, omega_y; rad/s shown as deg/s); 1-D and 2-D grids give one subplot.
Usable nodes (Optimal, Acceptable) are coloured by cost (one shared colour scale, logarithmic if
the costs span more than a factor 10) with the marker shape of the start kind that produced the
stored solution; infeasible, solver-failed, missing (no entry row, or NotSolved) and out-of-range
nodes (key norm above grid.max_key_norm, never planned) have their own grey or red symbols. The
tumble limit is drawn as a circle of radius sqrt(limit^2 - |rest of the key|^2) in each slice.

Prints one line: the output path and the number of nodes of each status.
Exit codes: 0 written; 1 any error (missing file, not an SQLite database, missing table or column,
empty grid), with a message on stderr naming the file.
"""
import argparse
import math
import os
import sqlite3
import sys
import urllib.parse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import LogNorm, Normalize  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

SCHEMA_VERSION = 4  # reads 3 too: the columns it uses are the same
COLUMNS = {
    "grid_dimension": ("dim", "name", "unit", "lower", "upper", "count"),
    "meta": ("key", "value"),
    "entry": ("grid_index", "status", "cost", "ms_best_kind"),
}
STATUS_NAMES = {0: "optimal", 1: "acceptable", 2: "infeasible", 3: "solver_failed", 4: "not_solved"}
USABLE = (0, 1)
# ms_best_kind -> (marker, legend label) of usable nodes.
KINDS = {-1: ("h", "no start recorded"), 0: ("o", "IK branch"), 1: ("s", "perturbation"),
         2: ("^", "neighbour"), 3: ("D", "warm start"), 4: ("*", "planned path (OMPL)")}
OTHER_KIND = ("P", "other start kind")
# Non-usable categories -> scatter style and legend label.
STYLES = {
    "infeasible": dict(marker="x", c="red", linewidths=1.6, label="infeasible"),
    "solver_failed": dict(marker="X", c="darkred", edgecolors="none", label="solver failed"),
    "missing": dict(marker="o", facecolors="none", edgecolors="0.35", linewidths=1.0,
                    label="missing (no row / not solved)"),
    "out_of_range": dict(marker=".", c="0.75", label="out of range (not planned)"),
}


def fail(message):
    sys.exit(f"plot_grid: {message}")


def open_database(path):
    if not os.path.exists(path):
        fail(f"{path}: no such file")
    if not os.path.isfile(path):
        fail(f"{path}: not a regular file")
    try:
        with open(path, "rb") as f:
            header = f.read(16)
    except OSError as e:
        fail(f"{path}: cannot read: {e.strerror}")
    if header != b"SQLite format 3\x00":
        what = "empty file" if not header else "no SQLite header"
        fail(f"{path}: not an SQLite database ({what})")
    uri = "file:" + urllib.parse.quote(os.path.abspath(path)) + "?mode=ro"
    try:
        db = sqlite3.connect(uri, uri=True)
        db.execute("SELECT count(*) FROM sqlite_master").fetchone()
    except sqlite3.Error as e:
        fail(f"{path}: not a readable SQLite database ({e})")
    return db


def check_schema(db, path):
    version = db.execute("PRAGMA user_version").fetchone()[0]
    hint = f"schema version {version}; plot_grid.py reads versions 3-{SCHEMA_VERSION}"
    for table, columns in COLUMNS.items():
        have = {row[1] for row in db.execute(f"PRAGMA table_info({table})")}
        if not have:
            fail(f"{path}: no table '{table}' (not a tumblegrasp database? {hint})")
        for column in columns:
            if column not in have:
                fail(f"{path}: table '{table}' has no column '{column}' (an older schema? {hint})")


def read_grid(db, path):
    dims = db.execute("SELECT dim, name, unit, lower, upper, count FROM grid_dimension ORDER BY dim").fetchall()
    if not dims:
        fail(f"{path}: empty grid (no rows in grid_dimension)")
    axes = []
    for k, (dim, name, unit, lower, upper, count) in enumerate(dims):
        if dim != k:
            fail(f"{path}: grid_dimension: dimensions are not numbered 0, 1, ... (found dim {dim})")
        if count is None or lower is None or upper is None or count < 1 or upper < lower:
            fail(f"{path}: grid_dimension: dimension {dim} ({name}) has lower={lower}, upper={upper}, "
                 f"count={count} (empty grid)")
        nodes = np.array([lower]) if count == 1 else lower + np.arange(count) * ((upper - lower) / (count - 1))
        axes.append(dict(name=str(name), unit=str(unit), nodes=nodes))
    return axes


def read_limit(db, path):
    row = db.execute("SELECT value FROM meta WHERE key = 'grid.max_key_norm'").fetchone()
    if row is None or row[0] is None:
        return None
    try:
        limit = float(row[0])
    except ValueError:
        fail(f"{path}: meta grid.max_key_norm = {row[0]!r} is not a number")
    if math.isnan(limit):
        fail(f"{path}: meta grid.max_key_norm is NaN")
    return None if math.isinf(limit) else limit


def read_entries(db, total, path):
    entries = {}
    outside = 0
    for index, status, cost, kind in db.execute("SELECT grid_index, status, cost, ms_best_kind FROM entry"):
        if index is None or not 0 <= index < total:
            outside += 1
            continue
        entries[index] = (status, cost, kind)
    if outside:
        print(f"plot_grid: {path}: warning: {outside} entry rows with a grid_index outside the "
              f"{total}-node grid ignored", file=sys.stderr)
    return entries


def display_unit(unit):
    """(factor, unit shown) of a key unit: angles and rates in degrees."""
    u = unit.strip()
    if u == "rad/s":
        return 180.0 / math.pi, "deg/s"
    if u == "rad":
        return 180.0 / math.pi, "deg"
    return 1.0, u


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("db", help="tumblegrasp database file")
    ap.add_argument("out", help="PNG file to write")
    ap.add_argument("--title", default=None, help="figure title (default: the database's name)")
    a = ap.parse_args()

    db = open_database(a.db)
    try:
        check_schema(db, a.db)
        axes = read_grid(db, a.db)
        limit = read_limit(db, a.db)
        shape = tuple(len(ax["nodes"]) for ax in axes)
        total = int(np.prod(shape))
        entries = read_entries(db, total, a.db)
    except sqlite3.Error as e:
        fail(f"{a.db}: cannot read the database ({e})")
    finally:
        db.close()

    # Plot axes: dims 0 and 1; every combination of the further dims is one slice.
    nd = len(axes)
    xs = axes[0]
    ys = axes[1] if nd >= 2 else None
    rest = axes[2:]
    rest_shape = tuple(len(ax["nodes"]) for ax in rest)
    slices = list(np.ndindex(*rest_shape)) if rest else [()]
    fx, ux = display_unit(xs["unit"])
    fy, uy = display_unit(ys["unit"]) if ys else (1.0, "")
    nx, ny = len(xs["nodes"]), (len(ys["nodes"]) if ys else 1)

    # Classify every node.
    counts = {name: 0 for name in list(STATUS_NAMES.values()) + ["missing", "out_of_range", "other"]}
    nodes = []  # (slice number, x, y, category, cost, kind)
    for index, multi in enumerate(np.ndindex(*shape)):
        key = np.array([axes[d]["nodes"][multi[d]] for d in range(nd)])
        x = key[0] * fx
        y = key[1] * fy if ys else 0.0
        s = int(np.ravel_multi_index(multi[2:], rest_shape)) if rest else 0
        row = entries.get(index)
        cost = kind = None
        if row is None:
            out = limit is not None and float(np.linalg.norm(key)) > limit * (1.0 + 1e-9)
            category = "out_of_range" if out else "missing"
            counts[category] += 1
        else:
            status, cost, kind = row
            name = STATUS_NAMES.get(status, "other")
            counts[name] += 1
            category = "usable" if status in USABLE else {"not_solved": "missing", "other": "missing"}.get(name, name)
        nodes.append((s, x, y, category, cost, kind))

    costs = np.array([n[4] for n in nodes if n[3] == "usable" and n[4] is not None], dtype=float)
    costs = costs[np.isfinite(costs)]
    if costs.size:
        lo, hi = float(costs.min()), float(costs.max())
        if lo > 0 and hi > 10 * lo:
            norm = LogNorm(vmin=lo, vmax=hi)
        else:
            norm = Normalize(vmin=lo, vmax=hi if hi > lo else lo + max(abs(lo), 1.0) * 1e-6)
    else:
        norm = Normalize(vmin=0.0, vmax=1.0)
    cmap = plt.get_cmap("viridis")

    # Layout: one row up to 6 slices, else a near-square grid.
    n = len(slices)
    ncols = n if n <= 6 else math.ceil(math.sqrt(n))
    nrows = math.ceil(n / ncols)
    flat_y = ys is None or ny == 1  # a line of nodes: short panels, no equal aspect
    panel = 2.6 if flat_y else 3.4
    fig, grid = plt.subplots(nrows, ncols, figsize=(3.4 * ncols + 2.8, panel * nrows + 1.3),
                             squeeze=False, sharex=True, sharey=True)
    flat = grid.ravel()
    for ax in flat[n:]:
        ax.set_visible(False)
    # Marker area (points^2) from the node spacing on a ~230 pt wide panel.
    spacing = 230.0 / max(nx, ny, 1)
    size = float(np.clip((0.55 * spacing) ** 2, 6.0, 160.0))
    used_kinds = set()
    used_categories = set()
    has_nan_cost = False
    for s, sl in enumerate(slices):
        ax = flat[s]
        here = [nd_ for nd_ in nodes if nd_[0] == s]
        for category, style in STYLES.items():
            pts = [(x, y) for _, x, y, c, _, _ in here if c == category]
            if pts:
                used_categories.add(category)
                st = {k: v for k, v in style.items() if k != "label"}
                scale = {"out_of_range": 0.45, "infeasible": 0.8, "missing": 0.7}.get(category, 1.0)
                ax.scatter(*zip(*pts), s=size * scale, zorder=2, **st)
        usable = [n_ for n_ in here if n_[3] == "usable"]
        for kind in sorted({u[5] for u in usable}, key=lambda k: (k is None, k if k is not None else 0)):
            marker = KINDS.get(kind, OTHER_KIND)[0]
            used_kinds.add(kind if kind in KINDS else "other")
            pts = [u for u in usable if u[5] == kind]
            ok = [u for u in pts if u[4] is not None and math.isfinite(u[4])]
            bad = [u for u in pts if not (u[4] is not None and math.isfinite(u[4]))]
            if ok:
                ax.scatter([u[1] for u in ok], [u[2] for u in ok], c=[u[4] for u in ok], cmap=cmap, norm=norm,
                           marker=marker, s=size, edgecolors="black", linewidths=0.5, zorder=3)
            if bad:
                has_nan_cost = True
                ax.scatter([u[1] for u in bad], [u[2] for u in bad], marker=marker, s=size, facecolors="white",
                           edgecolors="black", linewidths=0.8, zorder=3)
        # The tumble limit in this slice.
        if limit is not None:
            r2 = limit ** 2 - sum(float(rest[d]["nodes"][i]) ** 2 for d, i in enumerate(sl))
            if r2 > 0:
                r = math.sqrt(r2)
                if ys:
                    t = np.linspace(0.0, 2.0 * math.pi, 361)
                    ax.plot(r * fx * np.cos(t), r * fy * np.sin(t), color="tab:red", lw=1.0, ls="--", zorder=1)
                else:
                    for v in (-r * fx, r * fx):
                        ax.axvline(v, color="tab:red", lw=1.0, ls="--", zorder=1)
        if rest:
            parts = []
            for d, i in enumerate(sl):
                f, u = display_unit(rest[d]["unit"])
                parts.append(f"{rest[d]['name']} = {rest[d]['nodes'][i] * f:.3g} {u}".rstrip())
            ax.set_title(", ".join(parts), fontsize=9)
        ax.grid(alpha=0.3, zorder=0)
        ax.tick_params(labelsize=8)
        if not ys:
            ax.set_yticks([])
        if not flat_y and ux == uy:
            ax.set_aspect("equal", adjustable="box")

    # Axis limits: the grid's extent (and the circle) with a margin.
    xv = xs["nodes"] * fx
    yv = ys["nodes"] * fy if ys else np.array([0.0])
    xlo, xhi, ylo, yhi = xv.min(), xv.max(), yv.min(), yv.max()
    if limit is not None:
        xlo, xhi = min(xlo, -limit * fx), max(xhi, limit * fx)
        if ys:
            ylo, yhi = min(ylo, -limit * fy), max(yhi, limit * fy)
    mx = 0.08 * (xhi - xlo) if xhi > xlo else 1.0
    my = 0.08 * (yhi - ylo) if yhi > ylo else 1.0
    flat[0].set_xlim(xlo - mx, xhi + mx)
    flat[0].set_ylim(ylo - my, yhi + my)
    for k in range(n):
        r, c = divmod(k, ncols)
        ax = flat[k]
        if r == nrows - 1 or k + ncols >= n:
            ax.set_xlabel(f"{xs['name']} ({ux})" if ux else xs["name"], fontsize=9)
            ax.xaxis.set_tick_params(labelbottom=True)
        if c == 0 and ys:
            ax.set_ylabel(f"{ys['name']} ({uy})" if uy else ys["name"], fontsize=9)

    # Legend and colour bar on the right.
    handles = []
    for kind in [-1, 0, 1, 2, 3, "other"]:
        if kind in used_kinds:
            marker, label = KINDS.get(kind, OTHER_KIND)
            handles.append(Line2D([], [], ls="none", marker=marker, mfc="0.6", mec="black", ms=7,
                                  label=f"usable: {label}"))
    if has_nan_cost:
        handles.append(Line2D([], [], ls="none", marker="o", mfc="white", mec="black", ms=7,
                              label="usable, cost NaN"))
    for category, style in STYLES.items():
        if category in used_categories:
            face = style.get("c", style.get("facecolors"))
            edge = style.get("c", style.get("edgecolors"))
            handles.append(Line2D([], [], ls="none", marker=style["marker"], mfc=face, mec=edge,
                                  mew=style.get("linewidths", 1.0), ms=7 if category != "out_of_range" else 9,
                                  label=style["label"]))
    if limit is not None:
        handles.append(Line2D([], [], color="tab:red", ls="--", lw=1.0,
                              label=f"tumble limit {limit * fx:.3g} {ux}".rstrip()))
    right = 1.0 - 2.6 / fig.get_figwidth()
    fig.subplots_adjust(left=0.5 / fig.get_figwidth() + 0.04, right=right - 0.01,
                        bottom=0.75 / fig.get_figheight(), top=1.0 - 0.95 / fig.get_figheight(),
                        wspace=0.12, hspace=0.28)
    if costs.size:
        cax = fig.add_axes([right + 0.1 / fig.get_figwidth() * 2.6, 0.52, 0.18 / fig.get_figwidth(), 0.36])
        cb = fig.colorbar(plt.cm.ScalarMappable(norm=norm, cmap=cmap), cax=cax)
        cb.set_label("cost" + (" (log)" if isinstance(norm, LogNorm) else ""), fontsize=9)
        if isinstance(norm, LogNorm):  # under a few decades the default log ticks label one value
            ticks = np.geomspace(norm.vmin, norm.vmax, 6)
            cb.set_ticks(ticks, labels=[f"{t:.3g}" for t in ticks])
            cb.ax.minorticks_off()
        cb.ax.tick_params(labelsize=8)
    if handles:
        fig.legend(handles=handles, loc="upper left", bbox_to_anchor=(right + 0.02, 0.47 if costs.size else 0.9),
                   fontsize=8, frameon=False, borderaxespad=0.0)

    usable_n = counts["optimal"] + counts["acceptable"]
    title = a.title if a.title is not None else os.path.basename(a.db)
    shape_text = " x ".join(str(k) for k in shape) if nd > 1 else f"{shape[0]}-node"
    fig.suptitle(f"{title}\n{shape_text} grid: {usable_n} of {total} nodes usable", fontsize=10)
    try:
        fig.savefig(a.out, dpi=110)
    except OSError as e:
        fail(f"{a.out}: cannot write: {e.strerror or e}")
    fields = " ".join(f"{k}={v}" for k, v in counts.items() if k != "other" or v)
    print(f"{a.out}: nodes={total} {fields}")


if __name__ == "__main__":
    main()
