#!/usr/bin/python3
"""Paper-like figures of one closed-loop run (tumblegrasp simulate --out DIR).

Writes DIR/run.png with: joint position error q - q_ref (the paper's Fig. 6), the position error
norms of vision and EKF against the truth with the chi-square statistic of each frame (Fig. 8),
the EKF's angular velocity estimate against the truth (Fig. 9), and the end-effector error against
G composed with the entry's reference.

Usage: scripts/plot_run.py DIR [--out FILE]   (/usr/bin/python3 with Debian's numpy and matplotlib)
"""
import argparse
import csv
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def load(directory):
    with open(os.path.join(directory, "record.csv"), newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        sys.exit(f"{directory}/record.csv has no rows")
    cols = {k: np.array([float(r[k]) if r[k] not in ("", "nan") else math.nan for r in rows]) for k in rows[0]}
    with open(os.path.join(directory, "summary.json")) as f:
        summary = json.load(f)
    return cols, summary


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("dir")
    ap.add_argument("--out", default=None)
    a = ap.parse_args()
    c, s = load(a.dir)
    t = c["t"]
    n = sum(1 for k in c if k.startswith("q_ref"))
    fig, ax = plt.subplots(4, 1, figsize=(9, 13), sharex=True)
    for i in range(1, n + 1):
        ax[0].plot(t, np.degrees(c[f"q{i}"] - c[f"q_ref{i}"]), label=f"joint {i}", lw=0.8)
    ax[0].set_ylabel("q - q_ref (deg)")
    ax[0].set_title("Joint position error (cf. Fig. 6)")
    ax[0].legend(ncol=4, fontsize=7)
    ax[1].semilogy(t, c["vision_position_error"], ".", ms=2, label="vision |dr| (latest frame)")
    ax[1].semilogy(t, c["ekf_position_error"], lw=0.8, label="EKF |dr| of G")
    ax[1].set_ylabel("position error (m)")
    ax1b = ax[1].twinx()
    ax1b.plot(t, c["chi2"], "r.", ms=1.5, alpha=0.5, label="chi2 (d^2)")
    ax1b.set_ylabel("chi2 of the frame", color="r")
    ax[1].set_title("Vision and EKF against the truth (cf. Fig. 8)")
    ax[1].legend(fontsize=7, loc="upper left")
    for k, name in enumerate("xyz"):
        ax[2].plot(t, np.degrees(c[f"omega_{name}"]), f"C{k}-", lw=1.2, label=f"true w_{name}")
        ax[2].plot(t, np.degrees(c[f"omega_est_{name}"]), f"C{k}--", lw=0.8, label=f"EKF w_{name}")
    ax[2].set_ylabel("omega_T (deg/s)")
    ax[2].set_title("Target angular velocity estimate (cf. Fig. 9)")
    ax[2].legend(ncol=3, fontsize=7)
    ax[3].semilogy(t, np.maximum(c["ee_error_position"], 1e-9), label="|p_E - p_E,des| (m)")
    ax[3].semilogy(t, np.maximum(np.degrees(c["ee_error_angle"]), 1e-9), label="angle (deg)")
    ax[3].set_ylabel("E vs G * H_ge,ref")
    ax[3].set_xlabel("maneuver time (s)")
    ax[3].legend(fontsize=7)
    status = "success" if s.get("success") else "failure: " + s.get("failure", "")
    fig.suptitle(f"tumblegrasp simulate: {status}", fontsize=10)
    for axis in ax:
        axis.grid(alpha=0.3)
    fig.tight_layout()
    out = a.out or os.path.join(a.dir, "run.png")
    fig.savefig(out, dpi=110)
    print(out)


if __name__ == "__main__":
    main()
