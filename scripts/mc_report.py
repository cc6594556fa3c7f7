#!/usr/bin/python3
"""Tables of one or more Monte Carlo records (`tumblegrasp simulate --random N --out DIR` writes
DIR/monte_carlo.json), in Markdown on stdout: the runs that grasped and came to rest with their 95%
Wilson interval, the failures by kind, and the success by tumble rate, by the distance of the true
tumble state from the node that was flown, and by the closest approach of a joint to its limit in
tracking (docs/control.md, "Rigidization near a limit"). Several files are pooled (e.g. two seeds).

Usage: scripts/mc_report.py MONTE_CARLO.json [MORE.json ...]
       scripts/mc_report.py --compare BEFORE.json AFTER.json
The second form lists, for two records of the same draws (the same seed and run count, e.g. two
controller settings), the runs that fail in only one of them.
"""
import json
import math
import sys
from collections import Counter

DEG = math.pi / 180.0

RATE_BINS = [(0.0, 1.0), (1.0, 1.5), (1.5, 1.75), (1.75, 2.0), (2.0, math.inf)]
DISTANCE_BINS = [(0.0, 0.25), (0.25, 0.5), (0.5, 1.0), (1.0, math.inf)]
MARGIN_BINS = [(-math.inf, 1.5), (1.5, 3.0), (3.0, 6.0), (6.0, 10.0), (10.0, math.inf)]


def wilson(k, n, z=1.96):
    if n == 0:
        return 0.0, 0.0
    p = k / n
    d = 1.0 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return max(0.0, c - h), min(1.0, c + h)


def norm(v):
    return math.sqrt(sum(x * x for x in v))


def label(lo, hi, unit):
    if lo == -math.inf:
        return f"below {hi:g} {unit}"
    if hi == math.inf:
        return f"{lo:g} {unit} and more"
    return f"{lo:g}-{hi:g} {unit}"


def load(paths):
    runs = []
    for p in paths:
        try:
            with open(p) as f:
                d = json.load(f)
        except (OSError, ValueError) as e:
            sys.exit(f"mc_report.py: {p}: {e}")
        if not isinstance(d, dict) or not isinstance(d.get("details"), list):
            sys.exit(f"mc_report.py: {p}: expected a monte_carlo.json object with a 'details' list")
        for i, r in enumerate(d["details"]):
            for field in ("success", "key_rad_s"):
                if field not in r:
                    sys.exit(f"mc_report.py: {p}: details[{i}] has no '{field}'")
            runs.append(r)
    return runs


def tracking_margin_deg(r):
    m = (r.get("joint_limit_margins") or {}).get("tracking")
    return None if not m else m["margin_rad"] / DEG


def node_distance_deg_s(r):
    sel = r.get("key_selected_rad_s")
    if not sel:
        return None
    return norm([a - b for a, b in zip(r["key_rad_s"], sel)]) / DEG


def binned(runs, value, bins, unit, title):
    print(f"| {title} | runs | grasped and at rest | failures |")
    print("|---|---|---|---|")
    def known(r):
        v = value(r)
        return v is not None and math.isfinite(v)

    rest = [r for r in runs if not known(r)]
    for lo, hi in bins:
        sel = [r for r in runs if known(r) and lo <= value(r) < hi]
        if sel:
            row(label(lo, hi, unit), sel)
    if rest:
        row("not reached or not finite", rest)
    print()


def row(name, sel):
    ok = sum(1 for r in sel if r["success"])
    kinds = Counter(r.get("failure", "") for r in sel if not r["success"])
    text = ", ".join(f"{k} {v}" for k, v in sorted(kinds.items()))
    print(f"| {name} | {len(sel)} | {ok} | {text} |")


def compare(before_path, after_path):
    before, after = load([before_path]), load([after_path])
    if len(before) != len(after) or any(a.get("key_rad_s") != b.get("key_rad_s") for a, b in zip(before, after)):
        sys.exit(f"mc_report.py: {before_path} and {after_path} do not hold the same draws (seed and run count)")

    def failing(runs):
        return {r.get("index", i): r.get("failure", "") for i, r in enumerate(runs) if not r["success"]}

    b, a = failing(before), failing(after)
    print(f"{len(b)} runs fail in {before_path}, {len(a)} in {after_path}")
    for name, only in (("only in " + before_path, {i: b[i] for i in b if i not in a}),
                       ("only in " + after_path, {i: a[i] for i in a if i not in b})):
        text = ", ".join(f"{i} ({k})" for i, k in sorted(only.items()))
        print(f"fail {name}: {len(only)}" + (f": {text}" if text else ""))
    return 0


def main(argv):
    if len(argv) < 2 or argv[1] in ("-h", "--help"):
        print(__doc__.strip(), file=sys.stdout if len(argv) >= 2 else sys.stderr)
        return 0 if len(argv) >= 2 else 64
    if argv[1] == "--compare":
        if len(argv) != 4:
            print("mc_report.py: --compare takes two monte_carlo.json files", file=sys.stderr)
            return 64
        return compare(argv[2], argv[3])
    runs = load(argv[1:])
    n = len(runs)
    ok = sum(1 for r in runs if r["success"])
    lo, hi = wilson(ok, n)
    print(f"{ok} of {n} runs grasped and ended at rest ({100.0 * ok / max(n, 1):.1f}%, 95% Wilson interval "
          f"{100 * lo:.1f}-{100 * hi:.1f}%)")
    kinds = Counter(r.get("failure", "") for r in runs if not r["success"])
    if kinds:
        print("failures: " + ", ".join(f"{k} {v}" for k, v in sorted(kinds.items())))
    refine = Counter((r.get("refine") or "").split(":")[0] for r in runs if r.get("refine"))
    if refine:
        print("refinement: " + ", ".join(f"{k} {v}" for k, v in sorted(refine.items())))
    print()
    binned(runs, lambda r: norm(r["key_rad_s"]) / DEG, RATE_BINS, "deg/s", "tumble rate")
    binned(runs, node_distance_deg_s, DISTANCE_BINS, "deg/s", "distance from the node flown")
    binned(runs, tracking_margin_deg, MARGIN_BINS, "deg", "closest joint to a limit in tracking")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
