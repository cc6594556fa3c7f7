// One whole entry per tumble state on the default scenario: wall time and iterations of each phase
// (approach NLP, tracking, rigidization NLP) at 0, 1 and 2 deg/s about the Target's z axis, plus
// the cost of one rigidization evaluation with and without derivatives. Each plan runs once per
// repetition (a plan is seconds, not microseconds); the counters are the per-phase figures.
#include <benchmark/benchmark.h>

#include <cmath>

#include "evaluation.hpp"
#include "tumblegrasp/planner/plan.hpp"
#include "tumblegrasp/planner/rigidization.hpp"
#include "tumblegrasp/planner/solve.hpp"

namespace {

using namespace tumblegrasp::planner;

bench::DefaultFixture& fixture() {
  return bench::default_fixture();
}

void BM_PlanEntry(benchmark::State& state) {
  auto& f = fixture();
  const Eigen::Vector3d key(0.0, 0.0, static_cast<double>(state.range(0)) * M_PI / 180.0);
  PlanResult r;
  for (auto _ : state) r = plan_entry(f.sc, f.models, key, 0);
  state.counters["usable"] = tumblegrasp::synthesizer::is_usable(r.entry.status) ? 1 : 0;
  state.counters["approach_s"] = r.approach.stats.wall_time_s;
  state.counters["approach_iter"] = r.approach.stats.iterations;
  state.counters["tracking_steps"] = r.tracking.iterations;
  state.counters["rigid_s"] = r.rigidization.stats.wall_time_s;
  state.counters["rigid_iter"] = r.rigidization.stats.iterations;
  state.SetLabel(std::string(tumblegrasp::synthesizer::to_string(r.entry.status)) +
                 (r.failure.empty() ? "" : ": " + r.failure));
}
BENCHMARK(BM_PlanEntry)->Arg(0)->Arg(1)->Arg(2)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

// A realistic grasp state: the end of the approach + tracking at 1 deg/s about z.
struct RigidFixture {
  std::unique_ptr<RigidizationProblem> problem;
  Eigen::VectorXd x;
  RigidFixture() {
    auto& f = fixture();
    const Eigen::Vector3d key(0.0, 0.0, M_PI / 180.0);
    const PlanResult r = plan_entry(f.sc, f.models, key, 0);
    problem = std::make_unique<RigidizationProblem>(f.sc, f.models, rigidization_start(r.tracking.final_state));
    x = problem->initial_guess();
  }
};

RigidFixture& rigid() {
  static RigidFixture f;
  return f;
}

void BM_RigidizationFunction(benchmark::State& state) {
  auto& f = rigid();
  bench::evaluate_function(state, *f.problem, f.x);
}
BENCHMARK(BM_RigidizationFunction)->Unit(benchmark::kMicrosecond);

void BM_RigidizationFunctionAndDerivatives(benchmark::State& state) {
  auto& f = rigid();
  bench::evaluate_derivatives(state, *f.problem, f.x);
}
BENCHMARK(BM_RigidizationFunctionAndDerivatives)->Unit(benchmark::kMicrosecond);

// The Hessian of the Lagrangian per Ipopt iteration: differenced (num_variables() derivative
// evaluations) against structured (one integration with sensitivities plus the local second
// derivatives at the quadrature nodes and the via points), with multipliers on every row.
void BM_RigidizationHessian(benchmark::State& state) {
  auto& f = rigid();
  const Eigen::VectorXd lambda = Eigen::VectorXd::Constant(f.problem->num_constraints(), 1e-3);
  Eigen::MatrixXd H;
  for (auto _ : state) {
    if (state.range(0) == 0)
      H = difference_hessian(*f.problem, f.x, 1.0, lambda);
    else
      f.problem->structured_hessian(f.x, 1.0, lambda, H);
    benchmark::DoNotOptimize(H.data());
  }
  state.SetLabel(state.range(0) == 0 ? "difference" : "structured");
}
BENCHMARK(BM_RigidizationHessian)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
