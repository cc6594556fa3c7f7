#!/bin/sh
# End-to-end check of `tumblegrasp simulate` on a planned database (label slow: plan-one takes
# minutes). Usage: simulate_cli_test.sh TUMBLEGRASP WORKDIR
# 1. plan the Target at rest; 2. exact models, no noise, key on the node: the grasp is within
# 1 mm / 0.1 deg of G and the compound ends at rest; 3. a key outside the database's coverage is
# refused with exit 64 and the refusal is recorded; 4. so is an error file with a negative variance;
# 5. a controller file with an unknown field is refused.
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
"$tg" plan-one --key 0,0,0 --db "$dir/rest.db" > "$dir/plan.log" 2>&1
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
expect_exit 64 "an uncovered key" "$tg" simulate --db "$dir/rest.db" --key 0.1,0,0 --out "$dir/refused" --no-noise
grep -q '"failure": "refused: OutsideCoverage' "$dir/refused/summary.json"
# 4. an error file with a negative variance is refused (exit 78) and the refusal recorded.
echo '{"camera_position_variance_m2": -1e-6}' > "$dir/bad_errors.json"
expect_exit 78 "a negative variance" "$tg" simulate --db "$dir/rest.db" --key 0,0,0 --out "$dir/bad_errors" --errors "$dir/bad_errors.json"
grep -q 'refused: .*camera_position_variance_m2' "$dir/bad_errors/summary.json"
# 5. a controller file with an unknown field is refused (exit 78).
echo '{"limit_stifness": 50}' > "$dir/bad_controller.json"
expect_exit 78 "an unknown controller field" "$tg" simulate --db "$dir/rest.db" --key 0,0,0 --out "$dir/bad_controller" --controller "$dir/bad_controller.json"
echo "simulate_cli_test: ok"
