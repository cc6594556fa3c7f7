// A solve of the approach NLP on the default scenario (label "slow").
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>

#include "fixture.hpp"
#include "independent_cost.hpp"
#include "tumblegrasp/planner/approach.hpp"
#include "tumblegrasp/planner/solve.hpp"

namespace tumblegrasp::planner {
namespace {

using test::Fixture;
using test::fixture;

}  // namespace
}  // namespace tumblegrasp::planner

namespace tumblegrasp::planner {
namespace {

// From the deterministic initial guess the solver converges (Newton steps on the differenced
// Hessian) to a point that meets every constraint with less energy; its reported cost agrees with
// an independent integral of the dynamics' torques; a second solve from the same input is bit-identical.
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
            << r.stats.max_constraint_violation << " (" << r.stats.worst_constraint << ") wall " << r.stats.wall_time_s
            << " s, f evals " << r.stats.function_evaluations << " d evals " << r.stats.derivative_evaluations << "\n";
  EXPECT_TRUE(r.stats.succeeded()) << r.stats.ipopt_status_name;
  EXPECT_LE(r.stats.max_constraint_violation, 1e-6)
      << r.stats.worst_constraint << " (" << r.stats.ipopt_status_name << ")";
  EXPECT_GT(r.stats.hessian_evaluations, 0);
  EXPECT_LT(r.stats.cost, f0);
  // The reported cost against an independent computation: the integral of (tau^T qd)^2 with
  // torques from the dynamics at zero momentum (not the NLP's AD evaluator), by Simpson's rule on
  // 3000 intervals (not Gauss-Legendre per span).
  {
    const test::IndependentCost ic = test::approach_cost(p, r.x, s.models.chaser);
    const double cost = ic.cost, tau_diff = ic.torque_difference;
    std::cout << "independent cost " << cost << " (reported " << r.stats.cost << "), torque difference " << tau_diff
              << " N m\n";
    // The torques agree to 1e-14 N m; the NLP's quadrature (planner.approach.cost_points_per_span
    // Gauss-Legendre points per 3 s knot span) and Simpson on 5 ms intervals agree to 1e-5 at the
    // solver's optimum, where the power is placed to suit the rule (4 points were 11.9% under).
    EXPECT_NEAR(cost, r.stats.cost, 1e-5 * std::abs(r.stats.cost));
    EXPECT_LT(tau_diff, 1e-9);
  }
  // The reported violation is the one at the returned point (the solver's own bookkeeping).
  double f;
  Eigen::VectorXd g;
  p.evaluate(r.x, false, f, g, nullptr, nullptr);
  EXPECT_EQ(max_violation(g, lo, hi), r.stats.max_constraint_violation);
  const SolveResult again = solve(p, x0, settings);
  EXPECT_EQ(again.stats.solver_status, r.stats.solver_status);
  EXPECT_EQ(again.stats.iterations, r.stats.iterations);
  EXPECT_TRUE(again.x == r.x) << "same input, different result";
}

}  // namespace
}  // namespace tumblegrasp::planner
