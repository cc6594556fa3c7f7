// The global search's quality on the planner issue's acceptance set (rest, 1 and 2 deg/s about x, y,
// z of T and about (1,1,1) and (1,-2,0.5)): one row per key, each running plan_global over the
// scenario's planner.global_search.starts once. Counters per key, and summed in the last row
// (BM_Total):
//  - starts run, approach NLPs converged, of those pruned (stopped after the approach: a duplicate
//    or no better than the best so far), failing the approach re-check, tracking failures (of the
//    approaches that passed), rigidization NLPs converged and failing their re-check, usable starts,
//    the stored cost and the node's wall time; stalled: approaches the stall rule stopped
//    (planner.global_search.stall_iterations), counted among the approaches that did not converge;
//    solver_iterations: the solver iterations of all starts; repaired: starts whose tracking met a
//    rate limit and whose approach was solved again with the tracking rows (counted by the
//    repair's outcome: usable, pruned, or a tracking failure if the repair failed);
//  - recheck_pass: converged NLP solves (approach, not pruned, and rigidization) that pass their 10x re-check,
//    over all converged solves; tracking_fail_rate: tracking failures over the converged approaches
//    that went on to tracking (not pruned, re-check passed).
// The scenario is the bundled default unless TG_BENCH_SCENARIO names a scenario file (e.g. the copy
// without the collision section that `scripts/plan_keys.sh OUT --no-collision` writes).
//   build/release/bench/planner/bench_search --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <string>

#include "evaluation.hpp"
#include "tumblegrasp/planner/plan.hpp"

namespace {

using namespace tumblegrasp::planner;
namespace sy = tumblegrasp::synthesizer;

struct Fixture {
  Scenario sc;
  ScenarioModels models;
  Fixture() : sc(load()), models(load_models(sc)) {}
  static Scenario load() {
    const char* path = std::getenv("TG_BENCH_SCENARIO");
    return path && *path ? load_scenario_file(path) : default_scenario();
  }
};
Fixture& fixture() {
  static Fixture f;
  return f;
}

using Key = bench::AcceptanceKey;
const auto& kKeys = bench::kAcceptanceKeys;

// What the starts of one search ended with, by the phase of their failure records.
struct Tally {
  double starts = 0, approach_converged = 0, approach_recheck_fail = 0, tracking_fail = 0;
  double rigid_converged = 0, rigid_recheck_fail = 0, usable = 0, pruned = 0, seconds = 0;
  double stalled = 0, iterations = 0, repaired = 0;

  void add(const PlanResult& r) {
    using FP = sy::FailurePhase;
    for (const StartRecord& s : r.starts) {
      ++starts;
      iterations += s.iterations;
      if (s.stalled) ++stalled;
      if (s.tracking_repaired) ++repaired;
      const bool usable_start = sy::is_usable(s.status);
      const FP p = usable_start ? FP::None : s.failure_record.phase;
      if (p == FP::Approach) continue;
      ++approach_converged;
      if (!s.pruned.empty()) {  // stopped after its approach: it could not win
        ++pruned;
        continue;
      }
      if (p == FP::ApproachRecheck) {
        ++approach_recheck_fail;
        continue;
      }
      if (p == FP::Tracking) {
        ++tracking_fail;
        continue;
      }
      if (p == FP::Rigidization) continue;
      ++rigid_converged;
      if (p == FP::RigidizationRecheck) ++rigid_recheck_fail;
      if (usable_start) ++usable;
    }
  }
  void add(const Tally& o) {
    starts += o.starts;
    approach_converged += o.approach_converged;
    approach_recheck_fail += o.approach_recheck_fail;
    tracking_fail += o.tracking_fail;
    rigid_converged += o.rigid_converged;
    rigid_recheck_fail += o.rigid_recheck_fail;
    usable += o.usable;
    pruned += o.pruned;
    seconds += o.seconds;
    stalled += o.stalled;
    iterations += o.iterations;
    repaired += o.repaired;
  }
  void report(benchmark::State& state) const {
    state.counters["starts"] = starts;
    state.counters["appr_conv"] = approach_converged;
    state.counters["appr_recheck_fail"] = approach_recheck_fail;
    state.counters["track_fail"] = tracking_fail;
    state.counters["rigid_conv"] = rigid_converged;
    state.counters["rigid_recheck_fail"] = rigid_recheck_fail;
    state.counters["usable"] = usable;
    state.counters["pruned"] = pruned;
    state.counters["stalled"] = stalled;
    state.counters["repaired"] = repaired;
    state.counters["solver_iterations"] = iterations;
    const double converged = approach_converged - pruned + rigid_converged;  // pruned: not re-checked
    state.counters["recheck_pass"] =
        converged > 0 ? (converged - approach_recheck_fail - rigid_recheck_fail) / converged : NAN;
    const double passed = approach_converged - pruned - approach_recheck_fail;
    state.counters["tracking_fail_rate"] = passed > 0 ? tracking_fail / passed : NAN;
    state.counters["node_s"] = seconds;
  }
};

Tally g_total;

void BM_GlobalSearch(benchmark::State& state) {
  Fixture& f = fixture();
  const Key& k = kKeys[state.range(0)];
  const Eigen::Vector3d key = bench::key_of(k.deg_s, k.axis);
  Tally t;
  double cost = NAN;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    const PlanResult r = plan_global(f.sc, f.models, key, 0, search_starts(f.sc, f.models, key));
    t.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    t.add(r);
    cost = sy::is_usable(r.entry.status) ? r.entry.cost : NAN;
  }
  g_total.add(t);
  t.report(state);
  state.counters["cost"] = cost;
  state.SetLabel(k.name);
}
BENCHMARK(BM_GlobalSearch)->DenseRange(0, 10)->Iterations(1)->Unit(benchmark::kSecond);

void BM_Total(benchmark::State& state) {
  // A copy: given g_total.starts itself, Debian's Google Benchmark 1.7 DoNotOptimize left a
  // pointer-like bit pattern in it (BM_Total reported 6.95e-310 starts).
  for (auto _ : state) {
    double starts = g_total.starts;
    benchmark::DoNotOptimize(starts);
  }
  g_total.report(state);
  state.SetLabel("all keys");
}
BENCHMARK(BM_Total)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
