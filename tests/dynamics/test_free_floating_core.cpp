// The evaluation core (free_floating.hpp) against two independent computations: the templated
// algorithms (FK, CRBA, RNEA with the base acceleration solved from the zero base wrench) in double
// for the values and in forward-mode AD for the derivatives, and 4th-order central differences of
// the core itself. Random points with a fixed seed; a failure prints the point.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <unsupported/Eigen/AutoDiff>

#include <random>
#include <sstream>

#include "test_support.hpp"
#include "tumblegrasp/dynamics/free_floating.hpp"

namespace tumblegrasp::test {
namespace {

using dynamics::FrameMotion;
using dynamics::FreeFloatingData;
using V6 = Eigen::Matrix<double, 6, 1>;
constexpr int kN = 7;
// Directions: q (7), qd (7), qdd (7), h (6).
using AD = Eigen::AutoDiffScalar<Eigen::Matrix<double, 27, 1>>;

// The oracle: base twist from the momentum, base acceleration with no wrench on the base, joint
// torques, and the twist of frame k, with the templated algorithms (base at the identity).
template <typename S>
struct Oracle {
  dynamics::VectorX<S> tau;
  dynamics::Vector6<S> base_twist, frame_twist;
  dynamics::Vector3<S> frame_p;
};

template <typename S>
Oracle<S> oracle(const dynamics::ModelTpl<S>& m, dynamics::DataTpl<S>& d, const dynamics::VectorX<S>& q,
                 const dynamics::VectorX<S>& qd, const dynamics::VectorX<S>& qdd, const dynamics::Vector6<S>& h,
                 int frame) {
  const int n = m.n_joints;
  dynamics::forward_kinematics(m, d, dynamics::SE3Tpl<S>::Identity(), q);
  dynamics::crba(m, d);
  Oracle<S> o;
  dynamics::base_twist_from_momentum(m, d, h, qd, o.base_twist);
  dynamics::VectorX<S> nu(6 + n);
  nu << o.base_twist, qd;
  dynamics::nonlinear_effects(m, d, nu);
  const dynamics::Vector6<S> rhs = d.nle.template head<6>() + d.M.block(0, 6, 6, n) * qdd;
  const dynamics::Vector6<S> a_b = -d.Mb_llt.solve(rhs);
  o.tau = d.M.block(0, 6, 6, n).transpose() * a_b + d.M.bottomRightCorner(n, n) * qdd + d.nle.tail(n);
  dynamics::frame_jacobian(m, d, frame);
  o.frame_twist = d.J * nu;
  o.frame_p = d.frame_pose[static_cast<size_t>(frame)].p;
  return o;
}

struct Point {
  Eigen::VectorXd q, qd, qdd;
  V6 h;
  std::string describe() const {
    std::ostringstream s;
    s.precision(17);
    s << "q = " << q.transpose() << "\nqd = " << qd.transpose() << "\nqdd = " << qdd.transpose()
      << "\nh = " << h.transpose();
    return s.str();
  }
};

Point random_point(const dynamics::Model& m, std::mt19937& rng, bool momentum) {
  Point p;
  p.q = random_q(m, rng);
  p.qd = random_vector(m.n_joints, 0.5, rng);
  p.qdd = random_vector(m.n_joints, 0.5, rng);
  p.h = momentum ? V6(random_vector(6, 2.0, rng)) : V6::Zero();
  return p;
}

// Core outputs flattened: [tau (n); base twist (6); frame position (3); frame twist (6)].
Eigen::VectorXd core_values(const dynamics::Model& m, FreeFloatingData& d, const Point& p, int frame) {
  dynamics::free_floating_kinematics(m, d, p.q);
  dynamics::free_floating_velocity(m, d, p.qd, p.h, false);
  dynamics::free_floating_torque(m, d, p.qdd, false);
  FrameMotion fm(m.n_joints);
  dynamics::free_floating_frame(m, d, frame, false, fm);
  Eigen::VectorXd v(m.n_joints + 15);
  v << d.tau, d.base_twist, fm.pose.p, fm.twist;
  return v;
}

// The core's Jacobian of core_values in [q, qd, qdd, h].
Eigen::MatrixXd core_jacobian(const dynamics::Model& m, FreeFloatingData& d, const Point& p, int frame) {
  const int n = m.n_joints;
  dynamics::free_floating_kinematics(m, d, p.q);
  dynamics::free_floating_velocity(m, d, p.qd, p.h, true);
  dynamics::free_floating_torque(m, d, p.qdd, true);
  FrameMotion fm(n);
  dynamics::free_floating_frame(m, d, frame, true, fm);
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(n + 15, 3 * n + 6);
  J.block(0, 0, n, n) = d.tau_q;
  J.block(0, n, n, n) = d.tau_qd;
  J.block(0, 2 * n, n, n) = d.M_hat;
  J.block(0, 3 * n, n, 6) = d.tau_h;
  J.block(n, 0, 6, n) = d.V0_q;
  J.block(n, n, 6, n) = d.V0_qd;
  J.block(n, 3 * n, 6, 6) = d.V0_h;
  J.block(n + 6, 0, 3, n) = fm.pose_q.topRows<3>();
  J.block(n + 9, 0, 6, n) = fm.twist_q;
  J.block(n + 9, n, 6, n) = fm.twist_qd;
  J.block(n + 9, 3 * n, 6, 6) = fm.twist_h;
  return J;
}

Eigen::MatrixXd fd_jacobian(const dynamics::Model& m, FreeFloatingData& d, const Point& p, int frame) {
  const int n = m.n_joints;
  Eigen::MatrixXd J(n + 15, 3 * n + 6);
  for (int c = 0; c < 3 * n + 6; ++c) {
    auto shifted = [&](double e) {
      Point x = p;
      if (c < n)
        x.q[c] += e;
      else if (c < 2 * n)
        x.qd[c - n] += e;
      else if (c < 3 * n)
        x.qdd[c - 2 * n] += e;
      else
        x.h[c - 3 * n] += e;
      return core_values(m, d, x, frame);
    };
    const double e = 1e-3;
    J.col(c) = (8.0 * (shifted(e) - shifted(-e)) - (shifted(2 * e) - shifted(-2 * e))) / (12.0 * e);
  }
  return J;
}

Eigen::MatrixXd ad_jacobian(const dynamics::Model& m, const Point& p, int frame, Eigen::VectorXd& values) {
  const int n = m.n_joints;
  const dynamics::ModelTpl<AD> ma = m.cast<AD>();
  dynamics::DataTpl<AD> da(ma);
  dynamics::VectorX<AD> q(n), qd(n), qdd(n);
  dynamics::Vector6<AD> h;
  for (int j = 0; j < n; ++j) {
    q[j] = AD(p.q[j], 27, j);
    qd[j] = AD(p.qd[j], 27, kN + j);
    qdd[j] = AD(p.qdd[j], 27, 2 * kN + j);
  }
  for (int k = 0; k < 6; ++k) h[k] = AD(p.h[k], 27, 3 * kN + k);
  const Oracle<AD> o = oracle<AD>(ma, da, q, qd, qdd, h, frame);
  std::vector<AD> out;
  for (int j = 0; j < n; ++j) out.push_back(o.tau[j]);
  for (int k = 0; k < 6; ++k) out.push_back(o.base_twist[k]);
  for (int k = 0; k < 3; ++k) out.push_back(o.frame_p[k]);
  // The frame twist as the point velocity of its origin.
  const dynamics::Vector3<AD> w = o.frame_twist.template tail<3>();
  const dynamics::Vector3<AD> v = o.frame_twist.template head<3>();
  for (int k = 0; k < 3; ++k) out.push_back(v[k]);
  for (int k = 0; k < 3; ++k) out.push_back(w[k]);
  Eigen::MatrixXd J(out.size(), 27);
  values.resize(static_cast<Eigen::Index>(out.size()));
  for (size_t r = 0; r < out.size(); ++r) {
    values[static_cast<Eigen::Index>(r)] = out[r].value();
    J.row(static_cast<Eigen::Index>(r)) = out[r].derivatives().transpose();
  }
  return J;
}

// Relative agreement per entry with a floor: |a - b| <= tol (|b| + scale), scale the matrix's norm.
void expect_close(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, double tol, const std::string& what,
                  const Point& p) {
  ASSERT_EQ(a.rows(), b.rows());
  ASSERT_EQ(a.cols(), b.cols());
  const double scale = std::max(1e-12, b.cwiseAbs().maxCoeff());
  for (Eigen::Index r = 0; r < a.rows(); ++r)
    for (Eigen::Index c = 0; c < a.cols(); ++c)
      ASSERT_LE(std::abs(a(r, c) - b(r, c)), tol * scale)
          << what << " (" << r << ", " << c << "): " << a(r, c) << " vs " << b(r, c) << "\n"
          << p.describe();
}

class Core : public ::testing::TestWithParam<bool> {};

TEST_P(Core, ValuesMatchTheAlgorithmsAndDerivativesMatchAdAndDifferences) {
  const bool momentum = GetParam();
  const dynamics::Model& m = default_chaser();
  ASSERT_EQ(m.n_joints, kN);
  const int frame = m.frame_id("camera");
  FreeFloatingData d(m);
  std::mt19937 rng(momentum ? 77 : 42);
  for (int trial = 0; trial < 10; ++trial) {
    const Point p = random_point(m, rng, momentum);
    Eigen::VectorXd ad_values;
    const Eigen::MatrixXd J_ad = ad_jacobian(m, p, frame, ad_values);
    const Eigen::VectorXd v = core_values(m, d, p, frame);
    expect_close(v, ad_values, 1e-12, "value", p);
    const Eigen::MatrixXd J = core_jacobian(m, d, p, frame);
    const int n = m.n_joints;
    // The core's torque-by-h and twist-by-h blocks against AD; the frame position has no qd/qdd/h part.
    expect_close(J, J_ad.leftCols(3 * n + 6), 1e-10, "AD", p);
    expect_close(J, fd_jacobian(m, d, p, frame), 1e-7, "central differences", p);
  }
}

INSTANTIATE_TEST_SUITE_P(ZeroAndGivenMomentum, Core, ::testing::Values(false, true));

TEST(Core, GeneralizedJacobianAndInertiaMatchTheAlgorithms) {
  const dynamics::Model& m = default_chaser();
  const int frame = m.frame_id("camera");
  FreeFloatingData d(m);
  dynamics::Data ref(m);
  std::mt19937 rng(5);
  for (int trial = 0; trial < 5; ++trial) {
    const Point p = random_point(m, rng, false);
    dynamics::free_floating_kinematics(m, d, p.q);
    dynamics::free_floating_velocity(m, d, p.qd, V6::Zero(), true);
    dynamics::free_floating_torque(m, d, p.qdd, false);
    FrameMotion fm(m.n_joints);
    dynamics::free_floating_frame(m, d, frame, true, fm);
    dynamics::forward_kinematics(m, ref, dynamics::SE3::Identity(), p.q);
    dynamics::crba(m, ref);
    dynamics::generalized_jacobian(m, ref, frame);
    EXPECT_LE((fm.twist_qd - ref.J_g).cwiseAbs().maxCoeff(), 1e-12) << p.describe();
    EXPECT_LE((d.M_hat - ref.M_hat).cwiseAbs().maxCoeff(), 1e-12) << p.describe();
    // The CoM Jacobian against differences of the CoM.
    for (int j = 0; j < m.n_joints; ++j) {
      Eigen::VectorXd qp = p.q, qm = p.q;
      qp[j] += 1e-6;
      qm[j] -= 1e-6;
      dynamics::forward_kinematics(m, ref, dynamics::SE3::Identity(), qp);
      dynamics::center_of_mass(m, ref);
      const Eigen::Vector3d cp = ref.com;
      dynamics::forward_kinematics(m, ref, dynamics::SE3::Identity(), qm);
      dynamics::center_of_mass(m, ref);
      EXPECT_LE((d.com_q.col(j) - (cp - ref.com) / 2e-6).norm(), 1e-8) << p.describe();
    }
  }
}

}  // namespace
}  // namespace tumblegrasp::test
