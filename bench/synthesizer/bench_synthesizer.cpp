// Real-time costs of the synthesizer: select (regular grid and kd-tree, 1e3..1e5 entries), start
// (Eq. 16 + exact limit check) and evaluate, 7 joints, N_B = 6. Besides Google Benchmark's mean, each
// benchmark times 1e5 individual calls on random inputs (see latency()); clock_ns is the cost of one
// timestamp pair, which is included in every per-call figure. Select queries are drawn from a box
// 1.2 times the covered one, so they include outside-coverage queries.
#include "test_support.hpp"

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <map>
#include <memory>
#include <random>
#include <vector>

using namespace tumblegrasp::synthesizer;
using namespace tumblegrasp::synthesizer::testing;

namespace {

constexpr int latency_samples = 100000;
constexpr double w_max = 0.035;  // 2 deg/s, the paper's largest tumble rate

using clk = std::chrono::steady_clock;

double clock_overhead_ns() {
  std::vector<double> d(10000);
  for (auto& x : d) {
    const auto a = clk::now();
    const auto b = clk::now();
    x = std::chrono::duration<double, std::nano>(b - a).count();
  }
  std::nth_element(d.begin(), d.begin() + 5000, d.end());
  return d[5000];
}

// Times f(i) for each of latency_samples inputs, one call at a time, three times per input. The first
// timing of every input gives the percentiles p50/p99/p999 and max_ns (these include whatever the OS
// and hypervisor did meanwhile: timer interrupts, preemption). max_min3_ns is the maximum over inputs
// of the fastest of the three timings: the input-dependent worst case of the code itself, with the
// interrupt noise (which rarely hits the same input three times) removed.
template <class F>
void latency(benchmark::State& state, F&& f) {
  std::vector<double> first(latency_samples);
  double worst_min3 = 0.0;
  for (int i = 0; i < latency_samples; ++i) {
    double best = INFINITY;
    for (int r = 0; r < 3; ++r) {
      const auto a = clk::now();
      f(i);
      const auto b = clk::now();
      const double ns = std::chrono::duration<double, std::nano>(b - a).count();
      if (r == 0) first[static_cast<std::size_t>(i)] = ns;
      best = std::min(best, ns);
    }
    worst_min3 = std::max(worst_min3, best);
  }
  std::sort(first.begin(), first.end());
  state.counters["p50_ns"] = first[first.size() / 2];
  state.counters["p99_ns"] = first[first.size() * 99 / 100];
  state.counters["p999_ns"] = first[first.size() * 999 / 1000];
  state.counters["max_ns"] = first.back();
  state.counters["max_min3_ns"] = worst_min3;
  state.counters["clock_ns"] = clock_overhead_ns();
}

std::vector<Eigen::VectorXd> grid_for(int n) {
  if (n == 1000) return grid_keys(10, 10, 10, -w_max, w_max);
  if (n == 10000) return grid_keys(20, 20, 25, -w_max, w_max);
  return grid_keys(40, 50, 50, -w_max, w_max);
}

const Table& table(int n, bool grid) {
  static std::map<std::pair<int, bool>, std::unique_ptr<Table>> cache;
  auto& t = cache[{n, grid}];
  if (!t) {
    std::vector<Eigen::VectorXd> keys;
    if (grid) {
      keys = grid_for(n);
    } else {
      std::mt19937_64 rng(static_cast<std::uint64_t>(n));
      std::uniform_real_distribution<double> U(-w_max, w_max);
      for (int i = 0; i < n; ++i) keys.push_back(Eigen::Vector3d(U(rng), U(rng), U(rng)));
    }
    std::vector<Entry> entries;
    entries.reserve(keys.size());
    for (const auto& k : keys) entries.push_back(make_entry(k, 7, 6, 0.0, 2));
    t = std::make_unique<Table>(KeySpec{}, std::move(entries));
    if (t->is_regular_grid() != grid) std::abort();
  }
  return *t;
}

std::vector<Eigen::Vector3d> random_keys(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(-1.2 * w_max, 1.2 * w_max);
  std::vector<Eigen::Vector3d> q(latency_samples);
  for (auto& k : q) k = Eigen::Vector3d(U(rng), U(rng), U(rng));
  return q;
}

void BM_Select(benchmark::State& state, bool grid) {
  const Table& t = table(static_cast<int>(state.range(0)), grid);
  Selection s = t.make_selection();
  const auto keys = random_keys(1);
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(t.select(keys[i].data(), s));
    benchmark::DoNotOptimize(s.entry);
    i = (i + 1) % keys.size();
  }
  latency(state, [&](int k) {
    benchmark::DoNotOptimize(t.select(keys[static_cast<std::size_t>(k)].data(), s));
    benchmark::DoNotOptimize(s.entry);
  });
}
void BM_SelectGrid(benchmark::State& state) {
  BM_Select(state, true);
}
void BM_SelectKdTree(benchmark::State& state) {
  BM_Select(state, false);
}

struct StartFixture {
  RigidizationSynthesizer synth;
  RigidizationPlan plan;
  std::vector<Eigen::VectorXd> q0m, qd0m;
  StartFixture()
      : synth([] {
          RigidizationConfig c;
          c.num_joints = 7;
          c.max_parameters = 16;
          c.limits = wide_limits(7);
          return c;
        }()) {
    plan = make_entry(Eigen::Vector3d(0.01, 0.0, -0.01)).rigidization;
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> U(-0.1, 0.1);
    for (int i = 0; i < 1000; ++i) {
      q0m.push_back(plan.q_start + Eigen::VectorXd::NullaryExpr(7, [&] { return U(rng); }));
      qd0m.push_back(plan.qd_start + Eigen::VectorXd::NullaryExpr(7, [&] { return 0.5 * U(rng); }));
    }
  }
};

void BM_Start(benchmark::State& state) {
  StartFixture f;
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(f.synth.start(f.plan, f.q0m[i].data(), f.qd0m[i].data(), 18.5));
    i = (i + 1) % f.q0m.size();
  }
  latency(state, [&](int k) {
    const auto j = static_cast<std::size_t>(k) % f.q0m.size();
    benchmark::DoNotOptimize(f.synth.start(f.plan, f.q0m[j].data(), f.qd0m[j].data(), 18.5));
  });
}

void BM_Evaluate(benchmark::State& state) {
  StartFixture f;
  f.synth.start(f.plan, f.q0m[0].data(), f.qd0m[0].data(), 18.5);
  JointState out = f.synth.make_output();
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> U(18.5, 23.5);
  std::vector<double> ts(latency_samples);
  for (auto& t : ts) t = U(rng);
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(f.synth.evaluate(ts[i], out));
    benchmark::ClobberMemory();
    i = (i + 1) % ts.size();
  }
  latency(state, [&](int k) {
    benchmark::DoNotOptimize(f.synth.evaluate(ts[static_cast<std::size_t>(k)], out));
    benchmark::ClobberMemory();
  });
}

void BM_Reference(benchmark::State& state) {
  // Approach/tracking reference of a 1 kHz-sampled entry (18501 samples): binary search + SO(3) Hermite.
  Entry e = make_entry(Eigen::Vector3d::Zero(), 7, 6, 0.0, 2);
  e.approach = analytic_reference(0.0, 15.0, 15001, 7);
  e.tracking = analytic_reference(15.0, 18.5, 3501, 7);
  ReferenceSample s = make_reference_sample(7);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> U(0.0, 18.5);
  std::vector<double> ts(latency_samples);
  for (auto& t : ts) t = U(rng);
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(e.reference(ts[i], s));
    benchmark::ClobberMemory();
    i = (i + 1) % ts.size();
  }
  latency(state, [&](int k) {
    benchmark::DoNotOptimize(e.reference(ts[static_cast<std::size_t>(k)], s));
    benchmark::ClobberMemory();
  });
}

}  // namespace

BENCHMARK(BM_SelectGrid)->Arg(1000)->Arg(10000)->Arg(100000);
BENCHMARK(BM_SelectKdTree)->Arg(1000)->Arg(10000)->Arg(100000);
BENCHMARK(BM_Start);
BENCHMARK(BM_Evaluate);
BENCHMARK(BM_Reference);
BENCHMARK_MAIN();
