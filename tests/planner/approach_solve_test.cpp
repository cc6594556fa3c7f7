// A solve of the approach NLP on the default scenario (label "slow").
#include <gtest/gtest.h>

#include <iostream>

#include "tumblegrasp/planner/approach.hpp"
#include "tumblegrasp/planner/solve.hpp"
#include "fixture.hpp"

namespace tumblegrasp::planner {
namespace {

using test::Fixture;
using test::fixture;

}  // namespace
}  // namespace tumblegrasp::planner

namespace tumblegrasp::planner {
namespace {

// From the deterministic initial guess the solver converges (Newton steps on the differenced
// Hessian) to a point that meets every constraint with less energy; the statistics describe exactly
// the returned point; a second solve from the same input is bit-identical.
TEST(ApproachSolve, DefaultScenarioAtRest) {
  Fixture& s = fixture();
  ApproachProblem p(s.sc, s.models, Eigen::Vector3d::Zero());
  const Eigen::VectorXd x0 = p.initial_guess();
  double f0;
  Eigen::VectorXd g0, lo, hi;
  p.evaluate(x0, false, f0, g0, nullptr, nullptr);
  p.constraint_bounds(lo, hi);
  PlannerSettings settings = s.sc.planner;
  settings.print_level = std::getenv("TG_IPOPT_PRINT") ? 5 : 0;
  const SolveResult r = solve(p, x0, settings);
  std::cout << "status " << r.stats.ipopt_status_name << " iters " << r.stats.iterations << " cost " << r.stats.cost
            << " (start " << f0 << ", start violation " << max_violation(g0, lo, hi) << ") viol "
            << r.stats.max_violation << " (" << r.stats.worst_constraint << ") wall " << r.stats.wall_time_s
            << " s, f evals " << r.stats.function_evaluations << " d evals " << r.stats.derivative_evaluations << "\n";
  EXPECT_TRUE(r.stats.succeeded()) << r.stats.ipopt_status_name;
  EXPECT_LE(r.stats.max_violation, 1e-6) << r.stats.worst_constraint << " (" << r.stats.ipopt_status_name << ")";
  EXPECT_GT(r.stats.hessian_evaluations, 0);
  EXPECT_LT(r.stats.cost, f0);
  double f;
  Eigen::VectorXd g;
  p.evaluate(r.x, false, f, g, nullptr, nullptr);
  EXPECT_EQ(f, r.stats.cost);
  EXPECT_EQ(max_violation(g, lo, hi), r.stats.max_violation);
  const SolveResult again = solve(p, x0, settings);
  EXPECT_EQ(again.stats.ipopt_status, r.stats.ipopt_status);
  EXPECT_EQ(again.stats.iterations, r.stats.iterations);
  EXPECT_TRUE(again.x == r.x) << "same input, different result";
}

}  // namespace
}  // namespace tumblegrasp::planner

