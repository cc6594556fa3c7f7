#!/usr/bin/env python3
"""Timings of the tumblegrasp Python module (run by hand, not a test; docs/python.md).

Usage: PYTHONPATH=<build>/python bench_python.py DB [--key wx,wy,wz] [--repeat R]
Prints, each as the best and the median of 20 R batches (see timed()):
  - Database.lookup(key) per call (us), key a Python list;
  - Entry.sample(t) for an array of 1000 times spread over the maneuver, per call (ms), the
    entry's replay already built;
  - the first Entry.sample() of a freshly opened database, which builds the replay (ms);
  - Entry.synthesize(q0m, qd0m) (Eq. 16 with its limit check) per call (us)."""
import argparse
import statistics
import sys
import time

import numpy as np

import tumblegrasp as tg


def timed(fn, batch, batches):
    """Seconds per call: (best, median) over `batches` batches of `batch` calls each. Short batches
    and the best one keep the figure of a CPU the process had to itself on a shared machine; the
    median shows what the sharing costs."""
    runs = []
    for _ in range(batches):
        t0 = time.perf_counter()
        for _ in range(batch):
            fn()
        runs.append((time.perf_counter() - t0) / batch)
    return min(runs), statistics.median(runs)


def main(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("db")
    p.add_argument("--key", default="0.004,0.009,0")
    p.add_argument("--repeat", type=int, default=7)
    a = p.parse_args(argv)
    key = [float(v) for v in a.key.split(",")]
    first = []
    for _ in range(3):
        t0 = time.perf_counter()
        tg.Database(a.db).lookup(key).sample(0.0)
        first.append(time.perf_counter() - t0)
    db = tg.Database(a.db)
    e = db.lookup(key)
    times = np.linspace(0.0, e.duration, 1000)
    e.sample(times)  # builds the replay
    lookup = timed(lambda: db.lookup(key), 1000, 20 * a.repeat)
    sample = timed(lambda: e.sample(times), 1, 20 * a.repeat)
    plan = e.rigidization_plan
    q0, qd0 = plan["q_start"] + 0.001, plan["qd_start"]
    synth = timed(lambda: e.synthesize(q0, qd0), 10, 20 * a.repeat)
    print(f"database {a.db}, key {key} -> entry {e.grid_index} ({e.status}); {tg.code_version}")
    print(f"lookup:                {lookup[0] * 1e6:8.3f} us best, {lookup[1] * 1e6:8.3f} us median per call")
    print(f"sample 1000 times:     {sample[0] * 1e3:8.3f} ms best, {sample[1] * 1e3:8.3f} ms median per call")
    print(f"open + first sample:   {min(first) * 1e3:8.1f} ms best of 3 (builds the replay)")
    print(f"synthesize (Eq. 16):   {synth[0] * 1e6:8.3f} us best, {synth[1] * 1e6:8.3f} us median per call")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
