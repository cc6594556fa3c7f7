#!/usr/bin/python3
"""Wrist-centre reach of the default scenario's grasps, per tumble state (Debian python3 + numpy).

For each tumble key of the planner's acceptance set (rest; 1 and 2 deg/s about x, y, z of T and the
skew axes (1,1,1), (1,-2,0.5)) the Target is propagated torque-free (Euler's equations, RK4, 0.05 s)
and the distance from the arm's shoulder S to the wrist centre W is reported over the tracking phase
[t_f1, t_f2] = [15, 18.5] s: W = G - (0.2455 m + s) z_G with the standoff s closing from 0.10 m to 0
over the 2 s of homing. The iiwa's upper arm and forearm (0.40 m each) reach |S - W| in about
[0.40, 0.80] m (joint 4 at 120 deg and straight), less the position margin and away from the elbow
singularity, so a key whose wrist leaves about [0.42, 0.78] m is out of reach with the base held
(the base's reaction moves S by a few centimetres).

Usage: scripts/wrist_reach.py [--position x,y,z] [--pitch-deg P] [--search]
  --position: Target CoM in I at t = 0 (m), default the scenario's 2.0,0,0.8
  --pitch-deg: R_IT = Ry(P), default the scenario's 55
  --search: instead, over Target positions x in [1.6, 2.3], z in [0.2, 1.0] (0.1 m steps, y = 0) and
            pitches 40..100 deg (10 deg steps), the placements whose wrist range over 60 evenly
            spread tumble axes at 2 deg/s keeps the largest margin inside [0.42, 0.78] m (about 2 min)
The Target's inertia and grasp frame are read from models/target.urdf; S = (1.1405, 0, 0) m is the
origin of iiwa_joint_2 in I with the bus at identity (models/README.md, "Reachability").
"""
import argparse
import math
import os
import sys
import xml.etree.ElementTree as ET

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
SHOULDER = np.array([1.1405, 0.0, 0.0])
WRIST_TO_E = 0.2455  # m, joint 6 axis to the gripper tip (models/README.md)
STANDOFF, HOMING, T_F1, T_F2 = 0.10, 2.0, 15.0, 18.5


def ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rpy(r, p, y):
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry(p) @ rx


def so3_exp(w):
    th = np.linalg.norm(w)
    k = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    if th < 1e-12:
        return np.eye(3) + k
    k /= th
    return np.eye(3) + math.sin(th) * k + (1 - math.cos(th)) * k @ k


def load_target():
    root = ET.parse(os.path.join(HERE, "..", "models", "target.urdf")).getroot()
    inertia = root.find("./link[@name='target']/inertial/inertia").attrib
    I = np.diag([float(inertia[k]) for k in ("ixx", "iyy", "izz")])
    origin = root.find("./joint[@name='target_to_grasp']/origin").attrib
    p_tg = np.array([float(v) for v in origin["xyz"].split()])
    R_tg = rpy(*[float(v) for v in origin["rpy"].split()])
    return I, p_tg, R_tg


def wrist_range(I, p_tg, R_tg, pos, R0, w0, h=0.05):
    R, w, t, d = R0.copy(), w0.copy(), 0.0, []
    f = lambda w: np.linalg.solve(I, -np.cross(w, I @ w))
    while t <= T_F2 + 1e-9:
        if t >= T_F1 - 1e-9:
            G, z = pos + R @ p_tg, (R @ R_tg)[:, 2]
            s = STANDOFF * max(0.0, 1.0 - (t - T_F1) / HOMING)
            d.append(np.linalg.norm(G - (WRIST_TO_E + s) * z - SHOULDER))
        k1 = f(w); k2 = f(w + h / 2 * k1); k3 = f(w + h / 2 * k2); k4 = f(w + h * k3)
        R = R @ so3_exp(h * (w + h / 2 * k1))
        w = w + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        t += h
    return min(d), max(d)


def fibonacci_axes(n):
    g = math.pi * (3 - math.sqrt(5))
    for i in range(n):
        y = 1 - 2 * (i + 0.5) / n
        r = math.sqrt(1 - y * y)
        yield np.array([r * math.cos(g * i), y, r * math.sin(g * i)])


def search(I, p_tg, R_tg):
    found = []
    for x in np.arange(1.6, 2.31, 0.1):
        for z in np.arange(0.2, 1.01, 0.1):
            for pitch in range(40, 101, 10):
                pos, R0 = np.array([x, 0.0, z]), ry(math.radians(pitch))
                lo, hi = 1e9, 0.0
                for a in fibonacci_axes(60):
                    l, h = wrist_range(I, p_tg, R_tg, pos, R0, math.radians(2.0) * a, h=0.5)
                    lo, hi = min(lo, l), max(hi, h)
                found.append((min(lo - 0.42, 0.78 - hi), x, z, pitch, lo, hi))
    found.sort(reverse=True)
    print(f"{'margin (m)':>10} {'position (m)':>18} {'pitch':>5}  |S-W| over all axes (m)")
    for m, x, z, pitch, lo, hi in found[:10]:
        print(f"{m:10.3f} {x:8.2f},0,{z:.2f} {pitch:5d}  [{lo:.3f}, {hi:.3f}]")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--position", default="2.0,0,0.8")
    ap.add_argument("--pitch-deg", type=float, default=55.0)
    ap.add_argument("--search", action="store_true")
    a = ap.parse_args()
    if a.search:
        search(*load_target())
        return
    try:
        pos = np.array([float(v) for v in a.position.split(",")])
        assert pos.shape == (3,) and np.all(np.isfinite(pos))
    except (ValueError, AssertionError):
        sys.exit(f"wrist_reach.py: --position '{a.position}': expected three finite numbers x,y,z")
    I, p_tg, R_tg = load_target()
    R0 = ry(math.radians(a.pitch_deg))
    axes = {"x": (1, 0, 0), "y": (0, 1, 0), "z": (0, 0, 1), "s111": (1, 1, 1), "s1m21": (1, -2, 0.5)}
    keys = [("rest", np.zeros(3))]
    for rate in (1, 2):
        for name, ax in axes.items():
            v = np.array(ax, float)
            keys.append((f"{rate}deg_{name}", math.radians(rate) * v / np.linalg.norm(v)))
    print(f"{'key':12} |S-W| over [t_f1, t_f2] (m)")
    for name, w in keys:
        lo, hi = wrist_range(I, p_tg, R_tg, pos, R0, w)
        flag = "" if 0.42 <= lo and hi <= 0.78 else "   outside [0.42, 0.78]"
        print(f"{name:12} [{lo:.3f}, {hi:.3f}]{flag}")


if __name__ == "__main__":
    main()
