#!/bin/sh
# End-to-end check of `tumblegrasp simulate` on a planned database (label slow: plan-one takes
# minutes). Usage: test_simulate_cli.sh TUMBLEGRASP WORKDIR
# 1. plan the Target at rest; 2. exact models, no noise, key on the node: the grasp is within
# 1 mm / 0.1 deg of G and the compound ends at rest; 3. a key outside the database's coverage, or
# beyond its tumble-rate limit, is refused with exit 64 and the refusal is recorded; 4. so is an
# error file with a negative variance,
# a bound out of range or a field of another unit, each named;
# 5. a controller file with an unknown field or a bad value is refused, a valid one flies; 6. --run I replays run I of a Monte Carlo
# with the same outcome and writes its record; an index outside --random N is refused; 7. the
# grid-spacing study runs and bins every run.
set -eu
tg=$1
dir=$2
rm -rf "$dir"
# expect_exit CODE WHAT COMMAND...: runs COMMAND; the test fails unless it exits with CODE.
expect_exit() {
  code=$1
  what=$2
  shift 2
  set +e
  "$@"
  rc=$?
  set -e
  test "$rc" -eq "$code" || { echo "expected exit $code for $what, got $rc"; exit 1; }
}
mkdir -p "$dir"
"$tg" plan-one --first-usable --key 0,0,0 --db "$dir/rest.db" > "$dir/plan.log" 2>&1
"$tg" simulate --db "$dir/rest.db" --key 0,0,0 --out "$dir/exact" --no-noise
/usr/bin/python3 - "$dir/exact/summary.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
assert s["success"], s["failure"]
assert s["grasp_position_error_m"] < 1e-3, s["grasp_position_error_m"]
assert s["grasp_angle_error_deg"] < 0.1, s["grasp_angle_error_deg"]
assert s["final_joint_rate_rad_s"] < 1e-3, s["final_joint_rate_rad_s"]
print("exact run:", s["grasp_position_error_m"], "m,", s["grasp_angle_error_deg"], "deg at the grasp")
PY
expect_exit 64 "an uncovered key" "$tg" simulate --db "$dir/rest.db" --key 0.02,0,0 --out "$dir/refused" --no-noise
grep -q '"failure": "refused: OutsideCoverage' "$dir/refused/summary.json"
# ... and a key beyond the tumble-rate limit that plan-one's one-node database keeps (2 deg/s).
expect_exit 64 "a key beyond the limit" "$tg" simulate --db "$dir/rest.db" --key 0.1,0,0 --out "$dir/beyond" --no-noise
grep -q '"failure": "refused: ErrorBeyondTumbleLimit' "$dir/beyond/summary.json"
# 4. an error file with a negative variance is refused (exit 78) and the refusal recorded.
echo '{"camera_position_variance_m2": -1e-6}' > "$dir/bad_errors.json"
expect_exit 78 "a negative variance" "$tg" simulate --db "$dir/rest.db" --key 0,0,0 --out "$dir/bad_errors" --errors "$dir/bad_errors.json"
grep -q 'refused: .*camera_position_variance_m2' "$dir/bad_errors/summary.json"
# ... and so are a model-error bound out of range, a negative key ball and the library's rad/s names,
# each named (the file's fields are in deg/s).
for bad in '{"target_com_offset_m": -0.01}|target_com_offset_m' '{"key_ball_deg_s": -1}|key_ball_deg_s' \
           '{"key_spread_rad_s": 0.01}|unknown field .key_spread_rad_s' '{"bus_mass": 1.5}|bus_mass'; do
  echo "${bad%|*}" > "$dir/bad_bound.json"
  expect_exit 78 "the error file ${bad%|*}" "$tg" simulate --db "$dir/rest.db" --random 1 --out "$dir/bad_bound" \
    --errors "$dir/bad_bound.json" 2> "$dir/bad_bound.err"
  grep -q "${bad#*|}" "$dir/bad_bound.err" || { echo "no '${bad#*|}' in: $(cat "$dir/bad_bound.err")"; exit 1; }
done
# 5. a controller file with an unknown field, a negative or a non-numeric value is refused (exit 78),
# the message naming the file and the field; a valid one is read and the run flies with it.
for bad in '{"limit_stifness": 50}|unknown field .limit_stifness' '{"limit_tolerance": -0.1}|limit_tolerance: expected a finite value' \
           '{"nullspace_damping": "high"}|nullspace_damping: expected a number' \
           '{"rigidization_clamp": 1}|rigidization_clamp: expected true or false' \
           '{"rigidization_clamp_margin_deg": 130}|rigidization_clamp_margin = '; do
  echo "${bad%|*}" > "$dir/bad_controller.json"
  expect_exit 78 "the controller file ${bad%|*}" "$tg" simulate --db "$dir/rest.db" --key 0,0,0 --out "$dir/bad_controller" \
    --controller "$dir/bad_controller.json" 2> "$dir/bad_controller.err"
  for want in "${bad#*|}" bad_controller.json; do
    grep -q "$want" "$dir/bad_controller.err" || { echo "no '$want' in: $(cat "$dir/bad_controller.err")"; exit 1; }
  done
done
echo '{"limit_tolerance": 0.1, "nullspace_stiffness": 5, "rigidization_clamp": false, "rigidization_clamp_margin_deg": 1}' \
  > "$dir/controller.json"
"$tg" simulate --db "$dir/rest.db" --key 0,0,0 --out "$dir/controller" --no-noise --controller "$dir/controller.json"
/usr/bin/python3 - "$dir/controller/summary.json" "$dir/exact/summary.json" <<'PY'
import json, sys
with_file, without = (json.load(open(f))["config"] for f in sys.argv[1:])
assert with_file["limit_tolerance"] == 0.1, with_file
assert without["limit_tolerance"] == 0.05, without
assert with_file["rigidization_clamp"] is False and without["rigidization_clamp"] is True, (with_file, without)
assert with_file["rigidization_clamp_margin_deg"] == 1 and abs(without["rigidization_clamp_margin_deg"] - 0.5) < 1e-12
PY
# 6. --run I replays run I of --random N --seed S alone, with its record.
# Their exit codes are checked against their results: 0 when every run grasps, 1 when some run
# fails (a crash, a usage error or any other code fails the test).
set +e
"$tg" simulate --db "$dir/rest.db" --random 2 --seed 3 --out "$dir/mc" > "$dir/mc.log" 2>&1
mc_rc=$?
"$tg" simulate --db "$dir/rest.db" --random 2 --seed 3 --run 1 --out "$dir/run1" > "$dir/run1.log" 2>&1
run1_rc=$?
set -e
test -s "$dir/run1/record.csv" || { cat "$dir/run1.log"; exit 1; }
/usr/bin/python3 - "$dir/mc/monte_carlo.json" "$dir/run1/summary.json" "$mc_rc" "$run1_rc" <<'PY'
import json, sys
whole = json.load(open(sys.argv[1]))
mc = whole["details"][1]
one = json.load(open(sys.argv[2]))
mc_rc, run1_rc = int(sys.argv[3]), int(sys.argv[4])
all_grasp = all(d["success"] for d in whole["details"])
assert mc_rc == (0 if all_grasp else 1), ("Monte Carlo exit code", mc_rc, "runs grasped:", [d["success"] for d in whole["details"]])
assert run1_rc == (0 if one["success"] else 1), ("--run 1 exit code", run1_rc, "success:", one["success"])
assert one["success"] == mc["success"], (one["success"], mc["success"])
assert abs(one["grasp_position_error_m"] - mc["grasp_position_error_m"]) <= 1e-12 * max(1.0, mc["grasp_position_error_m"]), \
    (one["grasp_position_error_m"], mc["grasp_position_error_m"])
print("replayed run 1:", one["grasp_position_error_m"], "m at the grasp, as in the Monte Carlo")
PY
# The Monte Carlo report pools records and counts every run once in each of its tables.
report=$(dirname "$0")/../../scripts/mc_report.py
/usr/bin/python3 "$report" "$dir/mc/monte_carlo.json" "$dir/mc/monte_carlo.json" > "$dir/mc_report.md"
/usr/bin/python3 - "$dir/mc/monte_carlo.json" "$dir/mc_report.md" <<'PY'
import json, sys
runs = json.load(open(sys.argv[1]))["details"]
ok = sum(d["success"] for d in runs)
text = open(sys.argv[2]).read()
assert text.startswith(f"{2 * ok} of {2 * len(runs)} runs grasped"), text
tables = [t for t in text.split("\n\n") if t.startswith("| ")]
assert len(tables) == 3, text
for t in tables:
    counted = sum(int(line.split("|")[2]) for line in t.splitlines()[2:])
    assert counted == 2 * len(runs), (counted, t)
PY
echo '{"details": [{"success": true}]}' > "$dir/bad_mc.json"
if /usr/bin/python3 "$report" "$dir/bad_mc.json" 2> "$dir/bad_mc.err"; then echo "mc_report.py accepted a run without a key"; exit 1; fi
grep -q "bad_mc.json: details\[0\] has no 'key_rad_s'" "$dir/bad_mc.err" || { cat "$dir/bad_mc.err"; exit 1; }
expect_exit 64 "--run outside --random N" "$tg" simulate --db "$dir/rest.db" --random 2 --run 2 --out "$dir/run2"
expect_exit 64 "--run without --random" "$tg" simulate --db "$dir/rest.db" --run 0 --out "$dir/run0"
# 7. the grid-spacing study bins the runs of every spread and seed by their key distance.
study=$(dirname "$0")/../../scripts/grid_spacing_study.sh
TG="$tg" SEEDS="1 2" sh "$study" "$dir/rest.db" "$dir/study" 2 0.5 > "$dir/study.log"
test -s "$dir/study/spread_0.5_seed_2/monte_carlo.json"
/usr/bin/python3 - "$dir/study.log" <<'PY'
import sys
rows = [l.split(" | ") for l in open(sys.argv[1]) if " | " in l and not l.startswith("key distance")]
assert sum(int(r[1]) for r in rows) == 4, rows  # 2 runs x 2 seeds, each in one bin
print("grid-spacing study:", len(rows), "bins,", sum(int(r[1]) for r in rows), "runs")
PY
echo "simulate_cli_test: ok"
