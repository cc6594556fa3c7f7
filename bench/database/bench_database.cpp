// Time to load a 10^4-entry database into a synthesizer Table (open with quick_check and metadata
// checks, decode and check every row, build the lookup index), and bytes on disk per entry, for
// entries with 16 and 151 samples per approach phase (tracking a quarter of that).
// The database files are generated once per run in the system temp dir and removed at exit.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <filesystem>
#include <map>

#include "../../tests/database/entry_factory.hpp"

namespace tdb = tumblegrasp::database;
namespace tt = tumblegrasp::database::testing;

namespace {

struct Fixture {
  std::filesystem::path dir;
  std::map<int, std::string> files;
  Fixture() {
    std::string tmpl = (std::filesystem::temp_directory_path() / "tumblegrasp-bench-XXXXXX").string();
    if (!mkdtemp(tmpl.data())) throw std::runtime_error("mkdtemp failed");
    dir = tmpl;
  }
  ~Fixture() {
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
  // 25 x 20 x 20 = 10^4 grid nodes, all usable.
  const std::string& database(int samples) {
    auto it = files.find(samples);
    if (it != files.end()) return it->second;
    const std::string path = (dir / ("bench-" + std::to_string(samples) + ".tgdb")).string();
    tdb::Metadata meta = tt::test_metadata();
    meta.grid.counts = {25, 20, 20};
    std::mt19937_64 rng(1);
    {
      tdb::Writer w(path, meta);
      for (std::int64_t i = 0; i < meta.grid.size(); ++i) w.write(tt::make_entry(meta.grid, i, rng, samples));
    }
    return files[samples] = path;
  }
};

Fixture& fixture() {
  static Fixture f;
  return f;
}

void BM_LoadTable(benchmark::State& state) {
  const int samples = static_cast<int>(state.range(0));
  const std::string& path = fixture().database(samples);
  std::size_t n = 0;
  for (auto _ : state) {
    const auto table = tdb::load_table(path);
    n = table.size();
    benchmark::DoNotOptimize(n);
  }
  const auto bytes = std::filesystem::file_size(path);
  state.counters["entries"] = static_cast<double>(n);
  state.counters["bytes_per_entry"] = static_cast<double>(bytes) / static_cast<double>(n);
  state.counters["file_MB"] = static_cast<double>(bytes) / 1e6;
}
BENCHMARK(BM_LoadTable)->Arg(16)->Arg(151)->Unit(benchmark::kMillisecond)->MinTime(2.0);

// The part of the load that is SQLite's integrity scan, for comparison.
void BM_OpenWithQuickCheck(benchmark::State& state) {
  const std::string& path = fixture().database(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    const tdb::Reader r(path);
    benchmark::DoNotOptimize(r.metadata().grid.size());
  }
}
BENCHMARK(BM_OpenWithQuickCheck)->Arg(16)->Arg(151)->Unit(benchmark::kMillisecond)->MinTime(1.0);

}  // namespace

BENCHMARK_MAIN();
