#!/usr/bin/python3
"""Write docs/performance.md from Google Benchmark JSON files.

Usage:
  scripts/perf_report.py [--out PAGE] [--command CMD] [--note TEXT] [--about NAME=TEXT ...]
                        [--by-hand NAME=COMMAND ...] JSON...

Each JSON file is the output of one benchmark program run with
`--benchmark_out=FILE --benchmark_out_format=json`. The page gets one table per program, in the
order given: a row per benchmark (for repeated runs the median aggregate, with the repetitions and
the coefficient of variation of the CPU time), the benchmark's label if it sets one, wall and CPU
time per iteration in the program's unit, the iteration count (of a single run; "-" for a median)
and every user counter of the program. The page is headed by the git
commit of the repository (`git rev-parse HEAD`, "-dirty" when tracked files differ), the date of the
run, the machine as the JSON's context describes it (host name, CPU count, MHz, caches, the
benchmark library's build type, load average) and the command that reproduces the page (--command).
A file FILE.cmd next to a JSON file, when present, holds the command line that produced it (one
line), printed above its table; otherwise the context's executable is.
--about NAME=TEXT says what program NAME measures (printed above its table). --note adds a sentence under the heading (perf_report.sh --quick says the figures are not fit to
publish). --by-hand lists the benchmarks left out of the page because they take minutes, each with the
command that runs it.

--out PAGE: where to write (default docs/performance.md in the repository; "-" for stdout).
Exit codes: 0 written; 2 bad arguments, a missing or unreadable JSON file, or one without a
"benchmarks" list (the message names the file).
Standard library only (/usr/bin/python3).
"""

import argparse
import json
import os
import subprocess
import sys
import time

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# Fields of a benchmark record that are not user counters.
STANDARD = {
    "name", "family_index", "per_family_instance_index", "run_name", "run_type", "repetitions",
    "repetition_index", "threads", "iterations", "real_time", "cpu_time", "time_unit",
    "aggregate_name", "aggregate_unit", "label", "error_occurred", "error_message",
}


def fail(message):
    print("perf_report.py: error: " + message, file=sys.stderr)
    sys.exit(2)


def git(*args):
    try:
        return subprocess.run(["git", "-C", REPO, *args], check=True, capture_output=True,
                              text=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None


def commit():
    rev = git("rev-parse", "HEAD")
    if not rev:
        return "unknown (not a git checkout)"
    if git("status", "--porcelain", "--untracked-files=no"):
        rev += "-dirty"
    subject = git("log", "-1", "--format=%s", "HEAD") or ""
    if len(subject) > 72:
        subject = subject[:69] + "..."
    return "`%s` (%s)" % (rev, subject) if subject else "`%s`" % rev


def number(value):
    """A counter or time: 4 significant digits, no exponent for ordinary magnitudes."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return str(value)
    if value == 0:
        return "0"
    if float(value).is_integer() and abs(value) < 1e12:
        return "%d" % value
    if 1e-3 <= abs(value) < 1e7:
        digits = max(0, 3 - int(_floor_log10(abs(value))))
        return "%.*f" % (digits, value)
    return "%.3e" % value


def _floor_log10(x):
    n = 0
    while x >= 10:
        x /= 10
        n += 1
    while x < 1:
        x *= 10
        n -= 1
    return n


def size(nbytes):
    for unit, scale in (("MiB", 1 << 20), ("KiB", 1 << 10)):
        if nbytes >= scale and nbytes % scale == 0:
            return "%d %s" % (nbytes // scale, unit)
    return "%d B" % nbytes


def machine(context):
    caches = []
    for c in context.get("caches", []):
        kind = {"Data": "d", "Instruction": "i", "Unified": ""}.get(c.get("type"), "")
        shared = c.get("num_sharing", 0)
        caches.append("L%s%s %s%s" % (c.get("level", "?"), kind, size(int(c.get("size", 0))),
                                       " (shared by %d)" % shared if shared > 1 else ""))
    load = context.get("load_avg")
    parts = [
        "host `%s`" % context.get("host_name", "?"),
        "%s CPUs at %s MHz" % (context.get("num_cpus", "?"), context.get("mhz_per_cpu", "?")),
        "CPU frequency scaling %s" % ("on" if context.get("cpu_scaling_enabled") else "off"),
        "caches " + (", ".join(caches) if caches else "not reported"),
        "benchmark library built as %s" % context.get("library_build_type", "?"),
    ]
    if load:
        parts.append("load average %s at the start" % " / ".join("%.2f" % x for x in load))
    return "; ".join(parts)


def load(path):
    try:
        with open(path, encoding="utf-8") as f:
            data = json.load(f)
    except OSError as e:
        fail("%s: %s" % (path, e.strerror))
    except ValueError as e:
        fail("%s: not JSON (%s)" % (path, e))
    if not isinstance(data, dict) or not isinstance(data.get("benchmarks"), list):
        fail("%s: no \"benchmarks\" list (not a --benchmark_out_format=json file)" % path)
    return data


def rows(benchmarks):
    """The rows of one program's table: the median aggregate of a repeated benchmark, else each run."""
    aggregated = {b.get("run_name") for b in benchmarks if b.get("run_type") == "aggregate"}
    cv = {b.get("run_name"): b.get("cpu_time") for b in benchmarks
          if b.get("run_type") == "aggregate" and b.get("aggregate_name") == "cv"}
    out = []
    for b in benchmarks:
        name = b.get("run_name", b.get("name"))
        if name in aggregated:
            if b.get("run_type") == "aggregate" and b.get("aggregate_name") == "median":
                out.append((name, b, b.get("repetitions"), cv.get(name)))
        else:
            out.append((b.get("name"), b, None, None))
    return out


def table(data):
    records = rows(data["benchmarks"])
    counters = []
    for _, b, _, _ in records:
        for k, v in b.items():
            if k not in STANDARD and isinstance(v, (int, float)) and k not in counters:
                counters.append(k)
    repeated = any(reps for _, _, reps, _ in records)
    labelled = any(b.get("label") for _, b, _, _ in records)
    head = ["benchmark"] + (["label"] if labelled else []) + ["wall time", "CPU time", "iterations"]
    if repeated:
        head += ["repetitions", "CPU time CV"]
    head += counters
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for name, b, reps, cv in records:
        unit = b.get("time_unit", "ns")
        label = [str(b.get("label", ""))] if labelled else []
        if b.get("error_occurred"):
            cells = ["`%s`" % name] + label + ["error: " + str(b.get("error_message", "")), "", ""]
            cells += ["", ""] if repeated else []
            cells += [""] * len(counters)
        else:
            cells = ["`%s`" % name] + label + ["%s %s" % (number(b.get("real_time", 0)), unit),
                     "%s %s" % (number(b.get("cpu_time", 0)), unit),
                     # an aggregate's "iterations" is its repetition count, not the iterations timed
                     "-" if reps else number(b.get("iterations", 0))]
            if repeated:
                cells += [number(reps) if reps else "1",
                          "%.1f%%" % (100 * cv) if isinstance(cv, (int, float)) else ""]
            cells += [number(b[c]) if c in b else "" for c in counters]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("json", nargs="+", help="Google Benchmark JSON files, one per program")
    parser.add_argument("--out", default=os.path.join(REPO, "docs", "performance.md"))
    parser.add_argument("--command", default="scripts/perf_report.sh",
                        help="the command that reproduces the whole page")
    parser.add_argument("--note", default="", help="a sentence printed under the page's heading")
    parser.add_argument("--about", action="append", default=[], metavar="NAME=TEXT",
                        help="what program NAME measures, printed above its table")
    parser.add_argument("--by-hand", action="append", default=[], metavar="NAME=COMMAND",
                        help="a benchmark left out of the page, with the command that runs it")
    args = parser.parse_args()
    for option, items in (("--by-hand", args.by_hand), ("--about", args.about)):
        for item in items:
            if "=" not in item:
                fail("%s %r: expected NAME=TEXT" % (option, item))
    about = dict(item.split("=", 1) for item in args.about)

    runs = [(path, load(path)) for path in args.json]
    first = runs[0][1].get("context", {})
    out = [
        "# Performance",
        "",
        "<!-- Generated by scripts/perf_report.py; do not edit by hand. Reproduce: %s -->"
        % args.command,
        "",
        "Generated by `%s` (the benchmarks under `bench/`, each run once into Google Benchmark JSON,"
        " then `scripts/perf_report.py`). Speed targets are checked by these benchmarks, never by"
        " timed unit tests. Treat single-digit percent differences as noise on a shared machine."
        % args.command,
        "",
    ]
    if args.note:
        out += ["**%s**" % args.note, ""]
    out += [
        "- commit: %s" % commit(),
        "- date of the run: %s (page written %s)"
        % (first.get("date", "?"), time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())),
        "- machine: %s" % machine(first),
        "- reproduce: `%s`" % args.command,
        "",
    ]
    for path, data in runs:
        context = data.get("context", {})
        program = os.path.basename(context.get("executable", path))
        out += ["## %s" % program, ""]
        if program in about:
            out += [about[program], ""]
        cmd_file = path + ".cmd"
        if os.path.exists(cmd_file):
            with open(cmd_file, encoding="utf-8") as f:
                out += ["```sh", f.read().strip(), "```", ""]
        else:
            out += ["Executable: `%s`." % context.get("executable", "?"), ""]
        if (context.get("host_name"), context.get("num_cpus")) != (first.get("host_name"),
                                                                    first.get("num_cpus")):
            out += ["Machine: %s." % machine(context), ""]
        if context.get("date") and context.get("date") != first.get("date"):
            out += ["Run at %s." % context["date"], ""]
        out += table(data) + [""]
    if args.by_hand:
        out += ["## Run by hand", "",
                "These take minutes each, so the page leaves them out; their figures, where the docs"
                " quote them, stand next to these commands in the component pages.", ""]
        for item in args.by_hand:
            name, command = item.split("=", 1)
            out.append("- `%s`: run by hand: `%s`" % (name, command))
        out.append("")
    text = "\n".join(out)
    if args.out == "-":
        sys.stdout.write(text)
    else:
        with open(args.out, "w", encoding="utf-8") as f:
            f.write(text)
        print("perf_report.py: wrote %s (%d programs)" % (args.out, len(runs)), file=sys.stderr)


if __name__ == "__main__":
    main()
