#pragma once
// Benchmark loops shared by the planner's problem benchmarks: one evaluation of cost and constraints,
// and one with exact derivatives (cost gradient + constraint Jacobian), of any problem with the
// ApproachProblem / RigidizationProblem evaluate() signature. Their ratio is the
// gradient-to-function cost ratio.
#include <benchmark/benchmark.h>

#include <Eigen/Core>

#include "tumblegrasp/planner/scenario.hpp"

namespace tumblegrasp::planner::bench {

/// The default scenario and its models, loaded once per benchmark program.
struct DefaultFixture {
  Scenario sc = default_scenario();
  ScenarioModels models = load_models(sc);
};
inline DefaultFixture& default_fixture() {
  static DefaultFixture f;
  return f;
}

template <typename Problem>
void evaluate_function(benchmark::State& state, Problem& problem, const Eigen::VectorXd& x) {
  double cost;
  Eigen::VectorXd g;
  for (auto _ : state) {
    problem.evaluate(x, false, cost, g, nullptr, nullptr);
    benchmark::DoNotOptimize(cost);
  }
}

template <typename Problem>
void evaluate_derivatives(benchmark::State& state, Problem& problem, const Eigen::VectorXd& x) {
  double cost;
  Eigen::VectorXd g, grad, jac;
  for (auto _ : state) {
    problem.evaluate(x, true, cost, g, &grad, &jac);
    benchmark::DoNotOptimize(jac.data());
  }
}

}  // namespace tumblegrasp::planner::bench
