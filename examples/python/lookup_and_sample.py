#!/usr/bin/env python3
"""Look up the entry for a tumble state, sample its maneuver, and synthesize the rigidization
(Eq. 16) from a measured joint state, with the tumblegrasp Python module.

Usage: PYTHONPATH=<build>/python lookup_and_sample.py DB [wx,wy,wz]   (key in rad/s, default 0,0,0)
Prints the entry, q (rad) at t = 0 and 10 s, E's position (m, in I) at the grasp t_f2, and the
synthesized trajectory's limit check for a measured state 0.5 deg off the plan in every joint."""
import sys

import numpy as np

import tumblegrasp as tg


def main(argv):
    if len(argv) not in (2, 3):
        print(__doc__, file=sys.stderr)
        return 2
    key = [float(v) for v in argv[2].split(",")] if len(argv) == 3 else [0.0, 0.0, 0.0]
    db = tg.Database(argv[1])
    e = db.lookup(key)
    print(f"entry {e.grid_index}: {e.status}, cost {e.cost:.6g}, distance {e.distance:.3g} ({e.lookup_result})")
    np.set_printoptions(precision=6, suppress=True, linewidth=120)
    s = e.sample([0.0, 10.0])
    print("q(0 s)  =", s["q"][0])
    print("q(10 s) =", s["q"][1])
    t_f2 = e.phases["t_f2"]
    print(f"E at t_f2 = {t_f2:g} s:", e.sample(t_f2)["ee_position"])
    plan = e.rigidization_plan
    rig = e.synthesize(plan["q_start"] + np.radians(0.5), plan["qd_start"], t_ri=t_f2)
    end = rig.evaluate(rig.t_end)
    print(f"rigidization from the measured state: {rig.result}, {rig.limit_check()['violations']} limit violations, "
          f"ends at rest (max |qd| {np.abs(end['qd']).max():.1e} rad/s)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
