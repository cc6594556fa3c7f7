// `tumblegrasp plan-one` end to end through the binary (label "slow"): the rest key planned in two
// processes at once gives databases that `db diff` calls identical (the wall times and host are
// run statistics, outside the content checksum), the entry in the file passes the outside
// re-check, and `lookup` serves it.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>

#include "../common/cli_run.hpp"
#include "../common/entry_recheck.hpp"
#include "../common/temp_dir.hpp"
#include "tumblegrasp/database/database.hpp"
#include "tumblegrasp/planner/scenario.hpp"

namespace tumblegrasp {
namespace {

using nlohmann::json;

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
  const std::string both = "(" + cli + " plan-one --first-usable" + scenario + " --key 0,0,0 --db " + a + " >" + dir.file("a.out") + " 2>" +
                           dir.file("a.err") + "; echo $? >" + dir.file("a.rc") + ") & (" + cli +
                           " plan-one --first-usable" + scenario + " --key 0,0,0 --db " + b + " >" + dir.file("b.out") + " 2>" + dir.file("b.err") +
                           "; echo $? >" + dir.file("b.rc") + ") & wait";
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

}  // namespace
}  // namespace tumblegrasp
