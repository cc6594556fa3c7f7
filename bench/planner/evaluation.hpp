#pragma once
// Benchmark loops shared by the planner's problem benchmarks: one evaluation of cost and constraints,
// and one with exact derivatives (cost gradient + constraint Jacobian), of any problem with the
// ApproachProblem / RigidizationProblem evaluate() signature. Their ratio is the
// gradient-to-function cost ratio.
#include <benchmark/benchmark.h>

#include <Eigen/Core>
#include <cmath>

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

/// The planner issue's acceptance set (scripts/plan_keys.sh's names): the Target at rest, 1 and 2
/// deg/s about x, y, z of T and about (1,1,1) and (1,-2,0.5).
struct AcceptanceKey {
  const char* name;
  double deg_s;
  Eigen::Vector3d axis;
};
inline const AcceptanceKey kAcceptanceKeys[] = {
    {"rest", 0, {1, 0, 0}},      {"1deg_x", 1, {1, 0, 0}},       {"1deg_y", 1, {0, 1, 0}},
    {"1deg_z", 1, {0, 0, 1}},    {"1deg_s111", 1, {1, 1, 1}},    {"1deg_s1m21", 1, {1, -2, 0.5}},
    {"2deg_x", 2, {1, 0, 0}},    {"2deg_y", 2, {0, 1, 0}},       {"2deg_z", 2, {0, 0, 1}},
    {"2deg_s111", 2, {1, 1, 1}}, {"2deg_s1m21", 2, {1, -2, 0.5}}};
/// The Target's body rate (rad/s, in T) of deg_s deg/s about axis.
inline Eigen::Vector3d key_of(double deg_s, const Eigen::Vector3d& axis) {
  return axis.normalized() * (deg_s * M_PI / 180.0);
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
