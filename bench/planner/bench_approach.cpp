// Cost of one evaluation of the approach NLP (cost + constraints) and of one evaluation with exact
// derivatives (cost gradient + constraint Jacobian), default scenario, at the initial guess.
// The ratio of the two is the gradient-to-function cost ratio (finite differences would cost
// 1 + n_var = 43 function evaluations).
#include <benchmark/benchmark.h>

#include "evaluation.hpp"
#include "tumblegrasp/planner/approach.hpp"

namespace {

using namespace tumblegrasp::planner;

struct Fixture {
  Scenario sc = default_scenario();
  ScenarioModels models = load_models(sc);
  ApproachProblem problem{sc, models, Eigen::Vector3d(0.02, -0.01, 0.015)};
  Eigen::VectorXd x = problem.initial_guess();
};

Fixture& fixture() {
  static Fixture f;
  return f;
}

void BM_ApproachFunction(benchmark::State& state) {
  auto& f = fixture();
  bench::evaluate_function(state, f.problem, f.x);
}
BENCHMARK(BM_ApproachFunction)->Unit(benchmark::kMicrosecond);

void BM_ApproachFunctionAndDerivatives(benchmark::State& state) {
  auto& f = fixture();
  bench::evaluate_derivatives(state, f.problem, f.x);
}
BENCHMARK(BM_ApproachFunctionAndDerivatives)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
