// The planner issue's acceptance set (rest, 1 and 2 deg/s about x, y, z of T and about (1,1,1) and
// (1,-2,0.5)), one benchmark row per key, each plan run once:
//  - cold: plan_entry from the deterministic starts (its wall time is the row's time);
//  - warm: the same key started from the solution of a neighbouring key 0.25 deg/s closer to rest
//    along the same axis (rest: 0.25 deg/s about x), planned cold first (not timed): once from the
//    neighbour's stored entry (primal only, the parameters fitted to its samples: what
//    `plan-one --warm-start` does) and once with the neighbour's multipliers as well (Ipopt's
//    warm-start point: what a process that just solved the neighbour can do).
// Counters: iterations and seconds of each approach solve, the entry's wall time, and the warm
// entries' cost relative to the cold one (a warm start can end in another local minimum).
#include <benchmark/benchmark.h>

#include <cmath>

#include "evaluation.hpp"
#include "tumblegrasp/planner/plan.hpp"

namespace {

using namespace tumblegrasp::planner;
namespace sy = tumblegrasp::synthesizer;

bench::DefaultFixture& fixture() {
  return bench::default_fixture();
}

using bench::key_of;
using Key = bench::AcceptanceKey;
const auto& kKeys = bench::kAcceptanceKeys;

void BM_AcceptanceKey(benchmark::State& state) {
  auto& f = fixture();
  const Key& k = kKeys[state.range(0)];
  const Eigen::Vector3d key = key_of(k.deg_s, k.axis);
  const Eigen::Vector3d neighbour = key_of(k.deg_s == 0 ? 0.25 : k.deg_s - 0.25, k.axis);
  for (auto _ : state) {
    const PlanResult cold = plan_entry(f.sc, f.models, key, 0);
    state.PauseTiming();
    const PlanResult n = plan_entry(f.sc, f.models, neighbour, 0);
    PlanResult warm, dual;
    if (sy::is_usable(n.entry.status)) {
      PlanOptions o;
      const WarmStart w = warm_start_from_entry(f.sc, f.models, n.entry);
      o.warm_start = &w;
      warm = plan_entry(f.sc, f.models, key, 0, o);
      const WarmStart wd = warm_start_from_result(n);
      o.warm_start = &wd;
      dual = plan_entry(f.sc, f.models, key, 0, o);
    }
    state.ResumeTiming();
    state.counters["cold_usable"] = sy::is_usable(cold.entry.status) ? 1 : 0;
    state.counters["cold_it"] = cold.approach.stats.iterations;
    state.counters["cold_s"] = cold.approach.stats.wall_time_s;
    state.counters["cold_entry_s"] = cold.entry.wall_time_s;
    state.counters["rigid_it"] = cold.rigidization.stats.iterations;
    state.counters["rigid_s"] = cold.rigidization.stats.wall_time_s;
    state.counters["warm_it"] = warm.approach.stats.iterations;
    state.counters["warm_s"] = warm.approach.stats.wall_time_s;
    state.counters["warm_entry_s"] = warm.entry.wall_time_s;
    state.counters["warm_cost"] = warm.entry.cost / cold.entry.cost;
    state.counters["dual_it"] = dual.approach.stats.iterations;
    state.counters["dual_s"] = dual.approach.stats.wall_time_s;
    state.counters["dual_cost"] = dual.entry.cost / cold.entry.cost;
    state.SetLabel(std::string(k.name) + " " + sy::to_string(cold.entry.status) + " warm " +
                   sy::to_string(warm.entry.status) + " dual " + sy::to_string(dual.entry.status));
  }
}
BENCHMARK(BM_AcceptanceKey)->DenseRange(0, 10)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
