// scripts/plot_entry.py end to end: a database for the default scenario with one usable and one
// failed entry, plotted through the real binary; the PNG is checked by its signature, header and
// size, and every user error exits 2 with a message naming the file or the field.
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>

#include "../database/test_support.hpp"
#include "tumblegrasp/planner/scenario.hpp"

namespace tumblegrasp::database::testing {
namespace {

struct ScriptRun {
  int code = -1;
  std::string err;
};

class PlotEntry : public ::testing::Test {
 protected:
  static constexpr std::int64_t kUsable = 26, kFailed = 4, kAbsent = 0;

  void SetUp() override {
    const planner::Scenario scenario = planner::default_scenario();
    const planner::ScenarioModels models = planner::load_models(scenario);
    meta_ = test_metadata(planner::scenario_signature(scenario));
    meta_.scenario.text = scenario.text;
    meta_.scenario.files = scenario.files;
    meta_.scenario.source = scenario.source;
    db_ = dir_.file("db.tgdb");
    std::mt19937_64 rng(5);
    Writer w(db_, meta_);
    sy::Entry e = make_entry(meta_.grid, kUsable, rng, 31);
    e.target = {models.target.mass, models.target.principal_inertia};
    w.write(e);
    sy::Entry f = make_failed_entry(meta_.grid, kFailed, sy::EntryStatus::Infeasible, rng());
    f.target = e.target;
    w.write(f);
  }

  ScriptRun plot(const std::string& args) const {
    const std::string err = dir_.file("stderr.txt");
    const std::string cmd = std::string("/usr/bin/python3 ") + TUMBLEGRASP_SOURCE_DIR + "/scripts/plot_entry.py " +
                            "--tumblegrasp " + TUMBLEGRASP_CLI_PATH + " " + args + " >/dev/null 2>" + err;
    const int status = std::system(cmd.c_str());
    ScriptRun r;
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    std::ifstream e(err);
    r.err.assign(std::istreambuf_iterator<char>(e), {});
    return r;
  }

  static std::string key_text(const Eigen::VectorXd& k) {
    std::string s;
    char buf[40];
    for (Eigen::Index i = 0; i < k.size(); ++i) {
      std::snprintf(buf, sizeof buf, "%s%.17g", i ? "," : "", k(i));
      s += buf;
    }
    return s;
  }

  // A PNG: the 8-byte signature, an IHDR chunk first with the figure's size, and plausible bytes.
  static void expect_png(const std::string& path) {
    ASSERT_TRUE(std::filesystem::exists(path)) << path;
    const std::vector<char> b = read_bytes(path);
    ASSERT_GT(b.size(), 24u);
    const unsigned char sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    EXPECT_EQ(std::memcmp(b.data(), sig, 8), 0) << path << " is not a PNG";
    EXPECT_EQ(std::string(b.data() + 12, 4), "IHDR");
    auto be32 = [&](std::size_t o) {
      std::uint32_t v = 0;
      for (std::size_t i = 0; i < 4; ++i) v = (v << 8) | static_cast<unsigned char>(b[o + i]);
      return v;
    };
    EXPECT_GE(be32(16), 800u);  // width, px
    EXPECT_GE(be32(20), 600u);  // height, px
    EXPECT_LE(be32(16), 4000u);
    EXPECT_GT(b.size(), 40'000u) << "six panels of curves and text";
    EXPECT_LT(b.size(), 5'000'000u);
  }

  TempDir dir_;
  Metadata meta_;
  std::string db_;
};

TEST_F(PlotEntry, WritesAPngByIndexAndByKey) {
  const std::string by_index = dir_.file("by_index.png");
  const ScriptRun r = plot("--db " + db_ + " --index " + std::to_string(kUsable) + " --out " + by_index);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err.find("Warning"), std::string::npos) << r.err;  // no matplotlib/numpy warnings
  expect_png(by_index);
  if (const char* keep = std::getenv("TUMBLEGRASP_PLOT_KEEP"))  // a directory: keep the PNG to look at
    std::filesystem::copy_file(by_index, std::string(keep) + "/plot_entry_test.png",
                               std::filesystem::copy_options::overwrite_existing);

  const std::string by_key = dir_.file("sub/by_key.png");  // the output directory is created
  const ScriptRun k =
      plot("--db " + db_ + " --key " + key_text(meta_.grid.key(kUsable)) + " --rate 10 --out " + by_key);
  ASSERT_EQ(k.code, 0) << k.err;
  expect_png(by_key);
  EXPECT_NE(k.err.find("entry 26"), std::string::npos) << k.err;

  const std::string first = dir_.file("first.png");  // neither: the first usable entry
  ASSERT_EQ(plot("--db " + db_ + " --out " + first).code, 0);
  expect_png(first);
}

TEST_F(PlotEntry, ErrorsExit2WithAMessageAndNoPng) {
  struct Case {
    std::string name, args, needle;
  };
  const std::string out = dir_.file("never.png");
  const std::vector<Case> cases = {
      {"bad index", "--db " + db_ + " --index 1000", "no entry with grid_index 1000"},
      {"negative index", "--db " + db_ + " --index -1", "grid indices are >= 0"},
      {"absent entry", "--db " + db_ + " --index " + std::to_string(kAbsent), "no entry with grid_index 0"},
      {"unusable entry", "--db " + db_ + " --index " + std::to_string(kFailed), "has status Infeasible: not usable"},
      {"missing database", "--db " + dir_.file("missing.tgdb") + " --index 26", "missing.tgdb: no such database file"},
      {"key not a node", "--db " + db_ + " --key 0.001,0,0", "is not a node of the grid"},
      {"key of an absent entry", "--db " + db_ + " --key " + key_text(meta_.grid.key(kAbsent)),
       "no entry with grid_index 0"},
      {"key with wrong size", "--db " + db_ + " --key 0,0", "has 3 values"},
      {"missing binary", "--db " + db_ + " --index 26 --tumblegrasp " + dir_.file("nope"), "no tumblegrasp executable"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    const ScriptRun r = plot(c.args + " --out " + out);
    EXPECT_EQ(r.code, 2) << r.err;
    EXPECT_NE(r.err.find("plot_entry: "), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(c.needle), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("Traceback"), std::string::npos) << r.err;
    EXPECT_FALSE(std::filesystem::exists(out));
  }
}

}  // namespace
}  // namespace tumblegrasp::database::testing
