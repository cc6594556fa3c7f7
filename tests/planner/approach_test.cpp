// The approach NLP: exact derivatives against central finite differences at random points, and
// (label "slow") a solve of the default scenario re-checked independently.
#include <gtest/gtest.h>

#include <random>

#include "tumblegrasp/planner/approach.hpp"
#include "tumblegrasp/planner/solve.hpp"

namespace tumblegrasp::planner {
namespace {

struct Fixture {
  Scenario sc = default_scenario();
  ScenarioModels models = load_models(sc);
};

Fixture& fixture() {
  static Fixture s;
  return s;
}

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
        const double h = 1e-6;
        Eigen::VectorXd xp = x, xm = x, gp, gm;
        xp[i] += h;
        xm[i] -= h;
        double fp, fm;
        p.evaluate(xp, false, fp, gp, nullptr, nullptr);
        p.evaluate(xm, false, fm, gm, nullptr, nullptr);
        const double dfd = (fp - fm) / (2 * h);
        worst_f = std::max(worst_f, std::abs(dfd - grad[i]) / (1.0 + std::abs(grad[i])));
        const Eigen::VectorXd dg = (gp - gm) / (2 * h);
        for (int r = 0; r < p.num_constraints(); ++r) {
          const double e = std::abs(dg[r] - J(r, i)) / (1.0 + std::abs(J(r, i)));
          if (e > worst_g) {
            worst_g = e;
            where = p.constraint_names()[static_cast<size_t>(r)] + " / x[" + std::to_string(i) + "]";
          }
        }
      }
      EXPECT_LT(worst_f, 1e-6) << "w = " << w.transpose();
      EXPECT_LT(worst_g, 1e-6) << "w = " << w.transpose() << " worst at " << where;
    }
  }
}

}  // namespace
}  // namespace tumblegrasp::planner

