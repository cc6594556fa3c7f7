// The Target as a torque-free rigid body.
#include <gtest/gtest.h>

#include "test_support.hpp"

namespace tumblegrasp::test {
namespace {

using namespace dynamics;

TargetModel box_target(const Eigen::Vector3d& I) {
  TargetModel t;
  t.name = "test";
  t.mass = 100;
  t.principal_inertia = I;
  t.frames.push_back({"target", 0, SE3::Identity()});
  t.frames.push_back({"grasp", 0, SE3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.3, 0.0, -0.6))});
  return t;
}

TEST(Target, PropagationConservesEnergyAndAngularMomentum) {
  const TargetModel t = box_target({60.0, 80.0, 45.0});
  std::mt19937 rng(3);
  for (int trial = 0; trial < 20; ++trial) {
    TargetState s0;
    s0.H_IT = random_pose(rng);
    s0.omega_T = random_vector(3, 0.5, rng);  // much faster than 2 deg/s, to stress the integrator
    s0.v_com = random_vector(3, 0.01, rng);
    const TargetState s1 = propagate_target(t, s0, 30.0);
    const Eigen::Vector3d L0 = target_angular_momentum(t, s0), L1 = target_angular_momentum(t, s1);
    const double E0 = target_rotational_energy(t, s0), E1 = target_rotational_energy(t, s1);
    ASSERT_LT((L1 - L0).norm(), 1e-10 * L0.norm()) << "trial " << trial << " w0 " << s0.omega_T.transpose();
    ASSERT_LT(std::abs(E1 - E0), 1e-10 * E0) << "trial " << trial;
    ASSERT_LT((s1.H_IT.p - (s0.H_IT.p + 30.0 * s0.v_com)).norm(), 1e-12);
    // Euler's equations actually moved omega_T (asymmetric body, generic axis).
    ASSERT_GT((s1.omega_T - s0.omega_T).norm(), 1e-3);
  }
}

TEST(Target, AxisymmetricBodyMatchesClosedForm) {
  const double I1 = 10.0, I3 = 4.0;
  const TargetModel t = box_target({I1, I1, I3});
  TargetState s0;
  s0.H_IT =
      SE3(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix(), Eigen::Vector3d(1, 0, 0));
  s0.omega_T = {0.3, -0.2, 0.5};
  const Eigen::Vector3d L_I = target_angular_momentum(t, s0);
  const double lambda = (I3 - I1) / I1 * s0.omega_T.z();
  for (double time : {1.0, 7.5, 20.0}) {
    const TargetState s = propagate_target(t, s0, time);
    // omega_x + i omega_y rotates at rate lambda; omega_z is constant.
    const double c = std::cos(lambda * time), sn = std::sin(lambda * time);
    const Eigen::Vector3d w_ref(c * s0.omega_T.x() - sn * s0.omega_T.y(), sn * s0.omega_T.x() + c * s0.omega_T.y(),
                                s0.omega_T.z());
    EXPECT_LT((s.omega_T - w_ref).norm(), 1e-10) << "t = " << time;
    // R(t) = Rot(L_hat, |L| t / I1) R0 Rot(z, -lambda t).
    const Eigen::Matrix3d R_ref = Eigen::AngleAxisd(L_I.norm() * time / I1, L_I.normalized()).toRotationMatrix() *
                                  s0.H_IT.R *
                                  Eigen::AngleAxisd(-lambda * time, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    EXPECT_LT(log3(R_ref.transpose() * s.H_IT.R).norm(), 1e-10) << "t = " << time;
  }
}

TEST(Target, ScaledEulerFormEqualsEulerEquations) {
  const Eigen::Vector3d I(60.0, 80.0, 45.0);
  const Eigen::Vector3d p = scaled_euler_parameters(I);
  std::mt19937 rng(5);
  for (int k = 0; k < 100; ++k) {
    const Eigen::Vector3d w = random_vector(3, 0.1, rng);
    ASSERT_LT((scaled_euler_rhs(p, w) - euler_rhs(I, w)).norm(), 1e-15);
  }
}

TEST(Target, GraspFrameTwistMatchesFiniteDifferences) {
  const TargetModel t = box_target({60.0, 80.0, 45.0});
  TargetState s0;
  s0.omega_T = Eigen::Vector3d(0.02, -0.03, 0.025);
  s0.v_com = Eigen::Vector3d(0.01, 0.0, -0.02);
  const int g = t.frame_id("grasp");
  const double time = 5.0, h = 1e-4;
  SE3 H, Hp, Hm;
  Eigen::Matrix<double, 6, 1> tw, unused;
  target_frame_motion(t, propagate_target(t, s0, time), g, H, tw);
  target_frame_motion(t, propagate_target(t, s0, time + h), g, Hp, unused);
  target_frame_motion(t, propagate_target(t, s0, time - h), g, Hm, unused);
  EXPECT_LT(((Hp.p - Hm.p) / (2 * h) - tw.head<3>()).norm(), 1e-9);
  EXPECT_LT((log3(Hp.R * Hm.R.transpose()) / (2 * h) - tw.tail<3>()).norm(), 1e-9);
  EXPECT_THROW(t.frame_id("nope"), Error);
  EXPECT_THROW(propagate_target(t, s0, -1.0), Error);
}

TEST(Target, DefaultTargetModelIsAsymmetric) {
  const TargetModel t = load_target_urdf(source_path("models/target.urdf"));
  const Eigen::Vector3d I = t.principal_inertia;
  EXPECT_GT(t.mass, 50.0);
  const double spread = (I.maxCoeff() - I.minCoeff()) / I.maxCoeff();
  EXPECT_GT(spread, 0.1) << "principal moments " << I.transpose();
  // All three moments distinct, so a generic tumble is not a flat spin.
  EXPECT_GT(std::abs(I.x() - I.y()), 0.05 * I.maxCoeff());
  EXPECT_GT(std::abs(I.y() - I.z()), 0.05 * I.maxCoeff());
  EXPECT_GT(std::abs(I.x() - I.z()), 0.05 * I.maxCoeff());
  EXPECT_NO_THROW(t.frame_id("grasp"));
}

}  // namespace
}  // namespace tumblegrasp::test
