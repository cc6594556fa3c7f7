// A tumble state planned end to end (label "slow"): the entry is usable, passes the outside
// re-check of the stored entry (terminal poses, every limit at 10x the via-point density), is
// reproduced by an independent re-simulation of its stored joint trajectory, and is bit-identical
// when planned again.
#include <gtest/gtest.h>

#include <cmath>

#include "../common/entry_recheck.hpp"
#include "../common/temp_dir.hpp"
#include "fixture.hpp"
#include "tumblegrasp/dynamics/algorithms.hpp"
#include "tumblegrasp/planner/approach.hpp"
#include "tumblegrasp/planner/plan.hpp"

namespace tumblegrasp::planner {
namespace {

using test::fixture;

// Replays the stored approach reference (cubic Hermite q, qd of the entry) through the zero-momentum
// dynamics with classical RK4 on the base quaternion at 1 ms, a different integrator (and time
// step) from the planner's 45-step geometric midpoint rule; returns the base and EE poses at t_f1.
void resimulate(const ScenarioModels& m, const Scenario& sc, const synthesizer::Entry& e, dynamics::SE3& base,
                dynamics::SE3& ee) {
  const dynamics::Model& model = m.chaser;
  dynamics::Data d(model);
  synthesizer::ReferenceSample ref = synthesizer::make_reference_sample(model.n_joints);
  auto omega = [&](double t, const Eigen::Quaterniond& qb) {
    EXPECT_EQ(e.approach.evaluate(t, ref), synthesizer::Result::Ok);
    dynamics::forward_kinematics(model, d, dynamics::SE3(qb.toRotationMatrix(), Eigen::Vector3d::Zero()), ref.q);
    dynamics::crba(model, d);
    Eigen::Matrix<double, 6, 1> tw;
    dynamics::base_twist_from_momentum(model, d, Eigen::Matrix<double, 6, 1>::Zero(), ref.qd, tw);
    return Eigen::Vector3d(tw.tail<3>());  // w_b in I
  };
  auto qdot = [](const Eigen::Quaterniond& q, const Eigen::Vector3d& w) {
    const Eigen::Quaterniond p = Eigen::Quaterniond(0, w.x(), w.y(), w.z()) * q;
    return Eigen::Vector4d(0.5 * p.coeffs());
  };
  auto add = [](const Eigen::Quaterniond& q, const Eigen::Vector4d& k, double h) {
    Eigen::Quaterniond r;
    r.coeffs() = q.coeffs() + h * k;
    return r;
  };
  Eigen::Quaterniond q(sc.H_IB0.R);
  const double T = e.phases.t_f1;
  const int steps = static_cast<int>(std::lround(T / 1e-3));
  const double h = T / steps;
  for (int s = 0; s < steps; ++s) {
    const double t = s * h;
    const Eigen::Vector4d k1 = qdot(q, omega(t, q));
    const Eigen::Quaterniond q2 = add(q, k1, h / 2);
    const Eigen::Vector4d k2 = qdot(q2, omega(t + h / 2, q2.normalized()));
    const Eigen::Quaterniond q3 = add(q, k2, h / 2);
    const Eigen::Vector4d k3 = qdot(q3, omega(t + h / 2, q3.normalized()));
    const Eigen::Quaterniond q4 = add(q, k3, h);
    const Eigen::Vector4d k4 = qdot(q4, omega(std::min(t + h, T), q4.normalized()));
    q.coeffs() += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
    q.normalize();
  }
  // Base position from the system CoM, fixed in I at zero momentum.
  dynamics::forward_kinematics(model, d, sc.H_IB0, sc.q_init);
  dynamics::center_of_mass(model, d);
  const Eigen::Vector3d c0 = d.com;
  EXPECT_EQ(e.approach.evaluate(T, ref), synthesizer::Result::Ok);
  dynamics::forward_kinematics(model, d, dynamics::SE3(q.toRotationMatrix(), Eigen::Vector3d::Zero()), ref.q);
  dynamics::center_of_mass(model, d);
  base = dynamics::SE3(q.toRotationMatrix(), c0 - d.com);
  dynamics::forward_kinematics(model, d, base, ref.q);
  ee = d.frame_pose[static_cast<size_t>(m.end_effector_frame)];
}

// At rest (the tumbling keys: test_acceptance.cpp).
TEST(Plan, AtRestIsUsableReproducibleAndReplays) {
  const auto& f = fixture();
  const Eigen::Vector3d key = Eigen::Vector3d::Zero();
  const PlanResult r = plan_entry(f.sc, f.models, key, 0);
  const synthesizer::Entry& e = r.entry;
  ASSERT_TRUE(synthesizer::is_usable(e.status)) << r.failure;
  EXPECT_TRUE(r.approach.stats.succeeded());
  EXPECT_TRUE(r.rigidization.stats.succeeded());
  EXPECT_TRUE(synthesizer::find_problems(e, 3).empty());

  // The outside re-check of the entry as stored (tests/common/entry_recheck.hpp): read back from a
  // database file, sampled through the synthesizer at 10x the via density and more, every joint
  // limit, the camera band and pixel bounds, E at the pre-grasp pose at t_f1 (1 mm / 0.1 deg) and at
  // G at t_f2 (2 cm / 1 deg), all recomputed from the dynamics, not from the planner's flags.
  const tumblegrasp::test::TempDir dir("tumblegrasp-plan");
  tumblegrasp::test::write_single_entry_database(dir.file("rest.db"), f.sc, e);
  const auto check = tumblegrasp::test::recheck_stored_entry(dir.file("rest.db"), 0);
  EXPECT_TRUE(check.ok()) << check.summary();
  std::cout << "outside re-check: " << check.summary() << "\n";

  ApproachProblem p(f.sc, f.models, key);
  const ApproachSample end = p.sample(r.approach.x, {p.duration()}).front();

  // Independent re-simulation of the stored approach joint trajectory: base and EE pose at t_f1.
  dynamics::SE3 base, ee;
  resimulate(f.models, f.sc, e, base, ee);
  EXPECT_LE((base.p - end.H_IB.p).norm(), 1e-3);
  EXPECT_LE((ee.p - end.H_IE.p).norm(), 1e-3);
  EXPECT_LE(Eigen::AngleAxisd(ee.R.transpose() * end.H_IE.R).angle(), 0.1 * M_PI / 180.0);
  std::cout << "re-simulation at t_f1: base " << (base.p - end.H_IB.p).norm() << " m, EE " << (ee.p - end.H_IE.p).norm()
            << " m\n";

  // Determinism: the same scenario and seed give a bit-identical entry.
  const PlanResult again = plan_entry(f.sc, f.models, key, 0);
  const synthesizer::Entry& a = again.entry;
  EXPECT_EQ(a.status, e.status);
  EXPECT_EQ(a.cost, e.cost);
  EXPECT_TRUE(a.approach.t == e.approach.t && a.approach.q == e.approach.q && a.approach.qd == e.approach.qd &&
              a.approach.position_ge == e.approach.position_ge &&
              a.approach.quaternion_ge_wxyz == e.approach.quaternion_ge_wxyz &&
              a.approach.twist_ge == e.approach.twist_ge);
  EXPECT_TRUE(a.tracking.q == e.tracking.q && a.tracking.qd == e.tracking.qd &&
              a.tracking.position_ge == e.tracking.position_ge);
  EXPECT_TRUE(a.rigidization.parameters == e.rigidization.parameters &&
              a.rigidization.q_start == e.rigidization.q_start && a.rigidization.qd_start == e.rigidization.qd_start);
}

// Contradictory limits (a velocity bound the approach cannot meet) end in an unusable entry with the
// solver's status recorded, never an exception or a usable-looking result.
TEST(Plan, ContradictoryLimitsGiveAnUnusableEntry) {
  const auto& f = fixture();
  Scenario sc = f.sc;
  sc.planner.velocity_fraction = 1e-4;  // 1.7e-4 rad/s: the arm cannot reach the pre-grasp pose in 15 s
  sc.planner.max_iter = 60;
  sc.planner.starts = 1;
  const PlanResult r = plan_entry(sc, f.models, Eigen::Vector3d::Zero(), 0);
  EXPECT_FALSE(synthesizer::is_usable(r.entry.status));
  EXPECT_FALSE(r.failure.empty());
  EXPECT_TRUE(r.entry.approach.empty());
  EXPECT_NE(r.approach.stats.solver_status, 0);
  // The structured record: the approach's solver status, with the worst row at the point returned.
  const synthesizer::FailureRecord& fr = r.entry.failure_record;
  EXPECT_TRUE(fr == r.failure_record);
  EXPECT_EQ(fr.phase, synthesizer::FailurePhase::Approach);
  EXPECT_EQ(fr.solver_status, r.approach.stats.ipopt_status_name);
  // No point meets a velocity bound of 1.7e-4 rad/s over this distance, so Ipopt must not claim a
  // solution (it reports Infeasible_Problem_Detected): the record is the solver's status. A solver
  // that "succeeded" here would be a bug, whatever the re-check then recorded.
  EXPECT_FALSE(r.approach.stats.succeeded()) << r.approach.stats.ipopt_status_name;
  EXPECT_EQ(fr.kind, synthesizer::FailureKind::SolverStatus) << synthesizer::describe(fr);
  EXPECT_EQ(fr.constraint, r.approach.stats.worst_constraint);
  ASSERT_GE(r.approach.stats.worst_row, 0);
  const ApproachProblem ap(sc, f.models, Eigen::Vector3d::Zero());
  const ConstraintRow& row = ap.constraint_rows()[static_cast<std::size_t>(r.approach.stats.worst_row)];
  EXPECT_EQ(fr.index, row.index);
  EXPECT_EQ(fr.t, row.t);
  EXPECT_NEAR(std::abs(fr.value - fr.bound), r.approach.stats.max_constraint_violation,
              1e-12 * (1 + std::abs(fr.value)));
  ASSERT_EQ(r.starts.size(), 1u);
  EXPECT_TRUE(r.starts[0].failure_record == fr);
  std::cout << "contradictory limits: " << synthesizer::describe(fr) << "\n";
  EXPECT_THROW(plan_entry(f.sc, f.models, Eigen::Vector3d(NAN, 0, 0), 0), Error);
}

TEST(Plan, UnreachableTargetGivesAnInfeasibleEntry) {
  const auto& f = fixture();
  Scenario sc = f.sc;
  sc.H_IT0.p.x() += 1.5;     // G 2.1 m from the shoulder: the arm (with the gripper) reaches 1.05 m
  sc.planner.max_iter = 40;  // Ipopt does not prove infeasibility here; it stops with the pose error left
  sc.planner.starts = 2;     // both fail: the entry keeps the first start's record and lists both reasons
  const PlanResult r = plan_entry(sc, f.models, Eigen::Vector3d::Zero(), 0);
  EXPECT_EQ(r.entry.multistart.starts, 2);
  EXPECT_EQ(r.entry.multistart.feasible_starts, 0);
  EXPECT_EQ(r.entry.multistart.best_start, -1);
  EXPECT_NE(r.failure.find("start 1: approach"), std::string::npos) << r.failure;
  EXPECT_NE(r.failure.find("start 2: approach"), std::string::npos) << r.failure;
  std::cout << "unreachable: " << synthesizer::to_string(r.entry.status) << " after " << r.approach.stats.iterations
            << " iterations, " << r.failure << "\n";
  EXPECT_FALSE(synthesizer::is_usable(r.entry.status));
  EXPECT_TRUE(r.entry.status == synthesizer::EntryStatus::Infeasible ||
              r.entry.status == synthesizer::EntryStatus::SolverFailed)
      << synthesizer::to_string(r.entry.status);
  EXPECT_NE(r.failure.find("approach"), std::string::npos) << r.failure;
  EXPECT_NE(r.approach.stats.solver_status, 0);
  EXPECT_TRUE(r.entry.approach.empty());
  EXPECT_EQ(r.entry.rigidization.num_parameters(), 0);
  EXPECT_GT(r.approach.stats.max_constraint_violation, 0.1);  // the terminal pose stays far from the pre-grasp
  // The entry keeps the first start's record: the approach, its worst row a terminal one.
  const synthesizer::FailureRecord& fr = r.entry.failure_record;
  ASSERT_EQ(r.starts.size(), 2u);
  EXPECT_TRUE(fr == r.starts[0].failure_record);
  EXPECT_FALSE(r.starts[1].failure_record.empty());
  EXPECT_EQ(fr.phase, synthesizer::FailurePhase::Approach);
  EXPECT_EQ(fr.solver_status, r.approach.stats.ipopt_status_name);
  EXPECT_EQ(fr.constraint.rfind("terminal.", 0), 0u) << fr.constraint;
  EXPECT_DOUBLE_EQ(fr.t, sc.t_approach);
  EXPECT_NEAR(std::abs(fr.value - fr.bound), r.approach.stats.max_constraint_violation, 1e-9);
  std::cout << "unreachable: " << synthesizer::describe(fr) << "\n";
}

}  // namespace
}  // namespace tumblegrasp::planner
