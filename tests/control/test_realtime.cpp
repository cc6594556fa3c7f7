// No-allocation proof of the controllers' update calls: this executable compiles the control
// sources itself with EIGEN_RUNTIME_NO_MALLOC and without NDEBUG (so Eigen's malloc assertion is
// live in them and in the header-only dynamics they call), and counts every operator new.
#ifdef NDEBUG
#error "the real-time proof must be built with assertions (EIGEN_RUNTIME_NO_MALLOC is an assertion)"
#endif
#ifndef EIGEN_RUNTIME_NO_MALLOC
#error "build with EIGEN_RUNTIME_NO_MALLOC"
#endif
#include "../common/allocation_counter.hpp"

#include <gtest/gtest.h>

#include "test_support.hpp"
#include "tumblegrasp/control/joint_pd_plus.hpp"

namespace tumblegrasp::control {
namespace {

using namespace testing;
using tumblegrasp::test::allocations_in;

TEST(ControlRealtime, CounterCountsAndEigenAssertionIsArmed) {
  EXPECT_GT(allocations_in([] { volatile int* p = new int(3); delete p; }), 0);
  EXPECT_DEATH(allocations_in([] { Eigen::MatrixXd m(4, 4); m.setZero(); }), "");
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

}  // namespace
}  // namespace tumblegrasp::control
