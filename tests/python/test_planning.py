"""plan_one, simulate and monte_carlo against the CLI's plan-one, simulate and simulate --random on
the tiny grid's scenario (seconds each), and the GIL released around them."""
import csv
import json
import threading

import numpy as np
import pytest

import tumblegrasp as tg
from conftest import TINY_SCENARIO, run_cli


def test_plan_one_global_equals_cli_plan_one_global(rest_db):
    stored = tg.Database(str(rest_db)).entry(0)
    e = tg.plan_one(tg.Scenario.load(str(TINY_SCENARIO)), [0, 0, 0])
    # Deterministic planning: the same solution bit for bit as the CLI's (its run statistics aside).
    assert e.status == stored.status and e.cost == stored.cost and e.seed == stored.seed
    assert e.multistart == stored.multistart
    assert len(e.starts) == stored.multistart["starts"] and all("status" in s for s in e.starts)
    for name in ("q_start", "qd_start", "parameters"):
        np.testing.assert_array_equal(e.rigidization_plan[name], stored.rigidization_plan[name], err_msg=name)
    t = np.linspace(0, stored.phases["t_f2"], 50)
    for name, value in stored.reference(t).items():
        np.testing.assert_array_equal(e.reference(t)[name], value, err_msg=name)
    s = e.sample([0.0, 20.0])
    np.testing.assert_array_equal(s["ee_position"], stored.sample([0.0, 20.0])["ee_position"])


def test_plan_one_first_usable_equals_cli_plan_one(tmp_path):
    db = tmp_path / "first.db"
    run_cli("plan-one", "--first-usable", "--scenario", TINY_SCENARIO, "--key", "0.01,0,0", "--db", db)
    stored = tg.Database(str(db)).entry(0)
    e = tg.plan_one(tg.Scenario.load(str(TINY_SCENARIO)), np.array([0.01, 0.0, 0.0]), global_search=False)
    assert e.status == stored.status and e.cost == stored.cost and e.solver_iterations == stored.solver_iterations
    np.testing.assert_array_equal(e.rigidization_plan["parameters"], stored.rigidization_plan["parameters"])


def test_plan_one_bad_key():
    sc = tg.Scenario.load(str(TINY_SCENARIO))
    with pytest.raises(ValueError, match="plan_one: key: expected 3 values, got 4"):
        tg.plan_one(sc, [0, 0, 0, 0])


def read_record(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def test_simulate_equals_cli_simulate(rest_db, tmp_path):
    run_cli("simulate", "--db", rest_db, "--key", "0,0,0", "--out", tmp_path / "cli", "--no-noise")
    summary = json.loads((tmp_path / "cli" / "summary.json").read_text())
    cli_rec = read_record(tmp_path / "cli" / "record.csv")
    run = tg.simulate(tg.Database(str(rest_db)), [0, 0, 0], noise=False, out=tmp_path / "py")
    o = run["outcome"]
    assert o["success"] == summary["success"] and o["failure"] == summary["failure"]
    assert o["grasp_position_error_m"] == pytest.approx(summary["grasp_position_error_m"], rel=1e-8, abs=1e-15)
    assert (tmp_path / "py" / "record.csv").read_text() == (tmp_path / "cli" / "record.csv").read_text()
    rec = run["record"]
    assert len(rec["t"]) == len(cli_rec["t"])
    # record.csv holds 9 significant digits.
    np.testing.assert_allclose(rec["t"], cli_rec["t"], rtol=1e-8)
    np.testing.assert_array_equal(rec["phase"], cli_rec["phase"])
    np.testing.assert_allclose(rec["q"][:, 2], cli_rec["q3"], rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(rec["ee_position"][:, 0], cli_rec["ee_x"], rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(rec["grasp_position"][:, 2], cli_rec["g_z"], rtol=1e-8, atol=1e-12)
    assert [e["kind"] for e in run["events"]]


def test_simulate_refuses_an_uncovered_key(rest_db, tmp_path):
    cli = run_cli("simulate", "--db", rest_db, "--key", "0.03,0,0", "--out", tmp_path, "--no-noise", check=False)
    assert cli.returncode == 64 and "refused: OutsideCoverage" in cli.stderr
    with pytest.raises(tg.Error, match="refused: OutsideCoverage") as err:
        tg.simulate(tg.Database(str(rest_db)), [0.03, 0, 0], noise=False)
    assert err.value.kind == "usage"
    with pytest.raises(tg.Error, match=r"outliers: expected a probability in \[0, 1\]"):
        tg.simulate(tg.Database(str(rest_db)), [0, 0, 0], outliers=2.0)


def test_monte_carlo_equals_cli(rest_db, tmp_path):
    run_cli("simulate", "--db", rest_db, "--random", "2", "--seed", "3", "--out", tmp_path, check=False)
    cli = json.loads((tmp_path / "monte_carlo.json").read_text())
    mc = tg.monte_carlo(tg.Database(str(rest_db)), 2, seed=3)
    assert mc["runs"] == 2 and mc["successes"] == sum(d["success"] for d in cli["details"])
    assert [mc["ci_low"], mc["ci_high"]] == pytest.approx(cli["wilson_95"], rel=1e-8)  # 9 digits in the file
    assert mc["failures"] == cli["failures"]
    for a, b in zip(mc["details"], cli["details"]):
        assert a["seed"] == b["seed"] and a["key"] == pytest.approx(b["key_rad_s"], rel=1e-8)
        assert a["success"] == b["success"] and a["failure"] == b["failure"]
        assert a["grasp_position_error_m"] == pytest.approx(b["grasp_position_error_m"], rel=1e-8, abs=1e-15)
    with pytest.raises(tg.Error, match="bounds: unknown field 'mass'"):
        tg.monte_carlo(tg.Database(str(rest_db)), 1, bounds={"mass": 0.1})


def test_simulate_releases_the_gil(rest_db):
    db = tg.Database(str(rest_db))
    ticks = 0
    worker = threading.Thread(target=tg.simulate, args=(db, [0, 0, 0]), kwargs={"noise": False})
    worker.start()
    while worker.is_alive():  # with the GIL held for the whole run this loop could not advance
        ticks += 1
    worker.join()
    assert ticks > 10000
