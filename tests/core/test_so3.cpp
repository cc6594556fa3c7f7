// The SO(3) module and the base-attitude integrator (so3_integrate.hpp): Exp/Log and the Jacobians
// against finite differences; the midpoint and RKMK4 steps against a fine quaternion RK4 oracle
// (their orders 2 and 4), the midpoint step's attitude sensitivity against central differences,
// and a failing field leaving the RKMK4 state untouched.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "tumblegrasp/core/so3_integrate.hpp"

namespace tumblegrasp::so3 {
namespace {

// Angle of R_a^T R_b.
double distance(const Eigen::Matrix3d& Ra, const Eigen::Matrix3d& Rb) {
  return log(Eigen::Matrix3d(Ra.transpose() * Rb)).norm();
}

TEST(So3, LogInvertsExpAndTheRightJacobianIsTheDerivativeOfExp) {
  const Eigen::Vector3d phis[] = {{0.3, -1.1, 0.7}, {1e-6, 2e-6, -1e-6}, {0.0, 0.0, 3.0}};
  for (const Eigen::Vector3d& phi : phis) {
    EXPECT_LT((log(exp(phi)) - phi).norm(), 1e-12 * std::max(1.0, phi.norm()));
    EXPECT_LT((Eigen::Matrix3d(exp_quaternion(phi).toRotationMatrix()) - exp(phi)).norm(), 1e-14);
    const Eigen::Matrix3d Jr = right_jacobian(phi);
    EXPECT_LT((right_jacobian_inverse(phi) * Jr - Eigen::Matrix3d::Identity()).norm(), 1e-12);
    // Exp(phi + d) = Exp(phi) Exp(J_r d) to first order: central differences per column.
    const double e = 1e-6;
    for (int i = 0; i < 3; ++i) {
      const Eigen::Vector3d d = e * Eigen::Vector3d::Unit(i);
      const Eigen::Vector3d col = (log(Eigen::Matrix3d(exp(phi).transpose() * exp(phi + d))) -
                                   log(Eigen::Matrix3d(exp(phi).transpose() * exp(phi - d)))) /
                                  (2 * e);
      EXPECT_LT((col - Jr.col(i)).norm(), 1e-8) << "column " << i;
    }
    EXPECT_LT((left_jacobian(phi) - Jr.transpose()).norm(), 1e-14);
  }
}

// Oracle: classical RK4 on the unit quaternion with a body rate, many small steps.
template <class Rate>
Eigen::Matrix3d quaternion_rk4(const Eigen::Matrix3d& R0, double T, int steps, Rate&& w_of) {
  auto f = [&](double t, const Eigen::Quaterniond& q) {
    const Eigen::Vector3d w = w_of(t, Eigen::Matrix3d(q.normalized().toRotationMatrix()));
    Eigen::Quaterniond d = q * Eigen::Quaterniond(0.0, w.x(), w.y(), w.z());
    d.coeffs() *= 0.5;
    return d.coeffs();
  };
  Eigen::Quaterniond q(R0);
  const double h = T / steps;
  for (int i = 0; i < steps; ++i) {
    const double t = i * h;
    const Eigen::Vector4d k1 = f(t, q);
    const Eigen::Vector4d k2 = f(t + h / 2, Eigen::Quaterniond(Eigen::Vector4d(q.coeffs() + h / 2 * k1)));
    const Eigen::Vector4d k3 = f(t + h / 2, Eigen::Quaterniond(Eigen::Vector4d(q.coeffs() + h / 2 * k2)));
    const Eigen::Vector4d k4 = f(t + h, Eigen::Quaterniond(Eigen::Vector4d(q.coeffs() + h * k3)));
    q.coeffs() += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
    q.normalize();
  }
  return q.toRotationMatrix();
}

// A body rate that depends on time and on the attitude: a fixed inertial spin a plus a body wobble.
Eigen::Vector3d test_rate(double t, const Eigen::Matrix3d& R) {
  const Eigen::Vector3d a(0.4, -0.2, 0.9);
  return R.transpose() * a + Eigen::Vector3d(std::sin(2 * t), 0.5 * std::cos(t), 0.3 * t);
}

const Eigen::Matrix3d kR0 = exp(Eigen::Vector3d(0.2, 0.5, -0.3));
constexpr double kT = 2.0;

double midpoint_error(int steps, const Eigen::Matrix3d& R_ref) {
  Eigen::Matrix3d R = kR0;
  const double h = kT / steps;
  for (int i = 0; i < steps; ++i) {
    const double t_mid = (i + 0.5) * h;
    midpoint_step(R, nullptr, h, true, [&](const Eigen::Matrix3d& Rs, const Eigen::MatrixXd*, Eigen::MatrixXd*) {
      return test_rate(t_mid, Rs);
    });
  }
  return distance(R, R_ref);
}

double rkmk4_error(int steps, const Eigen::Matrix3d& R_ref) {
  Eigen::Matrix3d R = kR0;
  Eigen::VectorXd none;
  Rkmk4Workspace<Eigen::VectorXd> ws;
  const double h = kT / steps;
  for (int i = 0; i < steps; ++i) {
    const double t0 = i * h;
    auto field = [&](int stage, const Eigen::Matrix3d& Rs, const Eigen::VectorXd&, Eigen::Vector3d& w,
                     Eigen::VectorXd&) {
      w = test_rate(t0 + kRkmk4Nodes[stage] * h, Rs);
      return true;
    };
    EXPECT_TRUE(rkmk4_step(R, none, h, field, ws));
    EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 1e-13);  // stays on SO(3)
  }
  return distance(R, R_ref);
}

TEST(So3Integrate, MidpointIsSecondAndRkmk4FourthOrder) {
  const Eigen::Matrix3d R_ref = quaternion_rk4(kR0, kT, 20000, test_rate);
  const double m1 = midpoint_error(40, R_ref), m2 = midpoint_error(80, R_ref);
  EXPECT_NEAR(m1 / m2, 4.0, 0.4) << m1 << " " << m2;
  const double r1 = rkmk4_error(20, R_ref), r2 = rkmk4_error(40, R_ref);
  EXPECT_NEAR(r1 / r2, 16.0, 2.0) << r1 << " " << r2;
  EXPECT_LT(r2, 1e-7);
}

TEST(So3Integrate, MidpointWithAnAttitudeFreeRateIsOneExponentialOfTheRate) {
  Eigen::Matrix3d R = kR0;
  int calls = 0;
  const Eigen::Vector3d w0(0.1, 0.2, -0.3);
  const Eigen::Vector3d w =
      midpoint_step(R, nullptr, 0.5, false, [&](const Eigen::Matrix3d&, const Eigen::MatrixXd*, Eigen::MatrixXd*) {
        ++calls;
        return w0;
      });
  EXPECT_EQ(calls, 1);
  EXPECT_EQ(w, w0);
  EXPECT_LT((R - kR0 * exp(0.5 * w0)).norm(), 1e-15);
}

// The rate of a parameter x (2): w = R^T a(x) + b(x), a = (x0, 1, x1), b = (x0 x1, 0, x0^2). For a right
// perturbation R Exp(dtheta), d(R^T a)/dtheta = hat(R^T a).
Eigen::Vector3d param_rate(const Eigen::Vector2d& x, const Eigen::Matrix3d& R, const Eigen::MatrixXd* S,
                           Eigen::MatrixXd* dw) {
  const Eigen::Vector3d a(x[0], 1.0, x[1]);
  const Eigen::Vector3d u = R.transpose() * a;
  if (dw != nullptr) {
    Eigen::Matrix<double, 3, 2> da, db;
    da << 1, 0, 0, 0, 0, 1;
    db << x[1], x[0], 0, 0, 2 * x[0], 0;
    *dw = hat(u) * *S + R.transpose() * da + db;
  }
  return u + Eigen::Vector3d(x[0] * x[1], 0.0, x[0] * x[0]);
}

Eigen::Matrix3d integrate_param(const Eigen::Vector2d& x, int steps, Eigen::MatrixXd* S) {
  Eigen::Matrix3d R = kR0;
  if (S != nullptr) S->setZero(3, 2);
  for (int i = 0; i < steps; ++i)
    midpoint_step(R, S, 0.1, true, [&](const Eigen::Matrix3d& Rs, const Eigen::MatrixXd* Ss, Eigen::MatrixXd* dw) {
      return param_rate(x, Rs, Ss, dw);
    });
  return R;
}

TEST(So3Integrate, MidpointSensitivityMatchesCentralDifferences) {
  const Eigen::Vector2d x(0.3, -0.7);
  Eigen::MatrixXd S;
  const Eigen::Matrix3d R = integrate_param(x, 15, &S);
  EXPECT_LT((R - integrate_param(x, 15, nullptr)).norm(), 1e-15);
  const double e = 1e-6;
  for (int j = 0; j < 2; ++j) {
    const Eigen::Vector2d d = e * Eigen::Vector2d::Unit(j);
    const Eigen::Vector3d fd = (log(Eigen::Matrix3d(R.transpose() * integrate_param(x + d, 15, nullptr))) -
                                log(Eigen::Matrix3d(R.transpose() * integrate_param(x - d, 15, nullptr)))) /
                               (2 * e);
    EXPECT_LT((fd - S.col(j)).norm(), 1e-8 * std::max(1.0, fd.norm())) << "parameter " << j << "\n"
                                                                       << fd << "\n"
                                                                       << S.col(j);
  }
}

TEST(So3Integrate, Rkmk4CarriesTheVectorPartAndAFailedStageChangesNothing) {
  // y' = -y with a constant body rate: y(t) = y0 e^-t, R(t) = R0 Exp(t w).
  const Eigen::Vector3d w0(0.3, -0.1, 0.2);
  auto field = [&](int, const Eigen::Matrix3d&, const Eigen::VectorXd& y, Eigen::Vector3d& w, Eigen::VectorXd& v) {
    w = w0;
    v = -y;
    return true;
  };
  Eigen::Matrix3d R = kR0;
  Eigen::VectorXd y = Eigen::VectorXd::Constant(2, 1.0);
  Rkmk4Workspace<Eigen::VectorXd> ws;
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(rkmk4_step(R, y, 0.1, field, ws));
  EXPECT_NEAR(y[0], std::exp(-1.0), 1e-6);
  EXPECT_LT(distance(R, kR0 * exp(w0)), 1e-14);

  const Eigen::Matrix3d R_before = R;
  const Eigen::VectorXd y_before = y;
  auto failing = [&](int stage, const Eigen::Matrix3d& Rs, const Eigen::VectorXd& ys, Eigen::Vector3d& w,
                     Eigen::VectorXd& v) {
    field(stage, Rs, ys, w, v);
    return stage < 3;
  };
  EXPECT_FALSE(rkmk4_step(R, y, 0.1, failing, ws));
  EXPECT_EQ(R, R_before);
  EXPECT_EQ(y, y_before);
}

}  // namespace
}  // namespace tumblegrasp::so3
