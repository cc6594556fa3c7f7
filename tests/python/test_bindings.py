"""Database, Entry, Rigidization and Scenario against the CLI's output for the same database, the
stub against the module, and bad input against the C++ messages."""
import ast
import math
from pathlib import Path

import numpy as np
import pytest

import tumblegrasp as tg
from conftest import SOURCE_DIR, TINY_SCENARIO, cli_json, run_cli

STUB = Path(tg.__file__).with_name("__init__.pyi")


def test_stub_names_exist_in_the_module():
    tree = ast.parse(STUB.read_text())
    checked = 0
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            cls = getattr(tg, node.name)
            assert isinstance(cls, type), node.name
            for item in node.body:
                if isinstance(item, ast.FunctionDef):
                    attr = getattr(cls, item.name)  # raises if the stub names a missing member
                    is_property = any(isinstance(d, ast.Name) and d.id == "property" for d in item.decorator_list)
                    assert isinstance(attr, property) == is_property, f"{node.name}.{item.name}"
                    checked += 1
                elif isinstance(item, ast.AnnAssign):
                    assert item.target.id == "kind" and issubclass(cls, RuntimeError)
        elif isinstance(node, ast.FunctionDef):
            assert callable(getattr(tg, node.name)), node.name
            checked += 1
        elif isinstance(node, ast.AnnAssign) and node.target.id not in ("ArrayLike", "Times"):
            assert hasattr(tg, node.target.id), node.target.id
    assert checked > 50
    # and the other way round: every public name of the module is in the stub
    stub_names = {n.name for n in tree.body if isinstance(n, (ast.ClassDef, ast.FunctionDef))}
    stub_names |= {n.target.id for n in tree.body if isinstance(n, ast.AnnAssign)}
    assert set(tg.__all__) <= stub_names


def test_docstrings():
    for name in ("Database", "Entry", "Scenario", "Rigidization", "plan_one", "simulate", "monte_carlo"):
        assert len(getattr(tg, name).__doc__ or "") > 40, name
    assert "dict of arrays" in tg.Entry.sample.__doc__


def test_info_and_coverage_match_the_cli(rest_db):
    db = tg.Database(str(rest_db))
    info = db.info()
    cli = cli_json("db", "info", rest_db, "--json")
    assert info["scenario"]["signature"] == cli["scenario"]["signature"]
    assert info["entries"] == len(db) == 1 and info["usable"] == 1
    assert info["grid"]["counts"] == [1, 1, 1]
    cov = db.coverage()
    cli_cov = cli_json("db", "coverage", rest_db, "--json")
    assert cov["grid_size"] == cli_cov["grid_size"] and cov["in_range"] == cli_cov["in_range"]
    assert cov["usable"]["count"] == cli_cov["usable"]
    for part in ("failed", "missing"):
        assert cov[part]["count"] == cli_cov[part]["count"] and cov[part]["ranges"] == cli_cov[part]["ranges"]


def test_lookup_and_references_match_cli_lookup(rest_db):
    db = tg.Database(str(rest_db))
    key = [0.001, -0.002, 0.0005]
    e = db.lookup(key)
    cli = cli_json("lookup", "--db", rest_db, "--key", ",".join(map(str, key)), "--json")
    assert e.lookup_result == cli["result"] and e.coverage == cli["coverage"]
    assert e.distance == cli["distance"]
    ce = cli["entry"]
    assert (e.grid_index, e.status, e.seed) == (ce["grid_index"], ce["status"], ce["seed"])
    assert e.cost == ce["cost"] and e.max_constraint_violation == ce["max_constraint_violation"]
    assert e.phases == ce["phases"]
    np.testing.assert_array_equal(e.key, ce["key"])
    refs = cli["references"]
    r = e.reference(np.array(refs["t"]))
    for name in ("position_ge", "quaternion_ge_wxyz", "twist_ge", "q", "qd"):
        np.testing.assert_array_equal(r[name], np.array(refs[name]), err_msg=name)
    rig = cli["rigidization"]
    synth = e.synthesize()
    assert synth.result == rig["result"] and synth.t_ri == rig["t_ri"]
    ev = synth.evaluate(np.array(rig["t"]))
    for name in ("q", "qd", "qdd"):
        np.testing.assert_array_equal(ev[name], np.array(rig[name]), err_msg=name)


def test_synthesis_from_a_measured_state_matches_cli(rest_db):
    e = tg.Database(str(rest_db)).lookup([0, 0, 0])
    plan = e.rigidization_plan
    q0 = plan["q_start"] + 0.01 * np.arange(1, 8) / 7
    qd0 = plan["qd_start"] - 0.005
    cli = cli_json("lookup", "--db", rest_db, "--key", "0,0,0", "--json",
                   "--q0", ",".join(repr(float(v)) for v in q0), "--qd0", ",".join(repr(float(v)) for v in qd0))
    rig = cli["rigidization"]
    synth = e.synthesize(q0, qd0)
    assert rig["source"] == "synthesized" and synth.result == rig["result"]
    np.testing.assert_array_equal(synth.q0m, rig["q0m"])
    ev = synth.evaluate(rig["t"])
    for name in ("q", "qd", "qdd"):
        np.testing.assert_array_equal(ev[name], np.array(rig[name]), err_msg=name)
    assert synth.limit_check()["violations"] == rig["limit_check"]["violations"]
    # The synthesized spline starts at the measured state (Eq. 16's C1 start).
    start = synth.evaluate(synth.t_ri)
    np.testing.assert_allclose(start["q"], q0, atol=1e-12)
    np.testing.assert_allclose(start["qd"], qd0, atol=1e-12)


def test_clamped_synthesis_matches_cli_and_keeps_the_limits(rest_db):
    db = tg.Database(str(rest_db))
    e = db.lookup([0, 0, 0])
    plan = e.rigidization_plan
    q0 = np.array(plan["q_start"], dtype=float)
    qd0 = np.array(plan["qd_start"], dtype=float)
    unclamped = e.synthesize(q0, qd0)
    assert unclamped.num_clamped == 0
    limit = unclamped.limit_check()
    assert limit["violations"] == 0  # the planned start keeps the limits: the state below is the test
    cli_plain = cli_json("lookup", "--db", rest_db, "--key", "0,0,0", "--json", "--rate", "50")
    assert cli_plain["rigidization"]["clamp_margin"] is None and cli_plain["rigidization"]["num_clamped"] == 0
    q_hi = 2.967060  # iiwa joint 1's upper limit (models/chaser.urdf), rad
    q0[0] = q_hi - np.radians(1.0)  # a grasp 1 deg below joint 1's upper limit, moving towards it
    qd0[0] = 0.3
    args = ("--q0", ",".join(repr(float(v)) for v in q0), "--qd0", ",".join(repr(float(v)) for v in qd0))
    plain = e.synthesize(q0, qd0)
    assert plain.result == "ErrorLimitViolation" and plain.limit_check()["first"]["joint"] == 0
    margin = np.radians(0.5)
    clamped = e.synthesize(q0, qd0, clamp_margin=margin)
    assert clamped.result == "Ok" and clamped.num_clamped > 0
    ev = clamped.evaluate(np.linspace(clamped.t_ri, clamped.t_end, 2001))
    assert np.all(ev["q"][:, 0] <= q_hi)
    cli = cli_json("lookup", "--db", rest_db, "--key", "0,0,0", "--json", *args, "--clamp-margin-deg", "0.5")
    rig = cli["rigidization"]
    assert rig["result"] == "Ok" and rig["num_clamped"] == clamped.num_clamped
    assert rig["clamp_margin"] == pytest.approx(margin, rel=1e-15)
    got = clamped.evaluate(np.array(rig["t"]))
    for name in ("q", "qd", "qdd"):
        np.testing.assert_array_equal(got[name], np.array(rig[name]), err_msg=name)
    with pytest.raises(tg.Error, match="clamp_margin"):
        e.synthesize(q0, qd0, clamp_margin=-1.0)


def test_sample_matches_the_cli_export(rest_db, export_json):
    e = tg.Database(str(rest_db)).entry(0)
    samples = export_json["entries"][0]["samples"]
    t = np.array([s["t"] for s in samples])
    got = e.sample(t)
    np.testing.assert_array_equal(got["t"], t)
    assert [tg.PHASES[int(p)] for p in got["phase"]] == [s["phase"] for s in samples]
    for name in ("q", "qd"):
        np.testing.assert_allclose(got[name], [s[name] for s in samples], rtol=0, atol=1e-12, err_msg=name)
    for body, key in (("base", "base_pose"), ("ee", "ee_pose"), ("target", "target_pose"), ("grasp", "grasp_pose")):
        np.testing.assert_allclose(got[body + "_position"], [s[key]["position"] for s in samples], rtol=0,
                                   atol=1e-9, err_msg=body)
        q = got[body + "_quaternion_wxyz"]
        ref = np.array([s[key]["quaternion_wxyz"] for s in samples])
        sign = np.sign(np.sum(q * ref, axis=1))[:, None]  # q and -q are one rotation
        np.testing.assert_allclose(q * sign, ref, rtol=0, atol=1e-9, err_msg=body)
    np.testing.assert_allclose(got["ee_twist"], [s["ee_twist"] for s in samples], rtol=0, atol=1e-7)
    np.testing.assert_allclose(got["camera_pitch"], [s["camera"]["pitch"] for s in samples], rtol=0, atol=1e-8)


def test_sample_scalar_and_vector_agree(rest_db):
    e = tg.Database(str(rest_db)).entry(0)
    times = np.linspace(0, e.duration, 37)
    many = e.sample(times)
    for k in (0, 11, 36):
        one = e.sample(float(times[k]))
        assert one["q"].shape == (7,) and one["ee_position"].shape == (3,) and one["t"].shape == ()
        for name, value in one.items():
            np.testing.assert_array_equal(value, many[name][k], err_msg=name)
    assert many["q"].shape == (37, 7) and many["ee_twist"].shape == (37, 6)
    quat = many["ee_quaternion_wxyz"]
    np.testing.assert_allclose(np.linalg.norm(quat, axis=1), 1, atol=1e-12)


def test_scenario_matches_cli_model(rest_db):
    sc = tg.Scenario.load(str(TINY_SCENARIO))
    model = cli_json("model", "--scenario", TINY_SCENARIO, "--json")
    assert sc.joint_names == model["joint_names"]
    np.testing.assert_array_equal(sc.q_init, model["q"])
    # E at q_init by the module's forward kinematics, against the CLI's EE pose.
    base = sc.initial_base_pose
    poses = sc.body_poses(sc.q_init, base["position"], base["quaternion_wxyz"])
    place = sc.end_effector_placement
    H = poses[place["body"]]
    p_E = H[:3, :3] @ place["position"] + H[:3, 3]
    np.testing.assert_allclose(p_E, model["ee_pose"]["position"], atol=1e-12)
    assert sc.signature == tg.Database(str(rest_db)).scenario.signature
    shapes = sc.geometry()
    assert any(s["on_target"] for s in shapes) and any(s["link"] == "gripper" for s in shapes)
    assert {s["type"] for s in shapes} <= {"box", "cylinder", "sphere"}


def test_missing_and_corrupt_files_raise_the_cli_message(tmp_path):
    missing = tmp_path / "none.db"
    with pytest.raises(tg.Error) as err:
        tg.Database(str(missing))
    assert err.value.kind == "no_input"
    cli = run_cli("lookup", "--db", missing, "--key", "0,0,0", check=False)
    assert cli.returncode == 66 and str(err.value) in cli.stderr
    junk = tmp_path / "junk.db"
    junk.write_bytes(b"not a database" * 100)
    with pytest.raises(tg.Error) as err:
        tg.Database(str(junk))
    assert err.value.kind == "data" and str(junk) in str(err.value)
    cli = run_cli("lookup", "--db", junk, "--key", "0,0,0", check=False)
    assert cli.returncode == 65 and str(err.value) in cli.stderr
    with pytest.raises(tg.Error) as err:
        tg.Scenario.load(str(tmp_path / "none.yaml"))
    assert "none.yaml" in str(err.value)


def test_bad_keys_and_shapes(rest_db):
    db = tg.Database(str(rest_db))
    with pytest.raises(tg.Error, match=r"lookup: key\[1\] is nan; expected finite values \(rad/s\)"):
        db.lookup([0.0, math.nan, 0.0])
    with pytest.raises(ValueError, match="lookup: key: expected 3 values, got 2"):
        db.lookup([0.0, 0.0])
    with pytest.raises(ValueError, match="expected a 1-D array"):
        db.lookup(np.zeros((3, 1)))
    with pytest.raises(TypeError, match="item 0 is not a number"):
        db.lookup(["a", 0, 0])
    # Far from the only node but within the tumble-rate limit plan-one's one-node database keeps
    # (2 deg/s): the nearest entry with OutsideCoverage, as the CLI says (exit 0, a warning).
    far = db.lookup([0.02, 0.0, 0.0])
    cli = cli_json("lookup", "--db", rest_db, "--key", "0.02,0,0", "--json")
    assert far.lookup_result == cli["result"] == "OutsideCoverage" and far.distance == cli["distance"]
    # Beyond the limit: refused, naming the limit.
    with pytest.raises(tg.Error, match=r"exceeds the tumble-rate limit the database was planned for \(0.034907 rad/s\)"):
        db.lookup([0.1, 0.0, 0.0])
    e = db.lookup([0, 0, 0])
    with pytest.raises(ValueError, match=r"sample: t\[1\] = 99.0+ s is outside \[0.0+, 23.50+\] s"):
        e.sample([0.0, 99.0])
    with pytest.raises(ValueError, match="outside"):
        e.sample(math.nan)
    # The synthesizer's own validate() message for a wrong size and for NaN.
    with pytest.raises(tg.Error, match=r"RigidizationInput.q0m/qd0m: have 6/7 values, expected 7"):
        e.synthesize(np.zeros(6), np.zeros(7))
    with pytest.raises(tg.Error, match=r"RigidizationInput.q0m/qd0m: contain NaN or inf"):
        e.synthesize(np.full(7, math.nan), np.zeros(7))
    with pytest.raises(ValueError, match="ErrorOutOfRange"):
        e.synthesize().evaluate(0.0)
    sc = db.scenario
    with pytest.raises(ValueError, match=r"body_poses: q: expected shape \(2, 7\)"):
        sc.body_poses(np.zeros((2, 6)), np.zeros((2, 3)), np.tile([1.0, 0, 0, 0], (2, 1)))
    with pytest.raises(ValueError, match="unit quaternion"):
        sc.body_poses(np.zeros(7), np.zeros(3), np.zeros(4))


def test_entries_outlive_their_database(rest_db):
    e = tg.Database(str(rest_db)).lookup([0, 0, 0])  # the Database object is gone after this line
    assert e.sample(1.0)["q"].shape == (7,)
    assert e.status in ("Optimal", "Acceptable") and e.failure == "" and e.failure_record["phase"] == "none"
    assert SOURCE_DIR.is_dir()
