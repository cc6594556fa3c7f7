"""tumblegrasp: look-up databases of planned maneuvers for grasping a tumbling satellite.

The C++ core (extension ``tumblegrasp._core``) with numpy in and out. Units are SI, angles in
rad; poses are position (m) + quaternion ``[w, x, y, z]`` (``*_wxyz``) of a body in the inertial
frame I; twists are ``[v; w]``. Keys are the Target's body angular velocity at t = 0 in T (rad/s).
Maneuver time t is seconds from the start of the approach. See docs/python.md.

    >>> import tumblegrasp as tg
    >>> e = tg.Database("out/demo/grid.db").lookup([0.004, 0.009, 0.0])
    >>> s = e.sample([0.0, 10.0])        # dict of arrays: q, qd, base/ee/target/grasp poses, ...
"""
from ._core import (Database, Entry, Error, Rigidization, Scenario, code_version, monte_carlo, plan_one,
                    simulate)

#: Names of Entry.sample()["phase"] codes 0, 1, 2 (simulate's record adds 0 = observation before them).
PHASES = ("approach", "tracking", "rigidization")

__all__ = ["Database", "Entry", "Error", "Rigidization", "Scenario", "code_version", "monte_carlo", "plan_one",
           "simulate", "PHASES"]
