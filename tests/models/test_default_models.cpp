// The bundled default scenario is usable: the grasp point G (and the pre-grasp point 0.10 m back
// along -z_G) stays inside the arm's reach during approach and tracking for every tumble axis at
// rates up to the scenario's maximum, propagated with the torque-free Target dynamics.
#include <gtest/gtest.h>

#include <cstdio>

#include "tumblegrasp/dynamics/dynamics.hpp"
#include "tumblegrasp/planner/scenario.hpp"

namespace tumblegrasp {
namespace {

using namespace dynamics;

TEST(DefaultModels, GraspPointReachableForEveryTumbleAxis) {
  const planner::Scenario sc = planner::default_scenario();
  const planner::ScenarioModels m = planner::load_models(sc);
  Data data(m.chaser);
  forward_kinematics(m.chaser, data, sc.H_IB0, sc.q_init);
  const int shoulder_body = m.chaser.joint_id("iiwa_joint_2") + 1;
  ASSERT_GT(shoulder_body, 0);
  const Eigen::Vector3d shoulder = data.body_pose[shoulder_body].p;
  // The arm's reach: shoulder to E with the arm stretched (q = 0 puts every link on one line).
  Data straight(m.chaser);
  forward_kinematics(m.chaser, straight, sc.H_IB0, Eigen::VectorXd::Zero(m.chaser.n_joints));
  const double reach =
      (straight.frame_pose[static_cast<size_t>(m.end_effector_frame)].p - straight.body_pose[shoulder_body].p).norm();
  const double t_end = sc.t_approach + sc.t_tracking;
  const int n_axes = 500;
  double d_min = 1e9, d_max = 0.0;
  for (double rate : {0.0, 0.5 * sc.max_tumble_rate, sc.max_tumble_rate}) {
    double rate_min = 1e9, rate_max = 0.0;
    for (int k = 0; k < n_axes; ++k) {
      // Fibonacci sphere: evenly spread axes.
      const double z = 1.0 - 2.0 * (k + 0.5) / n_axes, r = std::sqrt(1.0 - z * z);
      const double phi = k * M_PI * (3.0 - std::sqrt(5.0));
      TargetState s;
      s.H_IT = sc.H_IT0;
      s.v_com = sc.target_velocity;
      s.omega_T = rate * Eigen::Vector3d(r * std::cos(phi), r * std::sin(phi), z);
      for (double t = 0.0; t <= t_end + 1e-9; t += 0.5) {
        const TargetState st = propagate_target(m.target, s, t, 0.05);
        SE3 H_IG;
        Eigen::Matrix<double, 6, 1> twist;
        target_frame_motion(m.target, st, m.grasp_frame, H_IG, twist);
        const Eigen::Vector3d pre = H_IG.p - 0.10 * H_IG.R.col(2);
        for (const Eigen::Vector3d& p : {H_IG.p, pre}) {
          const double d = (p - shoulder).norm();
          rate_min = std::min(rate_min, d);
          rate_max = std::max(rate_max, d);
          ASSERT_GE(d, 0.45) << "rate " << rate << " axis " << s.omega_T.transpose() << " t " << t;
          // Necessary, not sufficient: near -y of T at 2 deg/s G comes within 0.025 m of the
          // stretched reach (models/README.md, "Reachability").
          ASSERT_LE(d, reach) << "rate " << rate << " axis " << s.omega_T.transpose() << " t " << t << " (reach "
                              << reach << " m)";
        }
      }
    }
    std::printf("rate %.1f deg/s: shoulder distance of G and the pre-grasp point in [%.4f, %.4f] m (reach %.4f m)\n",
                rate * 180.0 / M_PI, rate_min, rate_max, reach);
    d_min = std::min(d_min, rate_min);
    d_max = std::max(d_max, rate_max);
  }
  RecordProperty("shoulder_distance_min_m", std::to_string(d_min));
  RecordProperty("shoulder_distance_max_m", std::to_string(d_max));
}

TEST(DefaultModels, InitialConfigurationIsInsideLimitsWithMargin) {
  const planner::Scenario sc = planner::default_scenario();
  const planner::ScenarioModels m = planner::load_models(sc);
  for (int j = 0; j < m.chaser.n_joints; ++j) {
    const double range = m.chaser.q_max[j] - m.chaser.q_min[j];
    EXPECT_GT(sc.q_init[j] - m.chaser.q_min[j], 0.05 * range) << m.chaser.joint_names[j];
    EXPECT_GT(m.chaser.q_max[j] - sc.q_init[j], 0.05 * range) << m.chaser.joint_names[j];
  }
  // The bus is the heavy part: a servicer of a few hundred kg carrying a ~25 kg arm.
  EXPECT_GT(m.chaser.bodies[0].mass, 200.0);
  EXPECT_LT(m.chaser.total_mass() - m.chaser.bodies[0].mass, 60.0);
}

}  // namespace
}  // namespace tumblegrasp
