// Visual servo + Cartesian impedance on J_g, closed on the plant before the grasp (zero momentum,
// exact models): regulation to a fixed pose, and tracking of a tumbling grasp frame through the
// servo with an exact estimate.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>

#include <Eigen/SVD>

#include "test_support.hpp"
#include "tumblegrasp/control/impedance.hpp"
#include "tumblegrasp/control/target_ekf.hpp"
#include "tumblegrasp/simulation/plant.hpp"

namespace tumblegrasp::control {
namespace {

using namespace testing;
constexpr double kDeg = M_PI / 180.0;

TEST(PoseError, IsTheRotationVectorForSmallAnglesInI) {
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Eigen::Vector3d phi(1e-4, -2e-4, 3e-4);
  const dynamics::SE3 H1(Eigen::AngleAxisd(phi.norm(), phi.normalized()).toRotationMatrix() * R,
                         Eigen::Vector3d(1, 2, 3));
  const dynamics::SE3 H2(R, Eigen::Vector3d(0.5, 2, 3));
  const Vector6d e = pose_error(H1, H2);
  EXPECT_NEAR(e[0], 0.5, 1e-15);
  EXPECT_LT((e.tail<3>() - phi).norm(), 1e-10);
}

simulation::Plant free_plant(const dynamics::TargetState& ts) {
  simulation::Plant p(chaser(), ee_frame(), target());
  p.reset(dynamics::SE3::Identity(), grasp_configuration(), Eigen::VectorXd::Zero(7), ts);
  return p;
}

void measure(simulation::Plant& p, MeasuredState& s) {
  s.H_IB = p.base_pose();
  s.q = p.q();
  s.qd = p.qd();
  s.momentum = p.chaser_momentum();
}

// The chaser with the Target 5 m away (out of reach), and E's pose at the start.
simulation::Plant far_target_plant(dynamics::SE3& H_IE) {
  dynamics::TargetState far;
  far.H_IT.p << 5, 0, 0;
  simulation::Plant p = free_plant(far);
  Vector6d tw;
  p.ee_motion(H_IE, tw);
  return p;
}

TEST(CartesianImpedance, RegulatesToAFixedPose) {
  dynamics::SE3 H_IE;
  simulation::Plant p = far_target_plant(H_IE);
  CartesianImpedance imp(chaser(), ee_frame(), CartesianImpedanceConfig{});
  CartesianImpedanceInput in = make_impedance_input(7);
  in.H_desired = dynamics::SE3(Eigen::AngleAxisd(3 * kDeg, Eigen::Vector3d(0, 1, 0)).toRotationMatrix() * H_IE.R,
                               H_IE.p + Eigen::Vector3d(0.02, -0.01, 0.01));
  in.q_ref = p.q();
  CartesianImpedanceOutput out = imp.make_output();
  for (int k = 0; k < 5000; ++k) {
    measure(p, in.state);
    ASSERT_EQ(imp.update(in, out), Result::Ok);
    ASSERT_FALSE(out.saturated);
    p.step(1e-3, out.tau);
  }
  measure(p, in.state);
  ASSERT_EQ(imp.update(in, out), Result::Ok);
  std::printf("regulation after 5 s: %.2e m, %.2e rad; |xdot_e| %.2e\n", out.pose_error.head<3>().norm(),
              out.pose_error.tail<3>().norm(), out.ee_twist.norm());
  EXPECT_LT(out.pose_error.head<3>().norm(), 1e-5);
  EXPECT_LT(out.pose_error.tail<3>().norm(), 1e-4);
  EXPECT_LT(p.chaser_momentum().norm(), 1e-9) << "joint torques keep the momentum zero";
}

// The Target tumbles at about 1 deg/s with G 0.15 m in front of E; the reference holds E 10 cm
// before G (constant H_ge,ref). The EKF's place is taken by the exact state (the servo's own
// behaviour is under test); a camera sample every 50 ms resets the virtual frame. (At 2 deg/s this
// start drives the elbow straight within 6 s: J_g's smallest singular value falls from 0.16 to
// 0.001 and tracking is lost, a limit of the test's unplanned motion, not of the law.)
TEST(VisualServoImpedance, TracksATumblingGraspFrame) {
  simulation::Plant probe = free_plant(dynamics::TargetState{});
  dynamics::SE3 H_IE;
  Vector6d tw;
  probe.ee_motion(H_IE, tw);
  const dynamics::SE3 H_TG = target().frames[target().frame_id("grasp")].placement;
  dynamics::TargetState ts;
  const dynamics::SE3 H_EG0(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.0, 0.0, 0.15));
  ts.H_IT = H_IE * H_EG0 * H_TG.inverse();
  ts.omega_T = Eigen::Vector3d(0.5, -0.5, 0.75) * kDeg;
  simulation::Plant p = free_plant(ts);

  VisualServoConfig vcfg;
  vcfg.reset_on_sample = true;  // the paper's form; the default (no reset) is 3x closer
  VisualServo servo(vcfg);
  CartesianImpedance imp(chaser(), ee_frame(), CartesianImpedanceConfig{});
  VisualServoInput sin;
  sin.reference = synthesizer::make_reference_sample(7);
  sin.reference.position_ge << 0.0, 0.0, -0.10;  // E 10 cm before G along z_G, same orientation
  sin.reference.quaternion_ge_wxyz << 1, 0, 0, 0;
  sin.reference.twist_ge.setZero();
  VisualServoOutput sout;
  CartesianImpedanceInput in = make_impedance_input(7);
  in.q_ref = p.q();
  CartesianImpedanceOutput out = imp.make_output();
  const int frame_g = target().frame_id("grasp");
  double max_late_p = 0.0, max_late_a = 0.0;
  for (int k = 0; k < 6000; ++k) {
    dynamics::SE3 H_IG;
    Vector6d twist_G;
    p.target_frame_motion(frame_g, H_IG, twist_G);
    p.ee_motion(sin.H_IE, tw);
    sin.H_IG = H_IG;
    sin.twist_G = twist_G;
    sin.new_sample = (k % 50 == 0);
    ASSERT_EQ(servo.update(sin, sout), Result::Ok);
    measure(p, in.state);
    in.H_desired = sout.H_virtual;
    in.twist_desired = sout.twist_virtual;
    ASSERT_EQ(imp.update(in, out), Result::Ok);
    ASSERT_FALSE(out.saturated) << "k " << k;
    if (k >= 4000) {
      const Vector6d e = pose_error(sout.H_desired, sin.H_IE);
      max_late_p = std::max(max_late_p, e.head<3>().norm());
      max_late_a = std::max(max_late_a, e.tail<3>().norm());
    }
    p.step(1e-3, out.tau);
  }
  std::printf("servo tracking over 4-6 s: max %.2e m, %.2e deg from H_e,des\n", max_late_p, max_late_a / kDeg);
  EXPECT_LT(max_late_p, 1e-3);
  EXPECT_LT(max_late_a, 0.1 * kDeg);
}

// Joint-limit repulsion in the null space (exact models, E held at a fixed pose, limit priority
// off to isolate the repulsion): the posture reference pulls the joint that moves most in the
// arm's self-motion 30 deg towards a limit 5 deg away. Without the repulsion the self-motion
// carries the joint over the limit; with the default repulsion it stays inside, and E stays where
// the task wants it.
struct LimitRun {
  double max_over = -1e9;           // max of (q_k - limit) over the run, signed towards the limit (rad); > 0: crossed
  double max_p = 0.0, max_a = 0.0;  // max pose error of E over the run (m, rad)
  bool saturated = false;
};

LimitRun run_limit_case(const CartesianImpedanceConfig& base, int joint, double limit_offset,
                        const Eigen::VectorXd& dq_ref, const dynamics::SE3& dH, int steps) {
  dynamics::SE3 H_IE;
  simulation::Plant p = far_target_plant(H_IE);
  const double dir = limit_offset > 0 ? 1.0 : -1.0;
  CartesianImpedanceConfig cfg = base;
  cfg.q_min = chaser().q_min;
  cfg.q_max = chaser().q_max;
  const double limit = p.q()[joint] + limit_offset;
  (dir > 0 ? cfg.q_max : cfg.q_min)[joint] = limit;
  CartesianImpedance imp(chaser(), ee_frame(), cfg);
  CartesianImpedanceInput in = make_impedance_input(7);
  in.H_desired = dynamics::SE3(dH.R * H_IE.R, H_IE.p + dH.p);
  in.q_ref = p.q() + dq_ref;
  CartesianImpedanceOutput out = imp.make_output();
  LimitRun r;
  for (int k = 0; k < steps; ++k) {
    measure(p, in.state);
    EXPECT_EQ(imp.update(in, out), Result::Ok);
    r.saturated = r.saturated || out.saturated;
    r.max_over = std::max(r.max_over, dir * (p.q()[joint] - limit));
    r.max_p = std::max(r.max_p, out.pose_error.head<3>().norm());
    r.max_a = std::max(r.max_a, out.pose_error.tail<3>().norm());
    p.step(1e-3, out.tau);
  }
  return r;
}

CartesianImpedanceConfig limits_off() {
  CartesianImpedanceConfig c;
  c.limit_stiffness = c.limit_damping = 0.0;
  c.limit_priority_distance = 0.0;
  return c;
}

TEST(CartesianImpedance, NullSpaceRepulsionKeepsAJointOffItsLimitWithoutDisturbingTheTask) {
  // The self-motion: the kernel of J_g at the start; its largest joint component.
  simulation::Plant p = free_plant(dynamics::TargetState{});
  FreeFloatingTerms t(chaser());
  MeasuredState s0 = make_measured_state(7);
  measure(p, s0);
  free_floating_terms(chaser(), ee_frame(), s0, t);
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(t.J_g, Eigen::ComputeFullV);
  const Eigen::VectorXd n = svd.matrixV().col(6);
  int joint = 0;
  n.cwiseAbs().maxCoeff(&joint);
  const double dir = n[joint] > 0 ? 1.0 : -1.0;
  Eigen::VectorXd dq = Eigen::VectorXd::Zero(7);
  dq[joint] = dir * 30 * kDeg;
  const dynamics::SE3 hold = dynamics::SE3::Identity();
  const CartesianImpedanceConfig off = limits_off();
  CartesianImpedanceConfig on = off;
  on.limit_stiffness = CartesianImpedanceConfig{}.limit_stiffness;
  on.limit_damping = CartesianImpedanceConfig{}.limit_damping;
  const LimitRun a = run_limit_case(off, joint, dir * 5 * kDeg, dq, hold, 8000);
  const LimitRun b = run_limit_case(on, joint, dir * 5 * kDeg, dq, hold, 8000);
  std::printf(
      "joint %d, limit 5 deg away, posture reference 30 deg beyond it: without repulsion %.3f deg past the limit, "
      "E within %.2e m, %.2e rad; with it %.3f deg inside, E within %.2e m, %.2e rad\n",
      joint + 1, a.max_over / kDeg, a.max_p, a.max_a, -b.max_over / kDeg, b.max_p, b.max_a);
  EXPECT_GT(a.max_over, 1.0 * kDeg) << "the case must cross the limit without the repulsion";
  EXPECT_LT(b.max_over, -0.5 * kDeg) << "the repulsion keeps the joint inside";
  EXPECT_FALSE(b.saturated);
  // The task is not traded: E stays within 0.05 mm and 0.002 deg of its set point (measured
  // 5.5e-6 m, 1.9e-4 deg: the discrete-time residue of the null-space torque; the same case without
  // the repulsion, whose self-motion runs 11 deg further, leaves E 3.6 mm off).
  EXPECT_LT(b.max_p, 5e-5);
  EXPECT_LT(b.max_a, 0.002 * kDeg);
}

// Limit priority: a set point the elbow cannot reach without passing a limit 1.5 deg away (the
// self-motion cannot help: joint 4 sets the shoulder-wrist distance). Without the priority the
// impedance drives it over; with it the joint stops inside and E gives way instead.
TEST(CartesianImpedance, LimitPriorityHoldsAJointTheTaskDrivesIntoItsLimit) {
  const int joint = 3;
  // Which way does the elbow go for a 3 cm move of E towards the base? Measure it unconstrained.
  const dynamics::SE3 move(Eigen::Matrix3d::Identity(), Eigen::Vector3d(-0.03, 0.0, -0.03));
  const Eigen::VectorXd no_dq = Eigen::VectorXd::Zero(7);
  const CartesianImpedanceConfig off = limits_off();
  const LimitRun probe_up = run_limit_case(off, joint, 10.0, no_dq, move, 3000);  // far limits: the motion
  const LimitRun probe_down = run_limit_case(off, joint, -10.0, no_dq, move, 3000);
  // max_over = dir (q - limit); with the limit 10 rad away this is the largest excursion minus 10.
  const double up = probe_up.max_over + 10.0, down = probe_down.max_over + 10.0;
  const double dir = up > down ? 1.0 : -1.0;
  const double travel = std::max(up, down);
  ASSERT_GT(travel, 3 * kDeg) << "the move must drive the elbow a few degrees";
  CartesianImpedanceConfig on = off;
  on.limit_priority_distance = CartesianImpedanceConfig{}.limit_priority_distance;
  const LimitRun a = run_limit_case(off, joint, dir * 1.5 * kDeg, no_dq, move, 3000);
  const LimitRun b = run_limit_case(on, joint, dir * 1.5 * kDeg, no_dq, move, 3000);
  std::printf(
      "elbow travel %.2f deg for the move; limit 1.5 deg away: without priority %.3f deg past it, with it %.3f deg "
      "inside, E off its set point by up to %.1f mm, %.2f deg\n",
      travel / kDeg, a.max_over / kDeg, -b.max_over / kDeg, b.max_p * 1e3, b.max_a / kDeg);
  EXPECT_GT(a.max_over, 1.0 * kDeg);
  EXPECT_LT(b.max_over, -0.25 * kDeg) << "held near limit_hold_distance (0.5 deg) inside";
}

// Two joints held at once (elbow at its upper, joint 6 at its lower limit, both inside the hold
// distance, at rest) while the set point pulls E 3 cm away: the joint accelerations the torque
// produces (exact model, M_hat qdd = tau - h_tilde) are exactly the hold law's for both joints.
TEST(CartesianImpedance, LimitPriorityHoldsTwoJointsExactly) {
  CartesianImpedanceConfig cfg;
  CartesianImpedance imp(chaser(), ee_frame(), cfg);
  CartesianImpedanceInput in = make_impedance_input(7);
  in.state.q = grasp_configuration();
  in.state.q[3] = chaser().q_max[3] - 0.3 * kDeg;
  in.state.q[5] = chaser().q_min[5] + 0.2 * kDeg;
  in.q_ref = in.state.q;
  CartesianImpedanceOutput out = imp.make_output();
  ASSERT_EQ(imp.update(in, out), Result::Ok);  // measures H_IE
  in.H_desired = dynamics::SE3(out.H_IE.R, out.H_IE.p + Eigen::Vector3d(0.02, -0.02, 0.01));
  ASSERT_EQ(imp.update(in, out), Result::Ok);
  ASSERT_FALSE(out.saturated);
  EXPECT_EQ(out.limits_held, 2);
  FreeFloatingTerms t(chaser());
  free_floating_terms(chaser(), ee_frame(), in.state, t);
  const Eigen::VectorXd qdd = t.M_hat().llt().solve(out.tau - t.h);
  const double wl = cfg.limit_priority_bandwidth, d1 = cfg.limit_hold_distance;
  const double a4 = std::min(-wl * wl * (in.state.q[3] - (chaser().q_max[3] - d1)), 0.0);
  const double a6 = std::max(-wl * wl * (in.state.q[5] - (chaser().q_min[5] + d1)), 0.0);
  std::printf("held: qdd_4 %.6f (law %.6f), qdd_6 %.6f (law %.6f) rad/s^2\n", qdd[3], a4, qdd[5], a6);
  EXPECT_NEAR(qdd[3], a4, 1e-9);
  EXPECT_NEAR(qdd[5], a6, 1e-9);
  EXPECT_LT(a4, 0.0);
  EXPECT_GT(a6, 0.0);
}

TEST(VisualServoImpedance, RejectBadInput) {
  VisualServo servo(VisualServoConfig{});
  VisualServoInput sin;
  sin.reference = synthesizer::make_reference_sample(7);
  VisualServoOutput sout;
  EXPECT_EQ(servo.update(sin, sout), Result::Ok);
  sin.dt = 0.0;
  EXPECT_EQ(servo.update(sin, sout), Result::ErrorInvalidInput);
  VisualServoConfig bad;
  bad.gain[4] = 0.0;
  EXPECT_THROW(VisualServo{bad}, Error);
  CartesianImpedanceConfig cbad;
  cbad.damping[0] = -1.0;
  EXPECT_THROW(CartesianImpedance(chaser(), ee_frame(), cbad), Error);
  CartesianImpedanceConfig lbad;
  lbad.limit_activation = 0.0;
  EXPECT_THROW(CartesianImpedance(chaser(), ee_frame(), lbad), Error);
  lbad = CartesianImpedanceConfig{};
  lbad.q_max = Eigen::VectorXd::Zero(3);
  EXPECT_THROW(CartesianImpedance(chaser(), ee_frame(), lbad), Error);
  CartesianImpedance imp(chaser(), ee_frame(), CartesianImpedanceConfig{});
  CartesianImpedanceInput in = make_impedance_input(7);
  CartesianImpedanceOutput out = imp.make_output();
  in.state.q = grasp_configuration();
  EXPECT_EQ(imp.update(in, out), Result::Ok);
  in.qdd_ff[1] = std::nan("");
  EXPECT_EQ(imp.update(in, out), Result::ErrorInvalidInput);
  static_assert(noexcept(imp.update(in, out)));
  static_assert(noexcept(servo.update(sin, sout)));
}

}  // namespace
}  // namespace tumblegrasp::control
