// The generator's throughput on the small grid (models/small_grid.yaml: 5 in-range nodes, 4 starts):
// the first pass (no sweep) with 1 and 2 workers into a fresh database each, as nodes per hour and
// seconds per node, the scaling ratio between them, and the projected time of the bundled full grid
// (models/default_scenario.yaml: 257 in-range nodes, 16 starts) on one 32-core node from those
// figures: 257 nodes x (16 / 4 starts) x (seconds per node with 1 worker) / (32 x the measured
// per-worker efficiency of 2 workers). The sweep is reported separately (BM_Sweep: the sweeps of the
// 2-worker database). One iteration each: a run takes minutes.
//   build/release/bench/generator/bench_generate --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "tumblegrasp/generator/generate.hpp"
#include "tumblegrasp/planner/scenario.hpp"

namespace {

using namespace tumblegrasp;

const std::string kScenario = std::string(TUMBLEGRASP_SOURCE_DIR) + "/models/small_grid.yaml";

std::string fresh_db(const std::string& name) {
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("tumblegrasp-bench-" + std::to_string(::getpid()) + "-" + name + ".db"))
                               .string();
  for (const char* s : {"", "-wal", "-shm"}) std::filesystem::remove(path + s);
  return path;
}

double g_seconds_per_node_1 = 0.0, g_nodes_per_hour_1 = 0.0;
std::string g_swept_db;

void BM_Pass(benchmark::State& state) {
  const int jobs = static_cast<int>(state.range(0));
  const planner::Scenario sc = planner::load_scenario_file(kScenario);
  generator::GenerateOptions o;
  o.jobs = jobs;
  o.sweep = false;
  double wall = 0.0;
  std::size_t nodes = 0;
  for (auto _ : state) {
    o.db = fresh_db("pass" + std::to_string(jobs));
    const generator::GenerateReport r = generator::generate(sc, o);
    wall = r.wall_time_s;
    nodes = r.nodes.size();
    if (jobs == 2) g_swept_db = o.db;
    state.SetIterationTime(wall);
  }
  const double per_hour = 3600.0 * static_cast<double>(nodes) / wall;
  state.counters["nodes"] = static_cast<double>(nodes);
  state.counters["nodes_per_hour"] = per_hour;
  state.counters["s_per_node"] = wall / static_cast<double>(nodes);
  if (jobs == 1) {
    g_seconds_per_node_1 = wall / static_cast<double>(nodes);
    g_nodes_per_hour_1 = per_hour;
  } else if (g_nodes_per_hour_1 > 0.0) {
    const double ratio = per_hour / g_nodes_per_hour_1;
    const double efficiency = ratio / jobs;
    state.counters["scaling_ratio"] = ratio;
    // 257 nodes, 16 instead of 4 starts, 32 workers at the measured per-worker efficiency.
    state.counters["full_grid_h_32_cores"] = 257.0 * (16.0 / 4.0) * g_seconds_per_node_1 / (32.0 * efficiency) / 3600.0;
  }
}

void BM_Sweep(benchmark::State& state) {
  const planner::Scenario sc = planner::load_scenario_file(kScenario);
  generator::GenerateOptions o;
  o.jobs = 2;
  for (auto _ : state) {
    if (g_swept_db.empty()) {
      state.SkipWithError("BM_Pass/2 did not run");
      return;
    }
    o.db = g_swept_db;
    const generator::GenerateReport r = generator::generate(sc, o);
    state.SetIterationTime(r.wall_time_s);
    state.counters["sweeps"] = r.sweeps;
    state.counters["improved"] = static_cast<double>(r.sweep_improved);
  }
  for (const char* s : {"", "-wal", "-shm"}) std::filesystem::remove(g_swept_db + s);
}

BENCHMARK(BM_Pass)->Arg(1)->Arg(2)->Iterations(1)->UseManualTime()->Unit(benchmark::kSecond);
BENCHMARK(BM_Sweep)->Iterations(1)->UseManualTime()->Unit(benchmark::kSecond);

}  // namespace

BENCHMARK_MAIN();
