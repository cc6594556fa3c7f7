"""examples/python/lookup_and_sample.py runs on the test database and prints what the CLI says."""
import subprocess
import sys

import numpy as np

from conftest import SOURCE_DIR, cli_json

EXAMPLE = SOURCE_DIR / "examples" / "python" / "lookup_and_sample.py"


def test_example_prints_the_cli_lookup(rest_db):
    r = subprocess.run([sys.executable, str(EXAMPLE), str(rest_db), "0.001,0,0"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    cli = cli_json("lookup", "--db", rest_db, "--key", "0.001,0,0", "--t", "10", "--json")
    assert lines[0].startswith(f"entry {cli['entry']['grid_index']}: {cli['entry']['status']}")
    printed = np.array([float(v) for v in lines[2].split("[", 1)[1].rstrip("]").split()])
    np.testing.assert_allclose(printed, cli["references"]["q"][0], atol=5e-7)  # printed with 6 decimals
    assert "rigidization from the measured state: Ok" in r.stdout


def test_example_usage_error():
    r = subprocess.run([sys.executable, str(EXAMPLE)], capture_output=True, text=True)
    assert r.returncode == 2 and "Usage" in r.stderr
