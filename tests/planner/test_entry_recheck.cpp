// The outside re-check itself (tests/common/entry_recheck.hpp): a hand-made entry whose stored
// joint samples all keep the limits but whose interpolation between two of them does not must be
// caught there, through the database file; the same entry without the overshoot must pass.
#include <gtest/gtest.h>

#include "../common/entry_recheck.hpp"
#include "../common/temp_dir.hpp"
#include "fixture.hpp"
#include "tumblegrasp/database/database.hpp"

namespace tumblegrasp::planner {
namespace {

namespace sy = synthesizer;
using test::Fixture;

// At rest, the arm still at q_init with joint `j` 0.01 rad below its upper limit for the whole
// maneuver (E is not at G, so the camera and pose checks are switched off), except that the
// approach samples at 7 s and 8 s carry rates +`rate` and -`rate` for joint j: the cubic Hermite
// between them peaks at q_max - 0.01 + rate / 4 at 7.5 s, while every sample keeps the limit.
sy::Entry still_entry(const Fixture& f, int j, double rate) {
  const Scenario& sc = f.sc;
  const int n = f.models.chaser.n_joints;
  sy::Entry e;
  e.grid_index = 0;
  e.key = Eigen::Vector3d::Zero();
  e.status = sy::EntryStatus::Optimal;
  e.cost = 1.0;
  e.max_constraint_violation = 0.0;
  e.phases = {sc.t_approach, sc.t_approach + sc.t_tracking, sc.t_rigidization};
  e.target = {f.models.target.mass, f.models.target.principal_inertia};
  Eigen::VectorXd q = sc.q_init;
  q[j] = f.models.chaser.q_max[j] - 0.01;
  auto fill = [&](sy::SampledReference& r, double t0, double t1, int samples) {
    r.t = Eigen::VectorXd::LinSpaced(samples, t0, t1);
    r.position_ge = Eigen::Matrix3Xd::Zero(3, samples);
    r.quaternion_ge_wxyz = Eigen::Matrix4Xd::Zero(4, samples);
    r.quaternion_ge_wxyz.row(0).setOnes();
    r.twist_ge = sy::Matrix6Xd::Zero(6, samples);
    r.q = q.replicate(1, samples);
    r.qd = Eigen::MatrixXd::Zero(n, samples);
  };
  fill(e.approach, 0.0, sc.t_approach, 16);
  fill(e.tracking, e.phases.t_f1, e.phases.t_f2, 8);
  e.approach.qd(j, 7) = rate;
  e.approach.qd(j, 8) = -rate;
  e.rigidization.duration = sc.t_rigidization;
  e.rigidization.q_start = q;
  e.rigidization.qd_start = Eigen::VectorXd::Zero(n);
  e.rigidization.parameters = q.replicate(1, sc.planner.rigidization.free_parameters);
  return e;
}

std::string store(const Fixture& f, const sy::Entry& e, const tumblegrasp::test::TempDir& dir) {
  const std::string path = dir.file("entry.db");
  tumblegrasp::test::write_single_entry_database(path, f.sc, e);
  return path;
}

tumblegrasp::test::RecheckOptions joints_only() {
  tumblegrasp::test::RecheckOptions o;
  o.check_camera = false;
  o.check_poses = false;
  return o;
}

TEST(EntryRecheck, CatchesAJointLimitViolationBetweenStoredSamples) {
  const auto& f = test::fixture();
  const int j = 3;
  const double rate = 0.1;  // peak 0.025 above the samples: 0.015 rad past the limit at 7.5 s
  const sy::Entry e = still_entry(f, j, rate);
  const double q_max = f.models.chaser.q_max[j];
  // Every stored sample keeps the limit ...
  ASSERT_LT(e.approach.q.row(j).maxCoeff(), q_max);
  // ... read back from the database file, the re-check finds the violation between them.
  tumblegrasp::test::TempDir dir("tumblegrasp-recheck");
  const auto r = tumblegrasp::test::recheck_stored_entry(store(f, e, dir), 0, joints_only());
  EXPECT_TRUE(r.caught("approach", "q[" + std::to_string(j) + "]")) << r.summary();
  // Caught at every instant checked where the interpolant is past the limit: the quarter points
  // 7.25, 7.5, 7.75 s of the stored interval and the 0.1 s grid (10x the 1 s via spacing)
  // 7.2 ... 7.8 s, 9 in all (the limit is passed on (7.11, 7.89) s).
  EXPECT_EQ(r.violation_count, 9) << r.summary();
  for (const auto& v : r.violations) {
    EXPECT_EQ(v.what, "q[" + std::to_string(j) + "]") << r.summary();
    EXPECT_GT(v.t, 7.0);
    EXPECT_LT(v.t, 8.0);
  }
  EXPECT_EQ(r.worst.what, "q[" + std::to_string(j) + "]");
  EXPECT_NEAR(r.worst.value - q_max, 0.015, 1e-3);  // at 7.5 s, a sample of the 4 per stored interval
  EXPECT_NEAR(r.worst.t, 7.5, 1e-9);
  // The sampling is at least 10x the approach's via density.
  EXPECT_LE(r.min_sample_spacing, f.sc.t_approach / (10.0 * f.sc.planner.approach.via_points) + 1e-12);
}

TEST(EntryRecheck, PassesTheSameEntryWithoutTheOvershoot) {
  const auto& f = test::fixture();
  const auto r = tumblegrasp::test::recheck_entry(f.sc, f.models, still_entry(f, 3, 0.0), joints_only());
  EXPECT_TRUE(r.ok()) << r.summary();
  EXPECT_GT(r.samples, 10 * (f.sc.planner.approach.via_points + f.sc.planner.rigidization.via_points));
  EXPECT_NEAR(r.worst.value, f.models.chaser.q_max[3] - 0.01, 1e-12);  // the closest approach: 0.01 rad
}

TEST(EntryRecheck, CatchesATorqueLimitInTheRigidization) {
  const auto& f = test::fixture();
  sy::Entry e = still_entry(f, 3, 0.0);
  // Joint 0 swings 1 rad out and back within the 5 s: far more torque than the URDF allows for
  // the arm with the Target attached.
  const int nb = static_cast<int>(e.rigidization.parameters.cols());
  e.rigidization.parameters(0, nb / 2) += 1.0;
  const auto r = tumblegrasp::test::recheck_entry(f.sc, f.models, e, joints_only());
  bool torque = false;
  for (const auto& v : r.violations) torque |= v.phase == "rigidization" && v.what.rfind("tau[", 0) == 0;
  EXPECT_TRUE(torque) << r.summary();
}

}  // namespace
}  // namespace tumblegrasp::planner
