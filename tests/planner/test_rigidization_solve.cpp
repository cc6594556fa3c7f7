// A solve of the rigidization NLP from its initial guess on a realistic grasp (label "slow").
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>

#include "tumblegrasp/dynamics/algorithms.hpp"

#include "fixture.hpp"
#include "independent_cost.hpp"
#include "rigidization_fixture.hpp"
#include "tumblegrasp/planner/rigidization.hpp"
#include "tumblegrasp/planner/solve.hpp"

namespace tumblegrasp::planner {
namespace {

using test::Fixture;
using test::fixture;

// The grasp at the end of a perfect tracking phase for a 1 deg/s tumble (the paper's rigidization
// case): the solver lowers the energy and returns a point within every bound; its reported cost
// agrees with an independent integral of the compound's torques.
TEST(RigidizationSolve, OneDegreePerSecondGrasp) {
  Fixture& s = fixture();
  const RigidizationStart st = test::grasp_start(s, Eigen::Vector3d(0, 0, M_PI / 180.0));
  RigidizationProblem p(s.sc, s.models, st);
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
  // The joints must absorb the kinetic energy of the relative motion, dE = E(t_f3) - E(0) = integral of
  // tau^T qd, so by Cauchy-Schwarz the cost is at least dE^2 / t_f3 for the returned final
  // configuration: how far from that the solver stopped.
  {
    const auto ends = p.sample(r.x, {0.0, p.duration()});
    const dynamics::Model& m = p.compound_model();
    dynamics::Data d(m);
    double E[2];
    for (int k = 0; k < 2; ++k) {
      dynamics::forward_kinematics(m, d, ends[static_cast<size_t>(k)].H_IB, ends[static_cast<size_t>(k)].q);
      Eigen::VectorXd nu(6 + m.n_joints);
      nu << ends[static_cast<size_t>(k)].base_twist, ends[static_cast<size_t>(k)].qd;
      E[k] = dynamics::kinetic_energy(m, d, nu);
    }
    const double bound = (E[1] - E[0]) * (E[1] - E[0]) / p.duration();
    std::cout << "energy " << E[0] << " J -> " << E[1] << " J: cost bound dE^2 / t_f3 = " << bound << ", cost / bound "
              << r.stats.cost / bound << "\n";
    EXPECT_GE(r.stats.cost, bound * (1 - 1e-6));
  }
  EXPECT_LE(r.stats.max_constraint_violation, 1e-6)
      << r.stats.worst_constraint << " (" << r.stats.ipopt_status_name << ")";
  EXPECT_LT(r.stats.cost, f0);
  EXPECT_TRUE(r.stats.succeeded()) << r.stats.ipopt_status_name
                                   << " (the acceleration tie-breaker should make it converge)";
  // The reported cost against an independent computation: torques from the compound's dynamics
  // (CRBA + RNEA at the sampled base motion, not the NLP's evaluator), the integral of
  // (tau^T qd)^2 + acceleration_weight |qdd|^2 by Simpson's rule on 2000 intervals.
  {
    const test::IndependentCost ic = test::rigidization_cost(p, r.x, s.sc.planner.rigidization.acceleration_weight);
    const double cost = ic.cost, tau_diff = ic.torque_difference;
    std::cout << "independent cost " << cost << " (reported " << r.stats.cost << "), torque difference " << tau_diff
              << " N m\n";
    EXPECT_NEAR(cost, r.stats.cost, 1e-5 * std::abs(r.stats.cost));
    EXPECT_LT(tau_diff, 1e-9);
  }
  // The reported violation is the one at the returned point (the solver's own bookkeeping).
  double f;
  Eigen::VectorXd g;
  p.evaluate(r.x, false, f, g, nullptr, nullptr);
  EXPECT_EQ(max_violation(g, lo, hi), r.stats.max_constraint_violation);
  // The solution, re-sampled densely, stays within the joint limits between via points too and
  // ends at rest.
  std::vector<double> times;
  for (int i = 0; i <= 200; ++i) times.push_back(i * p.duration() / 200);
  const auto samples = p.sample(r.x, times);
  for (const RigidizationSample& smp : samples) {
    EXPECT_TRUE((smp.q.array() >= s.models.chaser.q_min.array()).all()) << "t = " << smp.t;
    EXPECT_TRUE((smp.q.array() <= s.models.chaser.q_max.array()).all()) << "t = " << smp.t;
    EXPECT_TRUE((smp.qd.cwiseAbs().array() <= s.models.chaser.qd_max.array()).all()) << "t = " << smp.t;
  }
  EXPECT_LT(samples.back().qd.norm(), 1e-12);
}

}  // namespace
}  // namespace tumblegrasp::planner
