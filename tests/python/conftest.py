"""Shared fixtures of the Python module's tests: the CLI built in the same tree, and a one-node
database planned by it (the tiny test grid's scenario at rest, `plan-one --global`), so every
binding can be checked against the C++ result the CLI prints for the same file.

Environment (set by tests/python/CMakeLists.txt): TUMBLEGRASP_CLI (the tumblegrasp binary),
TUMBLEGRASP_SOURCE_DIR (the repository), PYTHONPATH (the build tree's python/)."""
import json
import os
import subprocess
from pathlib import Path

import pytest

SOURCE_DIR = Path(os.environ["TUMBLEGRASP_SOURCE_DIR"])
CLI = os.environ["TUMBLEGRASP_CLI"]
TINY_SCENARIO = SOURCE_DIR / "tests" / "cli" / "data" / "tiny_grid.yaml"


def run_cli(*args, check=True):
    """Runs the tumblegrasp CLI; returns the CompletedProcess (text)."""
    r = subprocess.run([CLI, *map(str, args)], capture_output=True, text=True)
    if check and r.returncode != 0:
        raise AssertionError(f"tumblegrasp {' '.join(map(str, args))}: exit {r.returncode}\n{r.stderr}")
    return r


def cli_json(*args):
    return json.loads(run_cli(*args).stdout)


@pytest.fixture(scope="session")
def rest_db(tmp_path_factory):
    """A one-node database of the tiny grid's scenario at rest, planned by `plan-one --global`."""
    path = tmp_path_factory.mktemp("db") / "rest.db"
    run_cli("plan-one", "--scenario", TINY_SCENARIO, "--key", "0,0,0", "--db", path, "--global")
    return path


@pytest.fixture(scope="session")
def export_json(rest_db, tmp_path_factory):
    """`db export --format json --rate 40` of rest_db: the C++ replay's samples (every 25 ms)."""
    out = tmp_path_factory.mktemp("export") / "export.json"
    run_cli("db", "export", rest_db, "-o", out, "--format", "json", "--rate", "40")
    return json.loads(out.read_text())
