// The cost quadrature (planner.<phase>.cost_points_per_span, Gauss-Legendre per knot span) against
// the integral it approximates, at the solutions the solver finds with it: the optimizer moves the
// power to where the rule does not look, so the error is measured at each rule's own optimum. One
// row per phase, key and rule (4, 6, 8, 12 points): the approach is solved from the key's initial
// guess, the rigidization from the grasp state of the key's plan (plan_entry, default rule). Counters:
// rel_error = |cost - reference| / reference, the reference being the same integrand by 64 points
// per span at the returned point (exact to rounding: the integrand is analytic on each span);
// iterations; the solve's wall time.
//   build/release/bench/planner/bench_quadrature --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

#include <cmath>

#include "evaluation.hpp"
#include "tumblegrasp/planner/plan.hpp"
#include "tumblegrasp/planner/solve.hpp"

namespace {

using namespace tumblegrasp::planner;

bench::DefaultFixture& fixture() {
  return bench::default_fixture();
}

const double kDeg = M_PI / 180.0;
const Eigen::Vector3d kKeys[] = {Eigen::Vector3d::Zero(), Eigen::Vector3d(2 * kDeg, 0, 0),
                                 Eigen::Vector3d(1, -2, 0.5).normalized() * (2 * kDeg)};
const char* kKeyNames[] = {"rest", "2deg_x", "2deg_s1m21"};

Scenario with_rule(int points) {
  Scenario sc = fixture().sc;
  sc.planner.approach.cost_points_per_span = points;
  sc.planner.rigidization.cost_points_per_span = points;
  return sc;
}

// Solves `p` (the rule under test) from its initial guess and reports the returned point's cost
// against the same point evaluated by `reference` (64 points per span).
template <typename Problem>
void solve_and_report(benchmark::State& state, Problem& p, Problem& reference, const PlannerSettings& settings) {
  SolveResult r;
  for (auto _ : state) r = solve(p, p.initial_guess(), settings);
  double c;
  Eigen::VectorXd g;
  reference.evaluate(r.x, false, c, g, nullptr, nullptr);
  state.counters["cost"] = r.stats.cost;
  state.counters["rel_error"] = std::abs(r.stats.cost - c) / c;
  state.counters["iterations"] = r.stats.iterations;
  state.counters["solve_s"] = r.stats.wall_time_s;
  state.counters["succeeded"] = r.stats.succeeded() ? 1 : 0;
  state.SetLabel(kKeyNames[state.range(0)]);
}

void BM_Approach(benchmark::State& state) {
  auto& f = fixture();
  const Eigen::Vector3d& key = kKeys[state.range(0)];
  const Scenario sc = with_rule(static_cast<int>(state.range(1)));
  ApproachProblem p(sc, f.models, key), ref(with_rule(64), f.models, key);
  solve_and_report(state, p, ref, sc.planner);
}
BENCHMARK(BM_Approach)->ArgsProduct({{0, 1, 2}, {4, 6, 8, 12}})->Iterations(1)->Unit(benchmark::kSecond);

void BM_Rigidization(benchmark::State& state) {
  auto& f = fixture();
  const Eigen::Vector3d& key = kKeys[state.range(0)];
  const PlanResult plan = plan_entry(f.sc, f.models, key, 0);
  if (plan.tracking.status != TrackingStatus::Ok) {
    state.SkipWithError("the key's plan did not reach the grasp");
    return;
  }
  const RigidizationStart start = rigidization_start(plan.tracking.final_state);
  const Scenario sc = with_rule(static_cast<int>(state.range(1)));
  RigidizationProblem p(sc, f.models, start), ref(with_rule(64), f.models, start);
  solve_and_report(state, p, ref, sc.planner.for_rigidization());
}
BENCHMARK(BM_Rigidization)->ArgsProduct({{0, 1, 2}, {4, 6, 8, 12}})->Iterations(1)->Unit(benchmark::kSecond);

}  // namespace

BENCHMARK_MAIN();
