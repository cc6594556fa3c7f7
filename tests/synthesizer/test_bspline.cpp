// B-spline representation: exact basis (against an independent pointwise Cox-de Boor recursion),
// derivatives against finite differences, boundary conditions to 1e-12, continuity at knots.
#include <tumblegrasp/core/error.hpp>
#include <tumblegrasp/synthesizer/bspline.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

using namespace tumblegrasp::synthesizer;

namespace {

// Textbook recursive definition on the clamped knot vector with span length h (independent oracle).
double cox_de_boor(int i, int p, double t, const std::vector<double>& U) {
  if (p == 0) {
    const bool last = (t == U.back() && U[static_cast<std::size_t>(i + 1)] == U.back() &&
                       U[static_cast<std::size_t>(i)] < U[static_cast<std::size_t>(i + 1)]);
    return ((U[static_cast<std::size_t>(i)] <= t && t < U[static_cast<std::size_t>(i + 1)]) || last) ? 1.0 : 0.0;
  }
  double r = 0.0;
  const double d1 = U[static_cast<std::size_t>(i + p)] - U[static_cast<std::size_t>(i)];
  const double d2 = U[static_cast<std::size_t>(i + p + 1)] - U[static_cast<std::size_t>(i + 1)];
  if (d1 > 0) r += (t - U[static_cast<std::size_t>(i)]) / d1 * cox_de_boor(i, p - 1, t, U);
  if (d2 > 0) r += (U[static_cast<std::size_t>(i + p + 1)] - t) / d2 * cox_de_boor(i + 1, p - 1, t, U);
  return r;
}

std::vector<double> clamped_knots(int m, double T) {
  std::vector<double> U(4, 0.0);
  for (int k = 1; k < m; ++k) U.push_back(T * k / m);
  for (int i = 0; i < 4; ++i) U.push_back(T);
  return U;
}

double eval_scalar(const CubicBSplineBasis& b, const Eigen::VectorXd& c, double t, double T, int der) {
  double w[4];
  const int first = b.weights(t, T, der, w);
  double acc = 0.0;
  for (int i = 0; i < 4; ++i) acc += w[i] * c(first + i);
  return acc;
}

}  // namespace

TEST(BSpline, BasisMatchesCoxDeBoorDefinition) {
  for (int m = 1; m <= 9; ++m) {
    const double T = 3.7;
    const CubicBSplineBasis basis(m);
    const auto U = clamped_knots(m, T);
    for (int s = 0; s <= 200; ++s) {
      const double t = T * s / 200.0;
      double w[4];
      const int first = basis.weights(t, T, 0, w);
      double sum = 0.0;
      for (int j = 0; j < basis.num_control_points(); ++j) {
        const double expected = cox_de_boor(j, 3, t, U);
        const double got = (j >= first && j < first + 4) ? w[j - first] : 0.0;
        ASSERT_NEAR(got, expected, 1e-13) << "m=" << m << " t=" << t << " j=" << j;
        sum += got;
      }
      ASSERT_NEAR(sum, 1.0, 1e-14) << "partition of unity, m=" << m << " t=" << t;
    }
  }
}

TEST(BSpline, DerivativesMatchFiniteDifferences) {
  std::mt19937_64 rng(20240601);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  for (int m = 1; m <= 8; ++m) {
    const double T = 5.0;
    const CubicBSplineBasis basis(m);
    Eigen::VectorXd c(basis.num_control_points());
    for (Eigen::Index i = 0; i < c.size(); ++i) c(i) = U(rng);
    const double eps = 1e-6;
    for (int s = 1; s < 100; ++s) {
      const double t = T * (s + 0.37) / 100.5;  // avoid knots, where qddd jumps
      for (int der = 1; der <= 3; ++der) {
        const double fd =
            (eval_scalar(basis, c, t + eps, T, der - 1) - eval_scalar(basis, c, t - eps, T, der - 1)) / (2 * eps);
        const double an = eval_scalar(basis, c, t, T, der);
        ASSERT_NEAR(an, fd, 1e-6 * (1.0 + std::abs(an))) << "m=" << m << " t=" << t << " derivative " << der;
      }
    }
  }
}

TEST(BSpline, ContinuousUpToSecondDerivativeAtKnots) {
  std::mt19937_64 rng(99);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  const int m = 6;
  const double T = 5.0, h = T / m;
  const CubicBSplineBasis basis(m);
  Eigen::VectorXd c(basis.num_control_points());
  for (Eigen::Index i = 0; i < c.size(); ++i) c(i) = U(rng);
  for (int k = 1; k < m; ++k) {
    // Left limit from span k-1 evaluated at its end (u = 1) through the span matrix directly.
    const Eigen::Matrix4d& Sl = basis.span_matrix(k - 1);
    const Eigen::Vector4d al = Sl * c.segment<4>(k - 1);
    const double left[3] = {al.sum(), (al(1) + 2 * al(2) + 3 * al(3)) / h, (2 * al(2) + 6 * al(3)) / (h * h)};
    for (int der = 0; der < 3; ++der)
      EXPECT_NEAR(left[der], eval_scalar(basis, c, k * h, T, der), 1e-12) << "knot " << k << " derivative " << der;
  }
}

TEST(BSpline, BoundaryConditionsHoldTo1e12) {
  std::mt19937_64 rng(1234);
  std::uniform_real_distribution<double> U(-2.0, 2.0);
  for (int trial = 0; trial < 200; ++trial) {
    const int nj = 7, nb = 2 + trial % 9;
    const double T = 0.5 + 10.0 * (U(rng) + 2.0) / 4.0;
    Eigen::MatrixXd P(nj, nb);
    Eigen::VectorXd q0(nj), qd0(nj);
    for (Eigen::Index i = 0; i < P.size(); ++i) P.data()[i] = U(rng);
    for (int j = 0; j < nj; ++j) {
      q0(j) = U(rng);
      qd0(j) = U(rng);
    }
    for (EndCondition end : {EndCondition::Rest, EndCondition::Free}) {
      Eigen::MatrixXd C;
      control_points_from_parameters(P, q0, qd0, T, end, C);
      const JointSpline s(C, T);
      Eigen::VectorXd q(nj), qd(nj), qdd(nj);
      s.evaluate(0.0, &q, &qd, &qdd);
      EXPECT_LE((q - q0).cwiseAbs().maxCoeff(), 1e-12);
      EXPECT_LE((qd - qd0).cwiseAbs().maxCoeff(), 1e-12 * (1.0 + qd0.cwiseAbs().maxCoeff()));
      s.evaluate(T, &q, &qd, &qdd);
      if (end == EndCondition::Rest) {
        EXPECT_LE(qd.cwiseAbs().maxCoeff(), 1e-12) << "trial " << trial;
        EXPECT_LE((q - P.col(nb - 1)).cwiseAbs().maxCoeff(), 1e-12);
        EXPECT_EQ(s.basis().num_spans(), nb);
      } else {
        EXPECT_LE((q - P.col(nb - 1)).cwiseAbs().maxCoeff(), 1e-12);
        EXPECT_EQ(s.basis().num_spans(), nb - 1);
      }
    }
  }
}

TEST(BSpline, LinearPrecisionAtGrevilleAbscissae) {
  // Control points sampling a line at the Greville abscissae reproduce the line exactly: the
  // property the Eq. 16 ramp relies on.
  for (int m = 1; m <= 8; ++m) {
    const CubicBSplineBasis basis(m);
    const double T = 4.0;
    Eigen::VectorXd c(basis.num_control_points());
    for (int j = 0; j < c.size(); ++j) c(j) = 0.7 - 1.3 * basis.greville_fraction(j) * T;
    for (int s = 0; s <= 50; ++s) {
      const double t = T * s / 50.0;
      EXPECT_NEAR(eval_scalar(basis, c, t, T, 0), 0.7 - 1.3 * t, 1e-13);
    }
  }
  const CubicBSplineBasis b6(6);  // clamped cubic: 0, h/3, h, 2h, ..., T - h/3, T
  EXPECT_DOUBLE_EQ(b6.greville_fraction(0), 0.0);
  EXPECT_NEAR(b6.greville_fraction(1), 1.0 / 18.0, 1e-15);
  EXPECT_NEAR(b6.greville_fraction(2), 1.0 / 6.0, 1e-15);
  EXPECT_NEAR(b6.greville_fraction(7), 1.0 - 1.0 / 18.0, 1e-15);
}

TEST(BSpline, RejectsBadConstruction) {
  EXPECT_THROW(CubicBSplineBasis(0), tumblegrasp::Error);
  EXPECT_THROW(JointSpline(Eigen::MatrixXd::Zero(2, 3), 1.0), tumblegrasp::Error);
  EXPECT_THROW(JointSpline(Eigen::MatrixXd::Zero(2, 5), 0.0), tumblegrasp::Error);
  Eigen::MatrixXd C;
  EXPECT_THROW(control_points_from_parameters(Eigen::MatrixXd::Zero(2, 1), Eigen::VectorXd::Zero(2),
                                              Eigen::VectorXd::Zero(2), 1.0, EndCondition::Free, C),
               tumblegrasp::Error);
  EXPECT_THROW(control_points_from_parameters(Eigen::MatrixXd::Zero(2, 3), Eigen::VectorXd::Zero(3),
                                              Eigen::VectorXd::Zero(2), 1.0, EndCondition::Rest, C),
               tumblegrasp::Error);
}
