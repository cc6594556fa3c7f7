// Visual servo + Cartesian impedance on J_g, closed on the plant before the grasp (zero momentum,
// exact models): regulation to a fixed pose, and tracking of a tumbling grasp frame through the
// servo with an exact estimate.
#include <gtest/gtest.h>

#include <cstdio>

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
  const dynamics::SE3 H1(Eigen::AngleAxisd(phi.norm(), phi.normalized()).toRotationMatrix() * R, Eigen::Vector3d(1, 2, 3));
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

TEST(CartesianImpedance, RegulatesToAFixedPose) {
  dynamics::TargetState far;
  far.H_IT.p << 5, 0, 0;
  simulation::Plant p = free_plant(far);
  dynamics::SE3 H_IE;
  Vector6d tw;
  p.ee_motion(H_IE, tw);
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
