// Online refinement (online/refiner.hpp) from a one-node rest database: the looked-up entry is the
// rest key's (plan_entry, as `plan-one --first-usable` stores it), the estimates are 24 seeded
// tumble states drawn uniformly within 1 deg/s per axis of rest (the flight-database issue's
// setup). One row per way of refining, each key planned once:
//  - warm: refine() with the scenario's approach Hessian (the bundled one: structured, at every
//    iteration; the entry's warm start: parameters fitted to its samples, no multipliers; the
//    scenario's first deterministic start behind it);
//  - warm_difference, warm_difference_refresh4: the same with the differenced approach Hessian
//    at every iteration, and every 4 iterations with SR1 updates in between (refine()'s
//    hessian_refresh default, which only the differenced Hessian uses);
//  - warm_monotone: warm with Ipopt's monotone barrier update from mu 1e-5, slacks pushed 1e-6 off
//    their bounds and their multipliers mu / slack (the adaptive update and the default pushes are
//    for a start far from the solution); as planner.solver.ipopt_options these apply to the
//    rigidization and to the cold start behind the warm one too;
//  - warm_dual: plan_entry from the rest plan's own solution and multipliers (what storing the
//    multipliers in the database would give);
//  - cold: plan_entry from the deterministic first start alone.
// Counters: the fraction usable, median and 95th percentile of the wall and of the refining
// thread's CPU time (one core), the approach and rigidization iterations' and solve times' medians. A row's time is
// the whole row's; the deadline is 60 s so no plan is cut short.
#include <benchmark/benchmark.h>

#include <time.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <vector>

#include "tumblegrasp/online/refiner.hpp"
#include "tumblegrasp/planner/plan.hpp"

namespace {

using namespace tumblegrasp;
namespace sy = tumblegrasp::synthesizer;

constexpr int kKeys = 24;
constexpr double kDeg = M_PI / 180.0;

struct World {
  planner::Scenario sc = planner::default_scenario();
  planner::ScenarioModels models = planner::load_models(sc);
  planner::PlanResult rest = planner::plan_entry(sc, models, Eigen::Vector3d::Zero(), 0);
  std::vector<Eigen::Vector3d> keys;
  World() {
    std::mt19937_64 rng(20261222);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (int i = 0; i < kKeys; ++i) keys.emplace_back(u(rng) * kDeg, u(rng) * kDeg, u(rng) * kDeg);
  }
};

World& world() {
  static World w;
  return w;
}

double cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[static_cast<size_t>(std::ceil(q * static_cast<double>(v.size()))) - 1];
}

enum Way { kWarm = 0, kWarmDifference, kWarmDifferenceRefresh4, kWarmMonotone, kWarmDual, kCold, kWays };
const char* const kLabels[kWays] = {"warm",          "warm_difference", "warm_difference_refresh4",
                                    "warm_monotone", "warm_dual",       "cold"};

void BM_Refine(benchmark::State& state) {
  World& w = world();
  const Way way = static_cast<Way>(state.range(0));
  state.SetLabel(kLabels[way]);
  online::RefineSettings settings;
  settings.deadline_s = 60.0;
  const bool refine = way <= kWarmMonotone;
  planner::Scenario sc = w.sc;
  if (way == kWarmDifference || way == kWarmDifferenceRefresh4) {
    sc.planner.hessian = planner::HessianMode::Difference;
    settings.hessian_refresh = way == kWarmDifference ? 1 : 4;
  }
  if (way == kWarmMonotone) {
    auto& o = sc.planner.ipopt_options;
    o["mu_strategy"] = "monotone";
    o["mu_init"] = "1e-5";
    o["slack_bound_push"] = "1e-6";
    o["slack_bound_frac"] = "1e-6";
    o["bound_mult_init_method"] = "mu-based";
  }
  planner::Scenario one = w.sc;
  one.planner.starts = 1;
  const planner::WarmStart dual = planner::warm_start_from_result(w.rest);
  for (auto _ : state) {
    std::vector<double> wall, cpu, it_a, it_r, s_a, s_r;
    int usable = 0;
    for (const Eigen::Vector3d& key : w.keys) {
      const auto t0 = std::chrono::steady_clock::now();
      const double c0 = cpu_s();
      bool ok = false;
      if (refine) {
        sy::Entry out;
        const online::RefineReport r = online::refine(sc, w.models, settings, w.rest.entry, key, out);
        ok = r.outcome == online::RefineOutcome::Refined;
        it_a.push_back(r.approach_iterations);
        it_r.push_back(r.rigidization_iterations);
        s_a.push_back(out.approach_stats.wall_time_s);
        s_r.push_back(out.rigidization_stats.wall_time_s);
      } else {
        planner::PlanOptions o;
        if (way == kWarmDual) o.warm_start = &dual;
        const planner::PlanResult r = planner::plan_entry(one, w.models, key, 0, o);
        ok = sy::is_usable(r.entry.status);
        it_a.push_back(r.entry.approach_stats.iterations);
        it_r.push_back(r.entry.rigidization_stats.iterations);
        s_a.push_back(r.entry.approach_stats.wall_time_s);
        s_r.push_back(r.entry.rigidization_stats.wall_time_s);
      }
      cpu.push_back(cpu_s() - c0);
      wall.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      usable += ok ? 1 : 0;
    }
    state.counters["usable"] = static_cast<double>(usable) / kKeys;
    state.counters["wall_median_s"] = quantile(wall, 0.5);
    state.counters["wall_p95_s"] = quantile(wall, 0.95);
    state.counters["cpu_median_s"] = quantile(cpu, 0.5);
    state.counters["cpu_p95_s"] = quantile(cpu, 0.95);
    state.counters["approach_it"] = quantile(it_a, 0.5);
    state.counters["rigid_it"] = quantile(it_r, 0.5);
    state.counters["approach_s"] = quantile(s_a, 0.5);
    state.counters["rigid_s"] = quantile(s_r, 0.5);
  }
}
BENCHMARK(BM_Refine)->DenseRange(kWarm, kWays - 1)->Iterations(1)->Unit(benchmark::kSecond);

}  // namespace

BENCHMARK_MAIN();
