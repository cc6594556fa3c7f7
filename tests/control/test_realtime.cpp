// No-allocation proof of the controllers' update calls: this executable compiles the control
// sources and the dynamics sources (the evaluation core they call) itself with
// EIGEN_RUNTIME_NO_MALLOC and without NDEBUG (so Eigen's malloc assertion is live in all of them),
// and counts every operator new.
#ifdef NDEBUG
#error "the real-time proof must be built with assertions (EIGEN_RUNTIME_NO_MALLOC is an assertion)"
#endif
#ifndef EIGEN_RUNTIME_NO_MALLOC
#error "build with EIGEN_RUNTIME_NO_MALLOC"
#endif
#include "../common/allocation_counter.hpp"

#include <gtest/gtest.h>

#include "test_support.hpp"
#include "tumblegrasp/control/impedance.hpp"
#include "tumblegrasp/control/joint_pd_plus.hpp"
#include "tumblegrasp/control/target_ekf.hpp"

namespace tumblegrasp::control {
namespace {

using namespace testing;
using tumblegrasp::test::allocations_in;

TEST(ControlRealtime, CounterCountsAndEigenAssertionIsArmed) {
  if (!tumblegrasp::test::kCountsAllocations) GTEST_SKIP() << "AddressSanitizer build: allocations are not counted";
  EXPECT_GT(allocations_in([] {
              volatile int* p = new int(3);
              delete p;
            }),
            0);
  EXPECT_DEATH(allocations_in([] {
                 Eigen::MatrixXd m(4, 4);
                 m.setZero();
               }),
               "");
}

TEST(ControlRealtime, JointPdPlusUpdateAllocatesNothing) {
  for (GainShaping shaping : {GainShaping::Continuous, GainShaping::FixedAtStart, GainShaping::Diagonal}) {
    JointPdPlusConfig c;
    c.shaping = shaping;
    c.kp = Eigen::VectorXd::Constant(7, 100.0);
    c.kd = Eigen::VectorXd::Constant(7, 10.0);
    JointPdPlus pd(chaser(), ee_frame(), c);
    MeasuredState ms = make_measured_state(7);
    ms.q = grasp_configuration();
    ms.qd.setConstant(0.01);
    ms.momentum << 0.1, 0.2, -0.1, 0.3, 0.0, 0.2;
    JointReference ref = make_joint_reference(7);
    JointPdPlusOutput out = pd.make_output();
    Result r1 = Result::ErrorInvalidInput, r2 = Result::ErrorInvalidInput;
    const long n = allocations_in([&] {
      r1 = pd.set_gains(ms);
      for (int k = 0; k < 100; ++k) {
        ref.q[k % 7] += 1e-3;
        r2 = pd.update(ms, ref, out);
      }
      ms.q[0] = std::nan("");
      (void)pd.update(ms, ref, out);  // the error path too
      ms.q[0] = 0.3;
    });
    EXPECT_EQ(n, 0) << "shaping " << int(shaping);
    EXPECT_EQ(r1, Result::Ok);
    EXPECT_EQ(r2, Result::Ok);
  }
}

TEST(ControlRealtime, TargetEkfCallsAllocateNothing) {
  TargetEkfConfig c;
  c.principal_inertia = target().principal_inertia;
  TargetEkf ekf(c);
  TargetEstimate e;
  e.covariance = Matrix12d::Identity() * 1e-2;
  e.omega_T << 0.02, -0.01, 0.03;
  e.position << 2.0, 0.0, 0.8;
  TargetPoseMeasurement m;
  m.covariance = Matrix6d::Identity() * 1e-4;
  m.position = e.position;
  TargetPoseMeasurement outlier = m;
  outlier.position.x() += 10.0;
  const dynamics::SE3 H_TG = target().frames[target().frame_id("grasp")].placement;
  dynamics::SE3 H_IG;
  Vector6d tw;
  Result r_init = Result::ErrorInvalidInput, r_ok = Result::ErrorInvalidInput, r_out = Result::Ok;
  Result r_restart = Result::Ok, r_from = Result::ErrorInvalidInput;
  const long n = allocations_in([&] {
    r_init = ekf.initialize(e);
    for (int k = 1; k <= 500; ++k) {
      (void)ekf.predict(k * 1e-3, e);
      if (k % 50 == 0) {
        m.t_capture = k * 1e-3 - 0.08;  // delayed: re-predicts 80 ms
        r_ok = ekf.update(m);
        outlier.t_capture = k * 1e-3;
        r_out = ekf.update(outlier);
      }
      grasp_frame_from_estimate(e, H_TG, H_IG, tw);
    }
    // Lost track: reinitialize_after (10) rejections in a row (the loop's last update was one)
    // restart the filter from the 10th.
    for (int k = 1; k <= c.reinitialize_after && r_restart != Result::Reinitialized; ++k) {
      (void)ekf.predict(0.5 + k * 1e-3, e);
      outlier.t_capture = 0.5 + k * 1e-3;
      r_restart = ekf.update(outlier);
    }
    r_from = ekf.initialize_from(m);
    (void)target_pose_from_camera(dynamics::SE3::Identity(), dynamics::SE3::Identity(), Matrix6d::Identity(), H_TG, 1.0,
                                  m);
  });
  EXPECT_EQ(n, 0);
  EXPECT_EQ(r_init, Result::Ok);
  EXPECT_EQ(r_ok, Result::Ok);
  EXPECT_EQ(r_out, Result::RejectedOutlier);
  EXPECT_EQ(r_restart, Result::Reinitialized);
  EXPECT_EQ(r_from, Result::Ok);
}

TEST(ControlRealtime, ServoAndImpedanceAllocateNothing) {
  VisualServo servo(VisualServoConfig{});
  CartesianImpedance imp(chaser(), ee_frame(), CartesianImpedanceConfig{});
  VisualServoInput sin;
  sin.reference = synthesizer::make_reference_sample(7);
  sin.reference.position_ge << 0, 0, -0.1;
  VisualServoOutput sout;
  CartesianImpedanceInput in = make_impedance_input(7);
  in.state.q = grasp_configuration();
  in.state.qd.setConstant(0.01);
  CartesianImpedanceOutput out = imp.make_output();
  Result rs = Result::ErrorInvalidInput, ri = Result::ErrorInvalidInput;
  const long n = allocations_in([&] {
    for (int k = 0; k < 200; ++k) {
      sin.new_sample = (k % 50 == 0);
      sin.H_IG.p.x() += 1e-4;
      rs = servo.update(sin, sout);
      in.H_desired = sout.H_virtual;
      in.twist_desired = sout.twist_virtual;
      ri = imp.update(in, out);
    }
  });
  EXPECT_EQ(n, 0);
  EXPECT_EQ(rs, Result::Ok);
  EXPECT_EQ(ri, Result::Ok);
  // The joint-limit repulsion's branch: joints inside the activation distance of both limits.
  in.state.q[1] = chaser().q_max[1] - 0.01;
  in.state.q[3] = chaser().q_min[3] + 0.02;
  in.state.qd[3] = -0.05;
  const long n_limits = allocations_in([&] {
    for (int k = 0; k < 50; ++k) ri = imp.update(in, out);
  });
  EXPECT_EQ(n_limits, 0);
  EXPECT_EQ(ri, Result::Ok);
  EXPECT_EQ(out.limits_active, 2);
  EXPECT_EQ(out.limits_held, 2) << "both within the limit priority's distance";
}

}  // namespace
}  // namespace tumblegrasp::control
