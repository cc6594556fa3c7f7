// The Hessian the Ipopt adapter gives in `difference` mode (forward differences of the exact
// Lagrangian gradient, symmetrized) against 4th-order central differences of that gradient computed
// here, for the approach and the rigidization NLPs, at their initial guesses with seeded random
// multipliers. A failure prints the entry.
#include <gtest/gtest.h>

#include <iostream>
#include <random>

#include "fixture.hpp"
#include "rigidization_fixture.hpp"
#include "tumblegrasp/planner/scenario.hpp"
#include "tumblegrasp/planner/solve.hpp"

namespace tumblegrasp::planner {
namespace {

template <typename Problem>
Eigen::VectorXd lagrangian_gradient(Problem& p, const Eigen::VectorXd& x, double sigma, const Eigen::VectorXd& lambda) {
  double f;
  Eigen::VectorXd g, grad, jac;
  p.evaluate(x, true, f, g, &grad, &jac);
  Eigen::VectorXd out = sigma * grad;
  const JacobianStructure& s = p.jacobian_structure();
  for (size_t k = 0; k < s.rows.size(); ++k) out[s.cols[k]] += lambda[s.rows[k]] * jac[static_cast<Eigen::Index>(k)];
  return out;
}

template <typename Problem>
void expect_matches_central_differences(Problem& p, const Eigen::VectorXd& x, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> nd(0.0, 1.0);
  Eigen::VectorXd lambda(p.num_constraints());
  for (Eigen::Index i = 0; i < lambda.size(); ++i) lambda[i] = 0.01 * nd(rng);
  const double sigma = 1e3;  // an objective scaling like Ipopt's (cost ~ 1e-5 .. 1e-3)
  const Eigen::MatrixXd H = difference_hessian(p, x, sigma, lambda);
  ASSERT_EQ(H.rows(), x.size());
  EXPECT_EQ((H - H.transpose()).cwiseAbs().maxCoeff(), 0.0);
  const auto n = x.size();
  Eigen::MatrixXd C(n, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    auto at = [&](double e) {
      Eigen::VectorXd xe = x;
      xe[i] += e;
      return lagrangian_gradient(p, xe, sigma, lambda);
    };
    const double e = 1e-3;
    C.col(i) = (8.0 * (at(e) - at(-e)) - (at(2 * e) - at(-2 * e))) / (12.0 * e);
  }
  const Eigen::MatrixXd Cs = 0.5 * (C + C.transpose());
  const double scale = Cs.cwiseAbs().maxCoeff();
  ASSERT_GT(scale, 0.0);
  for (Eigen::Index r = 0; r < n; ++r)
    for (Eigen::Index c = 0; c < n; ++c)
      ASSERT_LE(std::abs(H(r, c) - Cs(r, c)), 1e-4 * scale)
          << "(" << r << ", " << c << "): " << H(r, c) << " vs " << Cs(r, c) << " (scale " << scale << ")";
}

TEST(DifferenceHessian, ApproachMatchesCentralDifferencesOfTheGradient) {
  const auto& f = test::mechanics_fixture();
  ApproachProblem p(f.sc, f.models, Eigen::Vector3d(0.01, -0.02, 0.015));
  expect_matches_central_differences(p, p.initial_guess(), 3);
}

TEST(DifferenceHessian, RigidizationMatchesCentralDifferencesOfTheGradient) {
  const auto& f = test::mechanics_fixture();
  RigidizationProblem p(f.sc, f.models, test::grasp_start(f, Eigen::Vector3d(0.01, 0.015, -0.02)));
  expect_matches_central_differences(p, p.initial_guess(), 4);
}

// Multipliers -1 (an active lower bound's) on a problem's collision rows, 0 on the others; `rows`
// gets their number.
template <typename Problem>
Eigen::VectorXd collision_multipliers(const Problem& p, int& rows) {
  Eigen::VectorXd lambda = Eigen::VectorXd::Zero(p.num_constraints());
  rows = 0;
  for (int r = 0; r < p.num_constraints(); ++r)
    if (p.constraint_names()[static_cast<size_t>(r)].find(".collision.") != std::string::npos) {
      lambda[r] = -1.0;
      ++rows;
    }
  return lambda;
}

// Calls check(problem, w, multipliers) for the approach with the collision section at two tumble
// states w, the multipliers -1 on the collision rows (3 per via point) and 0 elsewhere.
template <typename Check>
void for_approach_collision_cases(Check&& check) {
  const auto& [sc, models] = test::fixture();
  ASSERT_NE(models.collision, nullptr);
  for (const Eigen::Vector3d& w : {Eigen::Vector3d(0.014, -0.019, 0.021), Eigen::Vector3d(0.0, 0.0349, 0.0)}) {
    ApproachProblem p(sc, models, w);
    int rows = 0;
    const Eigen::VectorXd lambda = collision_multipliers(p, rows);
    ASSERT_EQ(rows, 3 * sc.planner.approach.via_points);
    check(p, w, lambda);
  }
}

// The approach's collision rows are differenced with their pairs frozen at x (solve.hpp): their
// curvature alone (multipliers on the collision rows only, no cost) against 4th-order central
// differences of the exact gradient (GJK at every point), at the initial guesses of two tumble
// states. The closest points are refined down to a rounding floor of about 1e-9 m, which over the
// 1e-6 steps leaves about 1% of the largest entry.
TEST(DifferenceHessian, ApproachCollisionCurvatureWithFrozenPairsIsNearTheExactOne) {
  for_approach_collision_cases([](ApproachProblem& p, const Eigen::Vector3d& w, const Eigen::VectorXd& lambda) {
    const Eigen::VectorXd x = p.initial_guess();
    const Eigen::MatrixXd H = difference_hessian(p, x, 0.0, lambda);
    const auto n = x.size();
    Eigen::MatrixXd C(n, n);
    for (Eigen::Index i = 0; i < n; ++i) {
      auto at = [&](double e) {
        Eigen::VectorXd xe = x;
        xe[i] += e;
        return lagrangian_gradient(p, xe, 0.0, lambda);
      };
      const double e = 1e-4;
      C.col(i) = (8.0 * (at(e) - at(-e)) - (at(2 * e) - at(-2 * e))) / (12.0 * e);
    }
    const Eigen::MatrixXd Cs = 0.5 * (C + C.transpose());
    const double scale = Cs.cwiseAbs().maxCoeff();
    const double err = (H - Cs).cwiseAbs().maxCoeff() / scale;
    std::cout << "collision curvature, w = " << w.transpose() << ": largest entry " << scale
              << " m/rad^2, frozen pairs off by " << err << " of it\n";
    EXPECT_GT(scale, 1e-3);
    EXPECT_LT(err, 0.03);
  });
}

// HessianMode::Structured: the rigidization's Hessian from the local second derivatives, chained
// through the spline basis and the attitude sensitivity, against the differenced one. What it
// leaves out (the attitude's second-order sensitivity) is small for a tumbling Target of this
// size: within 2e-4 of the Hessian's largest entry (7.7e-5 and 9.8e-5 measured); with zero
// multipliers on the torque rows their curvature vanishes from both.
template <typename Problem>
double structured_vs_differenced(Problem& p, const Eigen::VectorXd& x, const Eigen::VectorXd& lambda, double sigma) {
  Eigen::MatrixXd Hs;
  EXPECT_TRUE(p.structured_hessian(x, sigma, lambda, Hs));
  EXPECT_EQ((Hs - Hs.transpose()).cwiseAbs().maxCoeff(), 0.0);
  const Eigen::MatrixXd Hd = difference_hessian(p, x, sigma, lambda);
  const double scale = Hd.cwiseAbs().maxCoeff();
  EXPECT_GT(scale, 0.0);
  return (Hs - Hd).cwiseAbs().maxCoeff() / scale;
}

TEST(StructuredHessian, RigidizationMatchesTheDifferencedHessian) {
  const auto& f = test::mechanics_fixture();
  for (const Eigen::Vector3d& w : {Eigen::Vector3d(0.01, 0.015, -0.02), Eigen::Vector3d(0.0, 0.0349, 0.0)}) {
    RigidizationProblem p(f.sc, f.models, test::grasp_start(f, w));
    std::mt19937 rng(5);
    std::normal_distribution<double> nd(0.0, 1.0);
    Eigen::VectorXd lambda(p.num_constraints());
    for (Eigen::Index i = 0; i < lambda.size(); ++i) lambda[i] = 0.01 * nd(rng);
    Eigen::VectorXd x = p.initial_guess();
    const double err = structured_vs_differenced(p, x, lambda, 1e3);
    std::cout << "structured vs differenced, w = " << w.transpose() << ": " << err << "\n";
    EXPECT_LT(err, 2e-4);
    const double err0 = structured_vs_differenced(p, x, Eigen::VectorXd::Zero(p.num_constraints()), 1e3);
    std::cout << "  zero multipliers: " << err0 << "\n";
    EXPECT_LT(err0, 2e-4);
  }
}

// With the collision rows, whose curvature the structured Hessian differences with the pairs frozen
// at each via point (the differenced one runs GJK at every step): multipliers on the collision rows
// only, at the initial guesses of two tumble states.
TEST(StructuredHessian, RigidizationCollisionCurvatureMatchesTheDifferencedHessian) {
  const auto& f = test::fixture();
  const auto& [sc, models] = f;
  ASSERT_NE(models.collision, nullptr);
  for (const Eigen::Vector3d& w : {Eigen::Vector3d(0.01, 0.015, -0.02), Eigen::Vector3d(0.0, 0.0349, 0.0)}) {
    RigidizationProblem p(sc, models, test::grasp_start(f, w));  // the start does not depend on the section
    int rows = 0;
    const Eigen::VectorXd lambda = collision_multipliers(p, rows);
    ASSERT_GT(rows, 0);
    const double err = structured_vs_differenced(p, p.initial_guess(), lambda, 0.0);
    std::cout << "structured vs differenced collision curvature, w = " << w.transpose() << ": " << err << "\n";
    EXPECT_LT(err, 0.03);
  }
}

// The approach's structured Hessian is exact up to its forward differences (the attitude's
// curvature included): against the differenced one within 1e-5 of the largest entry, with seeded
// random multipliers on every row, on the rows that depend on the attitude (camera, terminal) only,
// and with the cost alone, at the initial guesses of two tumble states.
Eigen::VectorXd random_multipliers(int rows, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> nd(0.0, 1.0);
  Eigen::VectorXd lambda(rows);
  for (Eigen::Index i = 0; i < lambda.size(); ++i) lambda[i] = 0.01 * nd(rng);
  return lambda;
}

TEST(StructuredHessian, ApproachMatchesTheDifferencedHessian) {
  const auto& f = test::mechanics_fixture();
  for (const Eigen::Vector3d& w : {Eigen::Vector3d(0.01, -0.02, 0.015), Eigen::Vector3d(0.0, 0.0349, 0.0)}) {
    ApproachProblem p(f.sc, f.models, w);
    const Eigen::VectorXd x = p.initial_guess();
    const Eigen::VectorXd lambda = random_multipliers(p.num_constraints(), 7);
    Eigen::VectorXd attitude_rows = Eigen::VectorXd::Zero(p.num_constraints());
    for (int r = 0; r < p.num_constraints(); ++r) {
      const std::string& name = p.constraint_names()[static_cast<size_t>(r)];
      if (name.rfind("camera[", 0) == 0 || name.rfind("terminal", 0) == 0) attitude_rows[r] = lambda[r];
    }
    ASSERT_GT(attitude_rows.cwiseAbs().sum(), 0.0);
    const double err = structured_vs_differenced(p, x, lambda, 1e3);
    const double err_att = structured_vs_differenced(p, x, attitude_rows, 0.0);
    const double err0 = structured_vs_differenced(p, x, Eigen::VectorXd::Zero(p.num_constraints()), 1e3);
    std::cout << "approach structured vs differenced, w = " << w.transpose() << ": " << err
              << "; camera and terminal rows only " << err_att << "; cost only " << err0 << "\n";
    EXPECT_LT(err, 1e-5);
    EXPECT_LT(err_att, 1e-5);
    EXPECT_LT(err0, 1e-5);
  }
}

// With the collision rows (both Hessians difference them with the pairs frozen, the structured one
// per via point): multipliers on the collision rows only.
TEST(StructuredHessian, ApproachCollisionCurvatureMatchesTheDifferencedHessian) {
  for_approach_collision_cases([](ApproachProblem& p, const Eigen::Vector3d& w, const Eigen::VectorXd& lambda) {
    const double err = structured_vs_differenced(p, p.initial_guess(), lambda, 0.0);
    std::cout << "approach structured vs differenced collision curvature, w = " << w.transpose() << ": " << err << "\n";
    EXPECT_LT(err, 0.02);
  });
}

// A solve with the structured Hessian ends where the differenced one does.
TEST(StructuredHessian, ApproachSolveEndsAtTheDifferencedSolvesCost) {
  const auto& f = test::mechanics_fixture();
  ApproachProblem p(f.sc, f.models, Eigen::Vector3d(0.0, 0.0, 0.0175));
  PlannerSettings s = f.sc.planner;
  s.hessian = HessianMode::Difference;
  const SolveResult d = solve(p, p.initial_guess(), s);
  s.hessian = HessianMode::Structured;
  const SolveResult r = solve(p, p.initial_guess(), s);
  ASSERT_TRUE(d.stats.succeeded()) << d.stats.ipopt_status_name;
  ASSERT_TRUE(r.stats.succeeded()) << r.stats.ipopt_status_name;
  std::cout << "approach iterations: differenced " << d.stats.iterations << ", structured " << r.stats.iterations
            << "; costs " << d.stats.cost << ", " << r.stats.cost << "\n";
  EXPECT_NEAR(r.stats.cost, d.stats.cost, 1e-6 * d.stats.cost);
  EXPECT_LE((r.x - d.x).cwiseAbs().maxCoeff(), 1e-4);
}

template <typename Problem>
void expect_size_errors(Problem& p) {
  Eigen::MatrixXd H;
  EXPECT_THROW(p.structured_hessian(p.initial_guess(), 1.0, Eigen::VectorXd::Zero(3), H), Error);
  EXPECT_THROW(p.structured_hessian(Eigen::VectorXd::Zero(2), 1.0, Eigen::VectorXd::Zero(p.num_constraints()), H),
               Error);
}

TEST(StructuredHessian, RejectsWrongSizes) {
  const auto& f = test::mechanics_fixture();
  RigidizationProblem r(f.sc, f.models, test::grasp_start(f, Eigen::Vector3d(0.01, 0.0, 0.0)));
  expect_size_errors(r);
  ApproachProblem a(f.sc, f.models, Eigen::Vector3d(0.01, 0.0, 0.0));
  expect_size_errors(a);
}

}  // namespace
}  // namespace tumblegrasp::planner
