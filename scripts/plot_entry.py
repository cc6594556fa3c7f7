#!/usr/bin/python3
"""Plot one planned maneuver of a tumblegrasp database as a PNG (compare the paper's Fig. 5).

Usage:
  scripts/plot_entry.py --db FILE [--index N | --key wx,wy,wz] [--tumblegrasp BINARY] [--rate HZ]
                        [--scenario YAML] --out PNG

The entry is replayed by `tumblegrasp db export --format json` (joints, base from momentum, Target
torque-free, EE twist, camera view of Eqs. 8-10); the limits come from the scenario stored in the
database. Panels: joint positions and rates with the planner's limits (URDF with
planner.position_margin / times velocity_fraction), the EE-to-G distance and the camera depth, the
FOV pitch against the band pitch_mid +- pitch_delta (Eq. 8), the pixel velocities v_x/z, v_y/z
against their bounds (Eqs. 9-10) and the EE speed. Eqs. 8-10 constrain the approach [0, t_f1]; the
other phases are drawn faded in those panels. Vertical lines mark t_f1 and t_f2.
When the scenario stored in the database has a `collision` section, one more panel: per pair group
(Target, bus, self) the closest pair's signed distance over time against the group's margin (dashed)
and half of it (dotted: the planner's re-check), the closest pair named at its minimum. Pairs allowed
near the grasp count before t_f1 only, as in the re-check. --scenario YAML takes the pairs and margins
from that file's `collision` section instead (`db export --scenario`: e.g. for an entry planned without).

--index N is the grid index; --key is the tumble-state key in rad/s (SI, as everywhere) and must be a
grid node of the database. Without either, the first usable entry is plotted.
The binary is --tumblegrasp, else $TUMBLEGRASP, else build/release/cli/tumblegrasp in the repository.

Exit codes: 0 written; 2 any error (missing database or binary, no such entry, unusable entry, key
not a grid node, export failed or lacks a field), with a message on stderr naming the file or field.
Needs only Debian's python3-numpy and python3-matplotlib (scripts/install-deps.sh).
"""

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
DEFAULT_BINARY = REPO / "build" / "release" / "cli" / "tumblegrasp"


class PlotError(Exception):
    """A user-facing error: printed as `plot_entry: <message>`, exit 2."""


def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--db", required=True, help="database file")
    sel = p.add_mutually_exclusive_group()
    sel.add_argument("--index", type=int, help="grid index of the entry")
    sel.add_argument("--key", help="tumble-state key, comma-separated, rad/s (a grid node)")
    p.add_argument("--tumblegrasp", help="the tumblegrasp binary (default: $TUMBLEGRASP, else %s)"
                   % DEFAULT_BINARY.relative_to(REPO))
    p.add_argument("--rate", type=float, default=20.0, help="sampling rate of the export in Hz (default 20)")
    p.add_argument("--scenario", help="scenario file whose collision section the distance panel reports "
                   "(default: the database's stored scenario, if it has one)")
    p.add_argument("--out", required=True, help="PNG file to write")
    # A key such as "-0.03,0,0" looks like an option to argparse: bind it to --key first.
    joined = []
    for a in argv:
        if joined and joined[-1] == "--key":
            joined[-1] = "--key=" + a
        else:
            joined.append(a)
    return p.parse_args(joined)


def find_binary(arg):
    if arg:
        path, origin = Path(arg), "--tumblegrasp"
    elif os.environ.get("TUMBLEGRASP"):
        path, origin = Path(os.environ["TUMBLEGRASP"]), "$TUMBLEGRASP"
    else:
        path, origin = DEFAULT_BINARY, "default"
    if not path.is_file() or not os.access(path, os.X_OK):
        raise PlotError("%s: no tumblegrasp executable (%s; build it with `cmake --build build/release "
                        "--target tumblegrasp`, or pass --tumblegrasp / set $TUMBLEGRASP)" % (path, origin))
    return path


def run_cli(binary, args):
    r = subprocess.run([str(binary)] + args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    return r.returncode, r.stdout, r.stderr.strip()


def field(obj, name, where):
    """obj[name], or a PlotError naming the missing field."""
    if not isinstance(obj, dict) or name not in obj:
        raise PlotError("%s: the export has no field '%s' (is the tumblegrasp binary older than this script?)"
                        % (where, name))
    return obj[name]


def parse_key(text):
    try:
        key = [float(v) for v in text.split(",")]
    except ValueError:
        raise PlotError("--key: expected comma-separated numbers in rad/s, got '%s'" % text)
    if not key or not all(math.isfinite(v) for v in key):
        raise PlotError("--key: expected finite numbers in rad/s, got '%s'" % text)
    return key


def grid_index_of_key(db, info, key):
    """Grid index of the node equal to `key` (row-major, last dimension fastest, as GridSpec::key)."""
    dims = field(field(info, "grid", db + " (db info)"), "dimensions", db + " (db info): grid")
    if len(key) != len(dims):
        raise PlotError("--key: the database's key has %d values (%s), got %d"
                        % (len(dims), ", ".join(d["name"] for d in dims), len(key)))
    index = 0
    for d, v in zip(dims, key):
        lo, hi, n = float(d["lower"]), float(d["upper"]), int(d["count"])
        step = (hi - lo) / (n - 1) if n > 1 else 0.0
        i = int(round((v - lo) / step)) if step > 0 else 0
        node = hi if i == n - 1 else lo + i * step
        tol = 1e-6 * step if step > 0 else 1e-12
        if i < 0 or i >= n or abs(v - node) > tol:
            raise PlotError("%s: no entry with key %s: %s = %.9g rad/s is not a node of the grid "
                            "(%d nodes from %.9g to %.9g)" % (db, ",".join("%.9g" % k for k in key),
                                                             d["name"], v, n, lo, hi))
        index = index * n + i
    return index


def export_entries(binary, db, indices, rate, tmp, scenario=None):
    out = os.path.join(tmp, "export.json")
    args = ["db", "export", db, "-o", out, "--format", "json", "--rate", repr(rate)]
    if scenario is not None:
        args += ["--scenario", scenario]
    if indices is not None:
        args += ["--grid-index", ",".join(str(i) for i in indices)]
    code, _, err = run_cli(binary, args)
    if code != 0:
        raise PlotError("%s: `tumblegrasp db export` failed (exit %d): %s" % (db, code, err))
    try:
        with open(out) as f:
            return json.load(f)
    except (OSError, ValueError) as e:
        raise PlotError("%s: cannot read the export: %s" % (out, e))


def select_entry(args, binary, tmp):
    db = args.db
    index = args.index
    if args.key is not None:
        code, out, err = run_cli(binary, ["db", "info", "--json", db])
        if code != 0:
            raise PlotError("%s: `tumblegrasp db info` failed (exit %d): %s" % (db, code, err))
        index = grid_index_of_key(db, json.loads(out), parse_key(args.key))
    if index is not None and index < 0:
        raise PlotError("%s: --index %d: grid indices are >= 0" % (db, index))
    export = export_entries(binary, db, None if index is None else [index], args.rate, tmp, args.scenario)
    entries = field(export, "entries", db)
    if index is None:
        usable = [e for e in entries if field(e, "samples", db + ": entry")]
        if not usable:
            raise PlotError("%s: no usable entry (every entry failed or the database is empty)" % db)
        entry = usable[0]
    else:
        if len(entries) != 1:
            raise PlotError("%s: the export of grid index %d has %d entries, expected 1" % (db, index, len(entries)))
        entry = entries[0]
        if not field(entry, "samples", "%s: entry %d" % (db, index)):
            raise PlotError("%s: entry %d (key %s) has status %s: not usable, there is no maneuver to plot"
                            % (db, index, fmt_key(entry.get("key")), entry.get("status")))
    return export, entry


def fmt_key(key):
    if not key:
        return "?"
    return "(" + ", ".join("%.4g" % k for k in key) + ")"


def to_arrays(entry, where):
    import numpy as np

    samples = entry["samples"]
    where = where + ": samples[]"
    first = samples[0]
    for name in ("t", "phase", "q", "qd", "ee_pose", "grasp_pose", "ee_twist", "camera"):
        field(first, name, where)
    for name in ("ee_pose", "grasp_pose"):
        field(first[name], "position", where + "." + name)
    for name in ("pitch", "depth", "pixel_vx", "pixel_vy"):
        field(first["camera"], name, where + ".camera")

    def num(v):
        return float("nan") if v is None else v  # the export writes null for non-finite values

    def column(name, getter):
        try:
            return np.array([getter(x) for x in samples], dtype=float)
        except (KeyError, TypeError, IndexError, ValueError):
            raise PlotError("%s.%s: missing or malformed in some sample" % (where, name))

    cols = {"t": column("t", lambda x: x["t"]),
            "q": column("q", lambda x: [num(v) for v in x["q"]]),
            "qd": column("qd", lambda x: [num(v) for v in x["qd"]]),
            "ee_pose": column("ee_pose", lambda x: x["ee_pose"]["position"]),
            "grasp_pose": column("grasp_pose", lambda x: x["grasp_pose"]["position"]),
            "ee_twist": column("ee_twist", lambda x: [num(v) for v in x["ee_twist"]])}
    for c in ("pitch", "depth", "pixel_vx", "pixel_vy"):
        cols["camera." + c] = column("camera." + c, lambda x, c=c: num(x["camera"][c]))
    return cols


GROUPS = (("target", "C0", "chaser vs Target"), ("bus", "C1", "arm vs bus"), ("self", "C2", "arm vs arm"))


def distance_arrays(entry, where):
    """The export's distance fields (db export on a scenario with a `collision` section), or None.

    Per group: the closest counted pair's signed distance at each sample (m), its name, the margin.
    """
    import numpy as np

    samples = entry["samples"]
    if "distances" not in samples[0]:
        return None
    where = where + ": samples[].distances"
    out = {}
    for g, _, _ in GROUPS:
        try:
            rows = [x["distances"][g] for x in samples]
            d = np.array([float("nan") if r["distance"] is None else r["distance"] for r in rows], dtype=float)
            pairs = [r["pair"] for r in rows]
            margin = float(rows[0]["margin"])
        except (KeyError, TypeError, ValueError):
            raise PlotError("%s.%s: missing or malformed in some sample (expected distance, pair, margin)"
                            % (where, g))
        out[g] = {"d": d, "pair": pairs, "margin": margin}
    return out


def plot_distances(ax, t, dist):
    """Closest signed distance per group against its margin (--) and half of it (:, the re-check's)."""
    import numpy as np

    lowest, notes = 0.0, []
    offsets = {"target": (6, 10), "bus": (6, -14), "self": (-60, -16)}  # keep near-equal minima apart
    for g, color, label in GROUPS:
        d, margin = dist[g]["d"], dist[g]["margin"]
        if not np.isfinite(d).any():
            continue
        ax.plot(t, d, color=color, lw=1.4, label="%s (%s)" % (g, label))
        ax.axhline(margin, color=color, lw=0.9, ls="--", alpha=0.8)
        ax.axhline(0.5 * margin, color=color, lw=0.9, ls=":", alpha=0.8)
        k = int(np.nanargmin(d))
        lowest = min(lowest, float(d[k]))
        ax.plot([t[k]], [d[k]], "o", color=color, ms=5)
        ax.annotate("%s %.3g cm" % (dist[g]["pair"][k], 100 * d[k]), (t[k], d[k]), xytext=offsets[g],
                    textcoords="offset points", fontsize=8, color=color,
                    bbox=dict(boxstyle="round,pad=0.2", fc="white", ec=color, alpha=0.8))
        notes.append("%s %.3g cm at %.3g s (margin %.3g cm)" % (g, 100 * d[k], t[k], 100 * margin))
    ax.axhline(0.0, color="k", lw=0.8)
    margins = [dist[g]["margin"] for g, _, _ in GROUPS]
    # The interesting range is near the margins; far-apart stretches are clipped.
    top = max(6.0 * max(margins), 0.3)
    finite = np.concatenate([dist[g]["d"][np.isfinite(dist[g]["d"])] for g, _, _ in GROUPS])
    if finite.size:
        top = min(top, 1.05 * float(finite.max()))
    ax.set_ylim(lowest - 0.1 * max(margins), max(top, 1.5 * max(margins)))
    ax.set_ylabel("signed distance (m)")
    ax.set_title("closest pair per group; -- margin, : half margin (re-check's); pairs allowed near the grasp "
                 "count before t_f1 only\nminimum: " + "; ".join(notes), fontsize=9)
    ax.legend(loc="upper right", fontsize=8)


def plot(export, entry, out_path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    db = export.get("database", "?")
    where = "%s: entry %s" % (db, entry.get("grid_index"))
    s = to_arrays(entry, where)
    limits = field(export, "limits", db)
    for name in ("q_min", "q_max", "qd_max", "q_min_urdf", "q_max_urdf", "pitch_mid", "pitch_delta",
                 "pixel_velocity_max_x", "pixel_velocity_max_y"):
        field(limits, name, db + ": limits")
    phases = field(entry, "phases", where)
    t_f1, t_f2, t_f3 = (float(field(phases, n, where + ": phases")) for n in ("t_f1", "t_f2", "t_f3"))
    names = export.get("joint_names") or ["q%d" % (j + 1) for j in range(s["q"].shape[1])]
    deg = 180.0 / math.pi
    t = s["t"]
    approach = t <= t_f1
    nj = s["q"].shape[1]
    colors = plt.get_cmap("tab10")(np.arange(nj) % 10)

    closest = distance_arrays(entry, where)
    if closest is None:
        fig, axes = plt.subplots(3, 2, figsize=(15, 12), sharex=True)
        (ax_q, ax_qd), (ax_d, ax_pitch), (ax_pix, ax_v) = axes
        all_axes = list(axes.flat)
    else:
        # One more row, both columns wide: the closest distance of each collision group.
        fig = plt.figure(figsize=(15, 16))
        grid = fig.add_gridspec(4, 2)
        ax_q = fig.add_subplot(grid[0, 0])
        ax_qd = fig.add_subplot(grid[0, 1], sharex=ax_q)
        ax_d = fig.add_subplot(grid[1, 0], sharex=ax_q)
        ax_pitch = fig.add_subplot(grid[1, 1], sharex=ax_q)
        ax_pix = fig.add_subplot(grid[2, 0], sharex=ax_q)
        ax_v = fig.add_subplot(grid[2, 1], sharex=ax_q)
        ax_c = fig.add_subplot(grid[3, :], sharex=ax_q)
        all_axes = [ax_q, ax_qd, ax_d, ax_pitch, ax_pix, ax_v, ax_c]

    def boundaries(ax):
        for tb in (t_f1, t_f2):
            ax.axvline(tb, color="0.3", lw=0.8, ls="--")
        ax.set_xlim(t[0], t[-1])
        ax.grid(True, lw=0.3, alpha=0.6)

    def faded(ax, y, color, label, lw=1.3):
        # Solid over the approach (where Eqs. 8-10 apply), faded afterwards.
        ax.plot(t[approach], y[approach], color=color, lw=lw, label=label)
        rest = t >= t_f1 - 1e-12
        if rest.any():
            first = max(int(np.argmax(rest)) - 1, 0)
            ax.plot(t[first:], y[first:], color=color, lw=lw, alpha=0.35)

    # Joint positions with the planner's limits (URDF minus position_margin) and the URDF limits.
    q_lo, q_hi = np.array(limits["q_min"], float), np.array(limits["q_max"], float)
    u_lo, u_hi = np.array(limits["q_min_urdf"], float), np.array(limits["q_max_urdf"], float)
    margin_q = []
    for j in range(nj):
        ax_q.plot(t, s["q"][:, j] * deg, color=colors[j], lw=1.4, label=names[j])
        ax_q.axhline(q_lo[j] * deg, color=colors[j], lw=0.8, ls="--", alpha=0.7)
        ax_q.axhline(q_hi[j] * deg, color=colors[j], lw=0.8, ls="--", alpha=0.7)
        ax_q.axhline(u_lo[j] * deg, color=colors[j], lw=0.6, ls=":", alpha=0.5)
        ax_q.axhline(u_hi[j] * deg, color=colors[j], lw=0.6, ls=":", alpha=0.5)
        margin_q.append(min(np.nanmin(s["q"][:, j] - q_lo[j]), np.nanmin(q_hi[j] - s["q"][:, j])))
    jq = int(np.argmin(margin_q))
    ax_q.set_ylabel("joint position (deg)")
    ax_q.set_title("joint positions; limits: -- planner (URDF -+ %.3g deg), : URDF; closest: %s %.3g deg inside"
                   % (float(limits.get("position_margin", 0.0)) * deg, names[jq], margin_q[jq] * deg), fontsize=9)
    ax_q.legend(loc="lower left", fontsize=7, ncol=4, framealpha=0.8)
    for x, label in ((0.5 * t_f1, "approach"), (0.5 * (t_f1 + t_f2), "tracking"), (t_f2 + 0.5 * t_f3, "rigidization")):
        ax_q.text(x, 0.97, label, transform=ax_q.get_xaxis_transform(), ha="center", va="top", fontsize=8,
                  bbox=dict(boxstyle="round,pad=0.2", fc="white", ec="0.7", alpha=0.8))

    # Joint rates with +-qd_max (URDF times velocity_fraction).
    qd_max = np.array(limits["qd_max"], float)
    use_qd = []
    for j in range(nj):
        ax_qd.plot(t, s["qd"][:, j] * deg, color=colors[j], lw=1.4, label=names[j])
        ax_qd.axhline(qd_max[j] * deg, color=colors[j], lw=0.8, ls="--", alpha=0.7)
        ax_qd.axhline(-qd_max[j] * deg, color=colors[j], lw=0.8, ls="--", alpha=0.7)
        use_qd.append(np.nanmax(np.abs(s["qd"][:, j])) / qd_max[j] if qd_max[j] > 0 else float("nan"))
    jv = int(np.nanargmax(use_qd)) if np.isfinite(use_qd).any() else 0
    ax_qd.set_ylabel("joint rate (deg/s)")
    ax_qd.legend(loc="lower left", fontsize=7, ncol=4, framealpha=0.8)
    ax_qd.set_title("joint rates; -- +-qd_max (URDF x %.3g); highest use: %s %.0f%%"
                    % (float(limits.get("velocity_fraction", 1.0)), names[jv], 100 * use_qd[jv]), fontsize=9)

    # EE-to-G distance and camera depth (log: the distance closes to ~0 at the grasp).
    dist = np.linalg.norm(s["grasp_pose"] - s["ee_pose"], axis=1)
    floor = 1e-4
    ax_d.semilogy(t, np.maximum(dist, floor), color="C0", lw=1.4, label="|p_G - p_E| (m)")
    depth = s["camera.depth"]
    behind = int(np.sum(~(depth > 0)))  # T's CoM behind the camera: not drawn on the log scale
    ax_d.semilogy(t, np.where(depth > 0, np.maximum(depth, floor), np.nan), color="C1", lw=1.2,
                  label="camera depth z of T's CoM in E (m)")
    ax_d.set_ylabel("m (log, floor %.0e)" % floor)
    ax_d.set_title("EE-to-G distance: %.3g m at t_f1, %.3g m at t_f2%s"
                   % (np.interp(t_f1, t, dist), np.interp(t_f2, t, dist),
                      "; depth <= 0 (not drawn) in %d of %d samples" % (behind, len(t)) if behind else ""),
                   fontsize=9)
    ax_d.legend(loc="lower left", fontsize=8)

    # FOV pitch against the Eq. 8 band over the approach.
    mid, delta = float(limits["pitch_mid"]), float(limits["pitch_delta"])
    pitch = s["camera.pitch"]
    ax_pitch.axhspan((mid - delta) * deg, (mid + delta) * deg, xmax=(t_f1 - t[0]) / (t[-1] - t[0]),
                     color="C2", alpha=0.15, label="Eq. 8 band %.3g +- %.3g deg" % (mid * deg, delta * deg))
    ax_pitch.axhline(mid * deg, color="C2", lw=0.8, ls="--")
    faded(ax_pitch, pitch * deg, "C0", "phi_e (ZYX pitch of R_TE)")
    worst_pitch = np.nanmax(np.abs(pitch[approach] - mid)) if approach.any() else float("nan")
    ax_pitch.set_ylabel("FOV pitch (deg)")
    ax_pitch.set_title("FOV pitch over the approach: max |phi_e - mid| = %.3g deg of %.3g"
                       % (worst_pitch * deg, delta * deg), fontsize=9)
    ax_pitch.legend(loc="best", fontsize=8)

    # Pixel velocities against +-bounds (Eqs. 9-10).
    bx, by = float(limits["pixel_velocity_max_x"]), float(limits["pixel_velocity_max_y"])
    vx, vy = s["camera.pixel_vx"], s["camera.pixel_vy"]
    faded(ax_pix, vx, "C0", "v_x / z")
    faded(ax_pix, vy, "C3", "v_y / z")
    for b, c in ((bx, "C0"), (by, "C3")):
        ax_pix.axhline(b, color=c, lw=0.9, ls="--")
        ax_pix.axhline(-b, color=c, lw=0.9, ls="--")
    appr = np.concatenate([np.abs(vx[approach]), np.abs(vy[approach])]) if approach.any() else np.array([0.0])
    appr = appr[np.isfinite(appr)]
    top = max(bx, by, float(appr.max()) if appr.size else 0.0)
    if top > 0:
        ax_pix.set_ylim(-1.3 * top, 1.3 * top)  # later phases (depth -> small) may be clipped
    ax_pix.set_ylabel("pixel velocity (1/s)")
    ax_pix.set_title("pixel velocities of T's CoM in E over the approach: max |v_x/z| %.3g (bound %.3g), "
                     "|v_y/z| %.3g (bound %.3g)" % (np.nanmax(np.abs(vx[approach])) if approach.any() else float("nan"),
                                                   bx, np.nanmax(np.abs(vy[approach])) if approach.any() else float("nan"),
                                                   by), fontsize=9)
    ax_pix.legend(loc="best", fontsize=8)
    ax_pix.set_xlabel("maneuver time t (s)")

    # EE speed from the exported twist [v_E; w_E] in I.
    tw = s["ee_twist"]
    ax_v.plot(t, np.linalg.norm(tw[:, :3], axis=1), color="C0", lw=1.4, label="|v_E| (m/s)")
    ax_v2 = ax_v.twinx()
    ax_v2.plot(t, np.linalg.norm(tw[:, 3:], axis=1) * deg, color="C1", lw=1.2, label="|w_E| (deg/s)")
    ax_v.set_ylabel("|v_E| (m/s)", color="C0")
    ax_v2.set_ylabel("|w_E| (deg/s)", color="C1")
    ax_v.set_title("end-effector speed (twist in I)", fontsize=9)
    ax_v.set_xlabel("maneuver time t (s)")

    if closest is not None:
        plot_distances(ax_c, t, closest)
        ax_pix.set_xlabel("")
        ax_v.set_xlabel("")
        ax_c.set_xlabel("maneuver time t (s)")

    for ax in all_axes:
        boundaries(ax)

    key = entry.get("key") or []
    key_names = export.get("key_names") or []
    cost = entry.get("cost")
    fig.suptitle("%s: grid index %s, key %s rad/s = %s deg/s, %s, cost %s, rate %g Hz"
                 % (os.path.basename(str(db)), entry.get("grid_index"),
                    fmt_key(key) if not key_names else "(" + ", ".join(
                        "%s %.4g" % (n, k) for n, k in zip(key_names, key)) + ")",
                    fmt_key([k * deg for k in key]), entry.get("status"),
                    "-" if cost is None else "%.5g" % cost, float(export.get("rate_hz", float("nan")))),
                 fontsize=11)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    out_dir = os.path.dirname(os.path.abspath(out_path))
    os.makedirs(out_dir, exist_ok=True)
    tmp = out_path + ".tmp.png"
    try:
        fig.savefig(tmp, dpi=100)
        os.replace(tmp, out_path)
    except OSError as e:
        raise PlotError("%s: cannot write: %s" % (out_path, e))
    finally:
        plt.close(fig)
        if os.path.exists(tmp):
            os.remove(tmp)


def main(argv):
    args = parse_args(argv)
    try:
        if not (args.rate > 0 and math.isfinite(args.rate)):
            raise PlotError("--rate: expected a positive rate in Hz, got %g" % args.rate)
        if not os.path.isfile(args.db):
            raise PlotError("%s: no such database file" % args.db)
        binary = find_binary(args.tumblegrasp)
        with tempfile.TemporaryDirectory(prefix="plot_entry-") as tmp:
            export, entry = select_entry(args, binary, tmp)
        plot(export, entry, args.out)
    except PlotError as e:
        print("plot_entry: %s" % e, file=sys.stderr)
        return 2
    print("%s: entry %s (key %s, %s) plotted" % (args.out, entry.get("grid_index"), fmt_key(entry.get("key")),
                                                 entry.get("status")), file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
