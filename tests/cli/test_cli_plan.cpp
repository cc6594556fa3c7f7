// `tumblegrasp plan-one` end to end through the binary (label "slow"): the rest key planned in two
// processes at once gives databases that `db diff` calls identical (the wall times and host are
// run statistics, outside the content checksum), the entry in the file passes the outside
// re-check, and `lookup` serves it. On the tiny test grid's rest entry
// (tests/cli/data/tiny_grid.yaml, seconds per plan): `plan-one --warm-start` starts from it,
// `simulate --outliers` reaches the camera, `simulate --allow-outside` runs a key the database does
// not cover.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "../common/cli_run.hpp"
#include "../common/entry_recheck.hpp"
#include "../common/temp_dir.hpp"
#include "tumblegrasp/database/database.hpp"
#include "tumblegrasp/planner/scenario.hpp"

namespace tumblegrasp {
namespace {

using nlohmann::json;
namespace sy = synthesizer;

using test::CliRun;
using test::slurp;

CliRun run(const std::string& args, const test::TempDir& dir, const std::string& name = "run") {
  return test::run_cli(args, dir, name);
}

TEST(CliPlan, PlanOneInTwoProcessesIsIdenticalRechecksAndLooksUp) {
  const test::TempDir dir("tumblegrasp-cli-plan");
  const std::string a = dir.file("a.db"), b = dir.file("b.db");
  // The default scenario without its per-solve wall-clock limit (300 s): a solve stopped by the
  // clock ends at a load-dependent iteration, so on a loaded machine the two runs recorded
  // different iteration counts for a failed first start (seen here: 'db diff: 1 changed' with the
  // same trajectories). Determinism is promised for the same config without such a stop.
  const planner::Scenario sc = planner::default_scenario();
  std::string text = sc.text;
  const std::string limit = "max_wall_time_s: 300";
  ASSERT_NE(text.find(limit), std::string::npos);
  text.replace(text.find(limit), limit.size(), "max_wall_time_s: 36000");
  for (const auto& [path, content] : sc.files) std::ofstream(dir.file(path)) << content;
  std::ofstream(dir.file("scenario.yaml")) << text;
  const std::string scenario = " --scenario " + dir.file("scenario.yaml");
  // Both processes at once (each is single-threaded): the same key, the same scenario.
  const std::string cli = TUMBLEGRASP_CLI_PATH;
  const std::string both = "(" + cli + " plan-one --first-usable" + scenario + " --key 0,0,0 --db " + a + " >" +
                           dir.file("a.out") + " 2>" + dir.file("a.err") + "; echo $? >" + dir.file("a.rc") + ") & (" +
                           cli + " plan-one --first-usable" + scenario + " --key 0,0,0 --db " + b + " >" +
                           dir.file("b.out") + " 2>" + dir.file("b.err") + "; echo $? >" + dir.file("b.rc") +
                           ") & wait";
  ASSERT_EQ(std::system(("sh -c '" + both + "'").c_str()), 0);
  ASSERT_EQ(slurp(dir.file("a.rc")), "0\n") << slurp(dir.file("a.err"));
  ASSERT_EQ(slurp(dir.file("b.rc")), "0\n") << slurp(dir.file("b.err"));

  // The whole stored entry is the same; only the run statistics may differ.
  const CliRun d = run("db diff " + a + " " + b, dir, "diff");
  EXPECT_EQ(d.code, 0) << d.out << d.err;
  EXPECT_NE(d.out.find("0 added, 0 removed, 0 changed, 1 unchanged"), std::string::npos) << d.out;
  const auto ea = database::Reader(a).read_entry(0), eb = database::Reader(b).read_entry(0);
  ASSERT_TRUE(ea && eb);
  EXPECT_TRUE(ea->approach.q == eb->approach.q && ea->tracking.q == eb->tracking.q &&
              ea->rigidization.parameters == eb->rigidization.parameters && ea->cost == eb->cost);
  EXPECT_FALSE(ea->host.empty()) << "plan-one records the host";
  std::cout << "wall times: " << ea->wall_time_s << " s and " << eb->wall_time_s << " s\n";

  // The file's entry passes the outside re-check.
  const auto check = test::recheck_stored_entry(a, 0);
  EXPECT_TRUE(check.ok()) << check.summary();

  // `lookup` on plan-one's output: the rest key's references and the planned rigidization.
  const CliRun l = run("lookup --db " + a + " --key 0,0,0 --rate 10 --json", dir, "lookup");
  ASSERT_EQ(l.code, 0) << l.err;
  const json j = json::parse(l.out);
  EXPECT_EQ(j["result"], "Ok");
  EXPECT_EQ(j["entry"]["grid_index"], 0);
  EXPECT_EQ(j["references"]["t"].size(), 186u);  // 0..18.5 s at 10 Hz
  EXPECT_EQ(j["rigidization"]["source"], "planned");
  const auto& q_end = j["rigidization"]["q"].back();
  const Eigen::Index last = ea->rigidization.num_parameters() - 1;
  for (Eigen::Index k = 0; k < ea->num_joints(); ++k)
    EXPECT_NEAR(q_end[static_cast<size_t>(k)].get<double>(), ea->rigidization.parameters(k, last), 1e-12);
}

const std::string kTiny = std::string(TUMBLEGRASP_TEST_DATA_DIR) + "/tiny_grid.yaml";

// The tiny test grid's rest state planned by plan-one (quick mode) into a one-node database: the
// warm start's source and the entry simulate runs on.
class TinyRest : public ::testing::Test {
 protected:
  void SetUp() override {
    const CliRun r = run("plan-one --first-usable --scenario " + kTiny + " --key 0,0,0 --db " + db_, dir_, "rest");
    ASSERT_EQ(r.code, 0) << r.err;
  }
  test::TempDir dir_{"tumblegrasp-cli-tiny-rest"};
  const std::string db_ = dir_.file("rest.db");
};

// --warm-start DB[:INDEX]: the stored rest solution is the first start of the plan of a key next to
// it, by index and as the usable entry nearest the key, and it is the start kept (said in the log,
// in --json and in the stored entry). A source without the entry asked for, without a usable entry,
// or missing is refused with its exit code, naming the file and what is wrong, before --db is
// created.
TEST_F(TinyRest, PlanOneWarmStartIsTheFirstStartAndBadSourcesAreRefused) {
  const std::string plan = "plan-one --first-usable --scenario " + kTiny + " --key 0.01,0,0 --json";
  int n = 0;
  for (const std::string& spec : {db_ + ":0", db_}) {
    const std::string out = dir_.file("warm" + std::to_string(n++) + ".db");
    const CliRun w = run(plan + " --db " + out + " --warm-start " + spec, dir_, "warm");
    ASSERT_EQ(w.code, 0) << spec << ": " << w.err;
    EXPECT_NE(w.err.find("warm start from entry 0 (key [0 0 0] rad/s) of " + spec), std::string::npos) << w.err;
    const json j = json::parse(w.out);
    ASSERT_FALSE(j["starts"].empty()) << w.out;
    EXPECT_EQ(j["starts"][0]["kind"].get<std::string>(), "warm_start") << spec << ": " << w.out;
    EXPECT_EQ(j["multistart"]["best_kind"].get<std::string>(), "warm_start") << spec << ": " << w.out;
    const auto stored = database::Reader(out).read_entry(0);
    ASSERT_TRUE(stored);
    EXPECT_EQ(std::string(sy::to_string(stored->multistart.best_kind)), "warm_start") << spec;
    // The one-node grid keeps the scenario's tumble-rate limit (tiny_grid.yaml: 2 deg/s), as a
    // generated grid does.
    EXPECT_NEAR(database::Reader(out).metadata().grid.max_key_norm, 2.0 * M_PI / 180.0, 1e-15) << spec;
  }

  // A file whose only entry is unusable: by index and by "nearest usable".
  const std::string failed = dir_.file("failed.db");
  {
    const database::Reader rest(db_);
    sy::Entry e = *rest.read_entry(0);
    e.status = sy::EntryStatus::Infeasible;
    e.failure = "marked infeasible by the test";
    e.multistart = {1, 0, -1, 0, sy::StartKind::None};  // one start, none usable
    database::Writer(failed, rest.metadata()).write(e);
  }
  auto expect_refused = [&](const std::string& spec, int code, const std::string& needle) {
    const CliRun r = run(plan + " --db " + dir_.file("refused.db") + " --warm-start " + spec, dir_, "refused");
    EXPECT_EQ(r.code, code) << spec << ": " << r.err;
    EXPECT_NE(r.err.find(needle), std::string::npos) << spec << ": " << r.err;
    EXPECT_EQ(r.err.find("plan-one: start 1"), std::string::npos) << spec << ": planned anyway\n" << r.err;
    EXPECT_FALSE(std::filesystem::exists(dir_.file("refused.db"))) << spec << ": --db created before the refusal";
  };
  expect_refused(db_ + ":5", 65, "--warm-start: " + db_ + " has no entry at grid index 5");
  expect_refused(failed, 65, "--warm-start: " + failed + " holds no usable entry");
  expect_refused(failed + ":0", 65, "warm start: entry 0 (Infeasible) carries no trajectory");
  expect_refused(dir_.file("missing.db"), 66, dir_.file("missing.db"));
}

// One simulate run of `args` on `db` into DIR/name, a run and not a refusal (exit 0 or 1); its
// summary.json, whose camera counts must be the ones printed.
json simulate(const test::TempDir& dir, const std::string& db, const std::string& name, const std::string& args) {
  const CliRun r = run("simulate --db " + db + " --out " + dir.file(name) + " " + args, dir, name);
  EXPECT_TRUE(r.code == 0 || r.code == 1) << args << ": a run ends 0 or 1, got " << r.code << "\n" << r.err;
  std::ostringstream camera;  // the counts simulate prints are the recorded ones
  const json s = json::parse(slurp(dir.file(name + "/summary.json")));
  camera << "camera: " << s["camera_frames"] << " frames, " << s["ekf_applied"] << " applied, "
         << s["ekf_rejected_outliers"] << " rejected as outliers";
  EXPECT_NE(r.out.find(camera.str()), std::string::npos) << camera.str() << "\n" << r.out;
  return s;
}

// simulate --outliers P: a value outside [0, 1] or not finite is a usage error naming the option,
// before anything is read or written. P reaches the camera: the record states it; at the rest key
// the EKF gets the same frames at P = 0 and P = 0.3 (the camera seeded alike), and only at 0.3 does
// it reject a share of them (at least half the expected P n; at 0 only the noise's gating rejects
// a few); --no-noise means no outliers whatever P is.
TEST_F(TinyRest, SimulateOutliersReachTheCameraAndOutOfRangeValuesAreUsageErrors) {
  for (const char* p : {"-0.1", "1.5", "nan", "inf"}) {
    const CliRun r =
        run("simulate --db " + db_ + " --key 0,0,0 --out " + dir_.file("bad") + " --outliers " + p, dir_, "bad");
    EXPECT_EQ(r.code, 64) << p << ": " << r.err;
    EXPECT_NE(r.err.find("--outliers: expected a probability in [0, 1]"), std::string::npos) << p << ": " << r.err;
  }
  EXPECT_FALSE(std::filesystem::exists(dir_.file("bad"))) << "a usage error records nothing";

  const json clean = simulate(dir_, db_, "p0", "--key 0,0,0 --outliers 0");
  const json dirty = simulate(dir_, db_, "p03", "--key 0,0,0 --outliers 0.3");
  EXPECT_EQ(clean["config"]["outlier_probability"], 0.0);
  EXPECT_EQ(dirty["config"]["outlier_probability"], 0.3);
  const long c_app = clean["ekf_applied"], c_rej = clean["ekf_rejected_outliers"];
  const long d_app = dirty["ekf_applied"], d_rej = dirty["ekf_rejected_outliers"];
  EXPECT_EQ(clean["camera_frames"], dirty["camera_frames"]);
  EXPECT_EQ(c_app + c_rej, d_app + d_rej) << "the same frames reach the filter";
  EXPECT_GE(static_cast<double>(d_rej), 0.3 * static_cast<double>(d_app + d_rej) / 2) << "P = 0.3 is not applied";
  EXPECT_LT(4 * c_rej, d_rej) << "P = 0 rejects as many as P = 0.3";
  EXPECT_LT(d_app, c_app);

  const json exact = simulate(dir_, db_, "exact", "--key 0,0,0 --no-noise --outliers 0.3");
  EXPECT_EQ(exact["config"]["outlier_probability"], 0.0);
  EXPECT_EQ(exact["ekf_rejected_outliers"], 0);
}

// simulate --allow-outside: the one-node database covers its node only. A key next to it (0.005
// rad/s about x, inside the tumble-rate limit) is refused without the flag: exit 64, the message
// and the recorded refusal name the flag, no frame simulated. With it the closed loop runs on the
// nearest entry (grid index 0), the lookup recorded as OutsideCoverage.
TEST_F(TinyRest, SimulateAllowOutsideRunsAnUncoveredKeyThatIsOtherwiseRefused) {
  const std::string key = " --key 0.005,0,0";
  const CliRun refused = run("simulate --db " + db_ + " --out " + dir_.file("refused") + key, dir_, "refused");
  EXPECT_EQ(refused.code, 64) << refused.err;
  const std::string why = "refused: OutsideCoverage for key 0.005,0,0 (use --allow-outside to run anyway)";
  EXPECT_NE(refused.err.find(why), std::string::npos) << refused.err;
  const json r = json::parse(slurp(dir_.file("refused/summary.json")));
  EXPECT_EQ(r["failure"], why);
  EXPECT_EQ(r["camera_frames"], 0);

  const json s = simulate(dir_, db_, "allowed", key + " --allow-outside");
  EXPECT_EQ(s["failure"].get<std::string>().rfind("refused", 0), std::string::npos) << s["failure"];
  EXPECT_GT(s["camera_frames"].get<long>(), 0);
  EXPECT_EQ(s["key_true_rad_s"][0], 0.005);
  EXPECT_EQ(s["key_selected_rad_s"], json::array({0.0, 0.0, 0.0}));
  bool outside_lookup = false;
  for (const json& e : s["events"])
    outside_lookup = outside_lookup || (e["kind"] == "lookup" &&
                                        e["detail"].get<std::string>().rfind("OutsideCoverage, grid index 0", 0) == 0);
  EXPECT_TRUE(outside_lookup) << s["events"].dump();
  EXPECT_NE(slurp(dir_.file("allowed.out")).find("selected grid index 0"), std::string::npos);
}

}  // namespace
}  // namespace tumblegrasp
