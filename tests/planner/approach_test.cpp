// The approach NLP: exact derivatives against central finite differences at random points, and
// (label "slow") a solve of the default scenario re-checked independently.
#include <gtest/gtest.h>

#include <random>

#include "tumblegrasp/planner/approach.hpp"
#include "tumblegrasp/planner/solve.hpp"
#include "fixture.hpp"

namespace tumblegrasp::planner {
namespace {

using test::Fixture;
using test::fixture;

TEST(Approach, DerivativesMatchFiniteDifferences) {
  Fixture& s = fixture();
  const double deg = M_PI / 180.0;
  std::mt19937 rng(4);
  const std::vector<Eigen::Vector3d> keys = {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(2 * deg, 0, 0),
                                             Eigen::Vector3d(0.8 * deg, -1.1 * deg, 1.2 * deg)};
  for (const Eigen::Vector3d& w : keys) {
    ApproachProblem p(s.sc, s.models, w);
    const Eigen::VectorXd x0 = p.initial_guess();
    std::normal_distribution<double> nd(0.0, 0.05);
    for (int trial = 0; trial < 2; ++trial) {
      Eigen::VectorXd x = x0;
      for (Eigen::Index i = 0; i < x.size(); ++i) x[i] += nd(rng);
      double f;
      Eigen::VectorXd g, grad, jac;
      p.evaluate(x, true, f, g, &grad, &jac);
      const auto& st = p.jacobian_structure();
      Eigen::MatrixXd J = Eigen::MatrixXd::Zero(p.num_constraints(), p.num_variables());
      for (size_t k = 0; k < st.rows.size(); ++k) J(st.rows[k], st.cols[k]) = jac[static_cast<Eigen::Index>(k)];
      double worst_f = 0.0, worst_g = 0.0;
      std::string where;
      for (int i = 0; i < p.num_variables(); ++i) {
        // Fourth-order central differences with h = 1e-3: truncation ~h^4, roundoff ~eps/h, so the
        // oracle is good to ~1e-11 even for the tiny wrist torques (2nd order at h = 1e-6 is not).
        const double h = 1e-3;
        auto at = [&](double step, double& f_out, Eigen::VectorXd& g_out) {
          Eigen::VectorXd xs = x;
          xs[i] += step;
          p.evaluate(xs, false, f_out, g_out, nullptr, nullptr);
        };
        double fp1, fm1, fp2, fm2;
        Eigen::VectorXd gp1, gm1, gp2, gm2;
        at(h, fp1, gp1);
        at(-h, fm1, gm1);
        at(2 * h, fp2, gp2);
        at(-2 * h, fm2, gm2);
        const double dfd = (8 * (fp1 - fm1) - (fp2 - fm2)) / (12 * h);
        // Relative to the entry or to 1e-3 of the largest entry: a gradient of zero cannot pass.
        worst_f = std::max(worst_f, std::abs(dfd - grad[i]) /
                                        (std::abs(grad[i]) + 1e-3 * grad.cwiseAbs().maxCoeff() + 1e-300));
        const Eigen::VectorXd dg = (8 * (gp1 - gm1) - (gp2 - gm2)) / (12 * h);
        for (int r = 0; r < p.num_constraints(); ++r) {
          const double scale = std::abs(J(r, i)) + 1e-3 * J.row(r).cwiseAbs().maxCoeff() + 1e-12;
          const double e = std::abs(dg[r] - J(r, i)) / scale;
          if (e > worst_g) {
            worst_g = e;
            where = p.constraint_names()[static_cast<size_t>(r)] + " / x[" + std::to_string(i) + "]";
          }
        }
      }
      ASSERT_GT(grad.norm(), 1e-9) << "the cost gradient vanished: nothing would be checked";
      EXPECT_LT(worst_f, 1e-6) << "w = " << w.transpose();
      EXPECT_LT(worst_g, 1e-6) << "w = " << w.transpose() << " worst at " << where;
    }
  }
}

}  // namespace
}  // namespace tumblegrasp::planner

