// Structured failure records (synthesizer::FailureRecord) as the planner makes them, without
// solving an NLP: the constraint rows' kinds, joints and times against their names, the record of a
// solve outcome, of a tracking phase that leaves a limit or comes too close, and of a re-check
// held to a joint limit the trajectory cannot keep. (test_plan.cpp, label "slow", checks the
// records of whole plans.)
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <regex>
#include <string>

#include "fixture.hpp"
#include "rigidization_fixture.hpp"
#include "tumblegrasp/planner/approach.hpp"
#include "tumblegrasp/planner/plan.hpp"
#include "tumblegrasp/planner/rigidization.hpp"
#include "tumblegrasp/planner/solve.hpp"
#include "tumblegrasp/planner/tracking.hpp"

namespace tumblegrasp::planner {
namespace {

namespace sy = synthesizer;
using FK = sy::FailureKind;
using test::Fixture;
using test::mechanics_fixture;

constexpr double kDeg = M_PI / 180.0;

// Every row's kind, joint and time agree with its name: "via[v].qd[j]" is joint_velocity of joint j
// at the v-th of `vias` via points (t0 + v T / vias), "start.tau[j]" joint_torque at t0,
// "ctrl[l].q[j]" joint_position at the free control point's time in (t0, t0 + T], "camera[c].depth" depth at t0 + c T /
// cams, "terminal.*" terminal (lookahead for terminal.lookahead[j]) at t0 + T.
void expect_rows_match_names(const std::vector<std::string>& names, const std::vector<ConstraintRow>& rows, double t0,
                             double T, int vias, int cams) {
  ASSERT_EQ(names.size(), rows.size());
  const std::regex via(R"(via\[(\d+)\]\.(q|qd|tau)\[(\d+)\])"), via_col(R"(via\[(\d+)\]\.collision\.\w+)"),
      cam(R"(camera\[(\d+)\]\.(fov_pitch|depth|pixel_velocity_x|pixel_velocity_y))"),
      look(R"(terminal\.lookahead\[(\d+)\])"), term(R"(terminal\.\w+\.[xyz])"), start(R"(start\.tau\[(\d+)\])"),
      ctrl(R"(ctrl\[(\d+)\]\.q\[(\d+)\])");
  int checked = 0;
  for (std::size_t r = 0; r < names.size(); ++r) {
    std::smatch m;
    const ConstraintRow& row = rows[r];
    const std::string& n = names[r];
    if (std::regex_match(n, m, via)) {
      const FK kind = m[2] == "q" ? FK::JointPosition : m[2] == "qd" ? FK::JointVelocity : FK::JointTorque;
      EXPECT_EQ(row.kind, kind) << n;
      EXPECT_EQ(row.index, std::stoi(m[3])) << n;
      EXPECT_NEAR(row.t, t0 + std::stoi(m[1]) * T / vias, 1e-12) << n;
    } else if (std::regex_match(n, m, start)) {
      EXPECT_EQ(row.kind, FK::JointTorque) << n;
      EXPECT_EQ(row.index, std::stoi(m[1])) << n;
      EXPECT_DOUBLE_EQ(row.t, t0) << n;
    } else if (std::regex_match(n, m, ctrl)) {
      EXPECT_EQ(row.kind, FK::JointPosition) << n;
      EXPECT_EQ(row.index, std::stoi(m[2])) << n;
      EXPECT_GT(row.t, t0) << n;  // a free control point's Greville time
      EXPECT_LE(row.t, t0 + T + 1e-12) << n;
    } else if (std::regex_match(n, m, via_col)) {
      EXPECT_EQ(row.kind, FK::Collision) << n;
      EXPECT_EQ(row.index, -1) << n;
      EXPECT_NEAR(row.t, t0 + std::stoi(m[1]) * T / vias, 1e-12) << n;
    } else if (std::regex_match(n, m, cam)) {
      sy::FailureKind kind{};
      ASSERT_TRUE(sy::from_string(m[2].str(), kind)) << n;
      EXPECT_EQ(row.kind, kind) << n;
      EXPECT_EQ(row.index, -1) << n;
      EXPECT_NEAR(row.t, t0 + std::stoi(m[1]) * T / cams, 1e-12) << n;
    } else if (std::regex_match(n, m, look)) {
      EXPECT_EQ(row.kind, FK::Lookahead) << n;
      EXPECT_EQ(row.index, std::stoi(m[1])) << n;
      EXPECT_DOUBLE_EQ(row.t, t0 + T) << n;
    } else if (std::regex_match(n, m, term)) {
      EXPECT_EQ(row.kind, FK::Terminal) << n;
      EXPECT_DOUBLE_EQ(row.t, t0 + T) << n;
    } else {
      ADD_FAILURE() << "row " << r << " '" << n << "' has no known form";
      continue;
    }
    ++checked;
  }
  EXPECT_EQ(checked, static_cast<int>(names.size()));
}

TEST(FailureRecord, ConstraintRowsNameTheirKindJointAndTime) {
  Fixture& f = mechanics_fixture();
  const PlannerSettings& ps = f.sc.planner;
  const ApproachProblem a(f.sc, f.models, Eigen::Vector3d(0, 1 * kDeg, 0));
  const int cams = ps.approach.camera_points > 0 ? ps.approach.camera_points : ps.approach.via_points;
  expect_rows_match_names(a.constraint_names(), a.constraint_rows(), 0.0, f.sc.t_approach, ps.approach.via_points,
                          cams);
  EXPECT_EQ(static_cast<int>(a.constraint_rows().size()), a.num_constraints());
  const RigidizationStart st = test::grasp_start(f, Eigen::Vector3d(0, 0, 1 * kDeg));
  const RigidizationProblem r(f.sc, f.models, st);
  expect_rows_match_names(r.constraint_names(), r.constraint_rows(), st.t, f.sc.t_rigidization,
                          ps.rigidization.via_points, 1);
  EXPECT_EQ(static_cast<int>(r.constraint_rows().size()), r.num_constraints());
}

TEST(FailureRecord, OfASolveNamesTheStatusOrTheViolatedRow) {
  Fixture& f = mechanics_fixture();
  const ApproachProblem a(f.sc, f.models, Eigen::Vector3d::Zero());
  const std::vector<std::string>& names = a.constraint_names();
  const auto row = static_cast<int>(std::find(names.begin(), names.end(), "via[3].qd[2]") - names.begin());
  ASSERT_LT(row, a.num_constraints());
  IpoptStats s;
  s.solver_status = -1;
  s.ipopt_status_name = "Maximum_Iterations_Exceeded";
  s.worst_row = row;
  s.worst_constraint = names[static_cast<std::size_t>(row)];
  s.worst_value = 1.6;
  s.worst_bound = 1.4;
  const sy::FailureRecord fr = solve_failure(sy::FailurePhase::Approach, s, a.constraint_rows());
  EXPECT_EQ(fr.phase, sy::FailurePhase::Approach);
  EXPECT_EQ(fr.kind, FK::SolverStatus);
  EXPECT_EQ(fr.solver_status, "Maximum_Iterations_Exceeded");
  EXPECT_EQ(fr.index, 2);
  EXPECT_DOUBLE_EQ(fr.t, 3 * f.sc.t_approach / f.sc.planner.approach.via_points);
  EXPECT_EQ(fr.value, 1.6);
  EXPECT_EQ(fr.bound, 1.4);
  EXPECT_EQ(fr.constraint, "via[3].qd[2]");
  // Converged, but the row is violated beyond kMaxViolation: the row's kind.
  s.solver_status = 0;
  s.ipopt_status_name = "Solve_Succeeded";
  EXPECT_EQ(solve_failure(sy::FailurePhase::Approach, s, a.constraint_rows()).kind, FK::JointVelocity);
  // No violated row: the status alone.
  s.solver_status = -2;
  s.worst_row = -1;
  s.worst_constraint.clear();
  const sy::FailureRecord bare = solve_failure(sy::FailurePhase::Rigidization, s, a.constraint_rows());
  EXPECT_EQ(bare.kind, FK::SolverStatus);
  EXPECT_EQ(bare.index, -1);
  EXPECT_TRUE(std::isnan(bare.t) && std::isnan(bare.value) && std::isnan(bare.bound));
}

TEST(FailureRecord, OfATrackingPhaseThatLeavesAVelocityLimitOrComesTooClose) {
  Fixture& f = mechanics_fixture();
  // Rest start at the pre-grasp pose (the approach's initial guess ends there).
  const Eigen::Vector3d key(1 * kDeg, 0, 0);
  ApproachProblem a(f.sc, f.models, key);
  const ApproachSample end = a.sample(a.initial_guess(), {a.duration()}).front();
  TrackingStart start{end.H_IB, end.q, Eigen::VectorXd::Zero(end.q.size())};
  const TrackingResult ok = track(f.sc, f.models, key, start, end.q);
  if (ok.status == TrackingStatus::Ok) {
    EXPECT_TRUE(tracking_failure(ok).empty());
  }

  Scenario sc = f.sc;
  sc.planner.velocity_fraction = 1e-4;  // the homing motion itself exceeds it at once
  const TrackingResult r = track(sc, f.models, key, start, end.q);
  ASSERT_EQ(r.status, TrackingStatus::LimitViolated);
  const sy::FailureRecord fr = tracking_failure(r);
  EXPECT_EQ(fr.phase, sy::FailurePhase::Tracking);
  EXPECT_EQ(fr.kind, FK::JointVelocity);
  EXPECT_EQ(fr.index, r.first_violation.joint);
  EXPECT_EQ(fr.t, r.first_violation.time);
  EXPECT_EQ(fr.value, r.first_violation.value);
  EXPECT_EQ(fr.bound, r.first_violation.limit);
  EXPECT_DOUBLE_EQ(std::abs(fr.bound), f.models.chaser.qd_max[fr.index] * 1e-4);
  EXPECT_GT(std::abs(fr.value), std::abs(fr.bound));
  EXPECT_EQ(fr.constraint, f.models.chaser.joint_names[static_cast<std::size_t>(fr.index)]);
  EXPECT_TRUE(fr.solver_status.empty());
  std::printf("tracking: %s\n", sy::describe(fr).c_str());

  // A self-collision margin no pose keeps: the first node, the pair named by index and name.
  const std::string section =
      "collision: {allowed_pairs: [[iiwa_link_5, iiwa_link_7]], allowed_near_grasp: "
      "[[gripper, adapter_ring]], margin_self_m: 4.0}\n";
  const Scenario tight = scenario_from_bundle(f.sc.text + section, "tight_scenario.yaml", f.sc.files);
  const ScenarioModels tm = load_models(tight);
  const TrackingResult c = track(tight, tm, key, start, end.q);
  ASSERT_EQ(c.status, TrackingStatus::CollisionViolated);
  const sy::FailureRecord fc = tracking_failure(c);
  EXPECT_EQ(fc.phase, sy::FailurePhase::Tracking);
  EXPECT_EQ(fc.kind, FK::Collision);
  ASSERT_GE(fc.index, 0);
  ASSERT_LT(static_cast<std::size_t>(fc.index), tm.collision->pairs().size());
  EXPECT_EQ(fc.constraint, tm.collision->pairs()[static_cast<std::size_t>(fc.index)].name);
  EXPECT_DOUBLE_EQ(fc.t, tight.t_approach);
  EXPECT_DOUBLE_EQ(fc.bound, 2.0);
  EXPECT_LT(fc.value, fc.bound);
}

// The re-check held to an impossible position limit of joint 4 (q_min = q_max = -100 rad, every
// other limit and the camera bounds out of reach): the record names joint 4 at the time of its
// largest q, with that q and the bound -100 rad.
TEST(FailureRecord, OfAReCheckNamesTheJointTimeValueAndBound) {
  Fixture& f = mechanics_fixture();
  Scenario sc = f.sc;
  PlannerSettings& ps = sc.planner;
  ps.pitch_delta = 1e3;
  ps.pixel_velocity_max_x = ps.pixel_velocity_max_y = 1e300;
  ApproachProblem a(sc, f.models, Eigen::Vector3d(0, 0, 1 * kDeg));
  const Eigen::VectorXd x = a.initial_guess();
  dynamics::Model chaser = f.models.chaser;
  chaser.q_min.setConstant(-1e3);
  chaser.q_max.setConstant(1e3);
  chaser.qd_max.setConstant(1e3);
  chaser.tau_max.setConstant(1e9);
  chaser.q_min[4] = chaser.q_max[4] = -100.0;
  const Recheck r = recheck_approach(a, x, chaser, ps, 10);
  const sy::FailureRecord& fr = r.worst_record;
  EXPECT_EQ(fr.phase, sy::FailurePhase::ApproachRecheck);
  EXPECT_EQ(fr.kind, FK::JointPosition);
  EXPECT_EQ(fr.index, 4);
  EXPECT_EQ(fr.constraint, "q[4]");
  EXPECT_EQ(fr.bound, -100.0);
  EXPECT_DOUBLE_EQ(fr.value - fr.bound, r.max_violation);
  // The same samples, independently: the largest q_4 and its time.
  const int intervals = ps.approach.via_points * 10;
  std::vector<double> times;
  for (int i = 0; i <= intervals; ++i) times.push_back(a.duration() * i / intervals);
  double q_max = -INFINITY, t_max = NAN;
  for (const ApproachSample& s : a.sample(x, times))
    if (s.q[4] > q_max) {
      q_max = s.q[4];
      t_max = s.t;
    }
  EXPECT_EQ(fr.value, q_max);
  EXPECT_EQ(fr.t, t_max);
  // The words say the same.
  char t_text[32];
  std::snprintf(t_text, sizeof t_text, "%g", fr.t);
  EXPECT_EQ(r.worst, "approach t=" + std::string(t_text) + " s: q[4]");
  std::printf("re-check: %s (%s)\n", sy::describe(fr).c_str(), r.worst.c_str());
}

}  // namespace
}  // namespace tumblegrasp::planner
