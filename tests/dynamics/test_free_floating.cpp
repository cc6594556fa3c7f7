// Long free-floating runs: zero-torque forward dynamics conserves momentum and energy, and a closed
// loop in joint space leaves the base rotated (non-holonomy) by an amount two integrators agree on.
#include <gtest/gtest.h>

#include <sstream>

#include "test_support.hpp"

namespace tumblegrasp::test {
namespace {

using namespace dynamics;

std::string sci(double x) {
  std::ostringstream s;
  s << std::scientific << x;
  return s.str();
}

// State y = [p_b (3); quat_b wxyz (4); q (n); nu (6 + n)].
TEST(FreeFloating, ZeroTorqueRunConservesMomentumAndEnergy) {
  const Model& model = default_chaser();
  const int n = model.n_joints;
  Data data(model);
  std::mt19937 rng(7);
  const Eigen::VectorXd q0 = random_q(model, rng);
  Eigen::VectorXd nu0(model.nv());
  nu0 << 0.02, -0.01, 0.03, 0.01, -0.02, 0.015, random_vector(n, 0.3, rng);

  const Eigen::VectorXd zero_tau = Eigen::VectorXd::Zero(model.nv());
  Rhs f = [&](double, const Eigen::VectorXd& y, Eigen::VectorXd& dy) {
    const Eigen::VectorXd nu = y.tail(model.nv());
    forward_kinematics(model, data, base_pose_from_state(y), y.segment(7, n));
    forward_dynamics(model, data, nu, zero_tau);
    dy.resize(y.size());
    dy.head<3>() = nu.head<3>();
    dy.segment<4>(3) = quaternion_rate_world(y, nu.segment<3>(3));
    dy.segment(7, n) = nu.tail(n);
    dy.tail(model.nv()) = data.ddq;
  };
  Eigen::VectorXd y0(7 + n + model.nv());
  y0 << 0.1, -0.2, 0.3, 1.0, 0.0, 0.0, 0.0, q0, nu0;

  auto invariants = [&](const Eigen::VectorXd& y, Eigen::Matrix<double, 6, 1>& h, double& T) {
    const Eigen::VectorXd nu = y.tail(model.nv());
    forward_kinematics(model, data, base_pose_from_state(y), y.segment(7, n));
    momentum(model, data, nu);
    h = momentum_about_origin(data);
    T = kinetic_energy(model, data, nu);
  };
  Eigen::Matrix<double, 6, 1> h0, h1;
  double T0, T1;
  invariants(y0, h0, T0);
  const Eigen::VectorXd y1 = integrate_cvode(f, y0, 0.0, 10.0, 1e-13, 1e-15);
  invariants(y1, h1, T1);
  const double dh = (h1 - h0).norm() / h0.norm();
  const double dT = std::abs(T1 - T0) / T0;
  RecordProperty("momentum_rel_error", sci(dh));
  RecordProperty("energy_rel_error", sci(dT));
  EXPECT_LT(dh, 1e-10) << "h0 " << h0.transpose() << "\nh1 " << h1.transpose();
  EXPECT_LT(dT, 1e-8) << "T0 " << T0 << " T1 " << T1;
  // The run did move: the joints travelled and the base reacted.
  EXPECT_GT((y1.segment(7, n) - q0).norm(), 0.1);
}

// Joints 2 and 4 follow a closed loop; all other joints stay put; total momentum zero.
struct Loop {
  Eigen::VectorXd q0;
  double amplitude = 0.4, period = 4.0;
  void eval(double t, Eigen::VectorXd& q, Eigen::VectorXd& qd) const {
    const double w = 2 * M_PI / period;
    q = q0;
    qd.setZero(q0.size());
    q[1] += amplitude * std::sin(w * t);
    q[3] += amplitude * (1.0 - std::cos(w * t));
    qd[1] = amplitude * w * std::cos(w * t);
    qd[3] = amplitude * w * std::sin(w * t);
  }
};

TEST(FreeFloating, ClosedJointLoopRotatesTheBase) {
  const Model& model = default_chaser();
  Data data(model);
  Loop loop;
  loop.q0 = Eigen::VectorXd::Zero(model.n_joints);
  loop.q0[1] = 0.5;
  loop.q0[3] = -1.0;
  Rhs f = [&](double t, const Eigen::VectorXd& y, Eigen::VectorXd& dy) {
    Eigen::VectorXd q, qd;
    loop.eval(t, q, qd);
    zero_momentum_base_rate(model, data, y, q, qd, dy);
  };
  Eigen::VectorXd y0(7);
  y0 << 0, 0, 0, 1, 0, 0, 0;
  const Eigen::VectorXd y_cvode = integrate_cvode(f, y0, 0.0, loop.period, 1e-12, 1e-14);
  const Eigen::VectorXd y_rk4 = integrate_rk4(f, y0, 0.0, loop.period, 4000);
  const SE3 Hc = base_pose_from_state(y_cvode), Hr = base_pose_from_state(y_rk4);
  const double angle = log3(Hc.R).norm();
  const double disagreement = log3(Hc.R.transpose() * Hr.R).norm();
  RecordProperty("base_rotation_rad", sci(angle));
  EXPECT_GT(angle, 1e-3) << "the joints returned to q0 but the base should not have";
  EXPECT_LT(disagreement, 1e-9 * std::max(1.0, angle)) << "CVODE and RK4 disagree";
  // The system CoM stays fixed (zero linear momentum).
  Eigen::VectorXd q, qd;
  loop.eval(0.0, q, qd);
  forward_kinematics(model, data, SE3::Identity(), q);
  center_of_mass(model, data);
  const Eigen::Vector3d c0 = data.com;
  forward_kinematics(model, data, Hc, q);
  center_of_mass(model, data);
  EXPECT_LT((data.com - c0).norm(), 1e-9);
}

}  // namespace
}  // namespace tumblegrasp::test
