// Proves that the Data-based calls allocate nothing after Data is built: a replaced global
// operator new counts heap allocations, and Eigen's EIGEN_RUNTIME_NO_MALLOC check (this executable
// is built without NDEBUG, see CMakeLists.txt) aborts on any Eigen allocation.
#ifndef EIGEN_RUNTIME_NO_MALLOC
#error "this test must be built with EIGEN_RUNTIME_NO_MALLOC"
#endif
#ifdef NDEBUG
#error "this test must be built without NDEBUG (Eigen's malloc check is an assertion)"
#endif
#include <gtest/gtest.h>

#include "../common/allocation_counter.hpp"
#include "test_support.hpp"
#include "tumblegrasp/dynamics/free_floating.hpp"

namespace tumblegrasp::test {
namespace {

using namespace dynamics;

TEST(NoAllocation, DataBasedCallsAllocateNothing) {
  if (!tumblegrasp::test::kCountsAllocations) GTEST_SKIP() << "AddressSanitizer build: allocations are not counted";
  const Model& model = default_chaser();
  Data data(model);
  const int ee = model.frame_id("camera");
  std::mt19937 rng(1);
  const SE3 H = random_pose(rng);
  const Eigen::VectorXd q = random_q(model, rng);
  const Eigen::VectorXd nu = random_vector(model.nv(), 0.3, rng);
  const Eigen::VectorXd a = random_vector(model.nv(), 0.3, rng);
  const Eigen::VectorXd qd = nu.tail(model.n_joints);
  const Eigen::Matrix<double, 6, 1> L = Eigen::Matrix<double, 6, 1>::Zero();
  Eigen::Matrix<double, 6, 1> twist;
  double energy = 0.0;

  // Sanity: the counter sees allocations.
  ASSERT_EQ(allocations_in([] { ::operator delete(::operator new(16)); }), 1);  // a direct call cannot be elided

  const long allocations = allocations_in([&] {
    for (int k = 0; k < 3; ++k) {
      forward_kinematics(model, data, H, q);
      crba(model, data);
      rnea(model, data, nu, a);
      nonlinear_effects(model, data, nu);
      forward_dynamics(model, data, nu, a);
      momentum(model, data, nu);
      center_of_mass(model, data);
      energy += kinetic_energy(model, data, nu);
      frame_jacobian(model, data, ee);
      generalized_jacobian(model, data, ee);
      dynamically_consistent_pinv(model, data);
      base_twist_from_momentum(model, data, L, qd, twist);
    }
  });
  EXPECT_EQ(allocations, 0);
  EXPECT_GT(energy, 0.0);
  EXPECT_TRUE(data.J_g_pinv.allFinite());
}

TEST(NoAllocation, EvaluationCoreAllocatesNothing) {
  const Model& model = default_chaser();
  FreeFloatingData d(model);
  FrameMotion fm(model.n_joints);
  const int ee = model.frame_id("camera");
  std::mt19937 rng(2);
  const Eigen::VectorXd q = random_q(model, rng);
  const Eigen::VectorXd qd = random_vector(model.n_joints, 0.3, rng);
  const Eigen::VectorXd qdd = random_vector(model.n_joints, 0.3, rng);
  const Eigen::Matrix<double, 6, 1> h = random_vector(6, 1.0, rng);
  const long allocations = allocations_in([&] {
    for (int k = 0; k < 3; ++k) {
      free_floating_kinematics(model, d, q);
      free_floating_velocity(model, d, qd, h, true);
      free_floating_torque(model, d, qdd, true);
      free_floating_frame(model, d, ee, true, fm);
    }
  });
  EXPECT_EQ(allocations, 0);
  EXPECT_TRUE(d.tau_q.allFinite());
  EXPECT_TRUE(fm.twist_qd.allFinite());
}

}  // namespace
}  // namespace tumblegrasp::test
