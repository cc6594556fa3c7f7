// `tumblegrasp generate` end to end through the binary, on the tiny test grid
// (tests/cli/data/tiny_grid.yaml: the small grid's 5 in-range nodes with a coarse discretization
// and 2 starts, so a grid plans in seconds), with 2 workers: the grid fills; the same config gives
// bit-identical entries across runs, job counts and shards (merged); SIGKILL of the parent leaves
// no worker and a valid file that a rerun completes without re-planning finished nodes; a worker
// killed by a signal costs only its node, which is retried; SIGTERM leaves a valid file and exit
// 143; after the sweep no node improves from a neighbour (db neighbours); a node stored failed is
// planned again on resume only with --retry-failed; bad input is refused with the field.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <thread>

#include "../common/cli_run.hpp"
#include "../common/temp_dir.hpp"
#include "tumblegrasp/database/database.hpp"

namespace tumblegrasp {
namespace {

using nlohmann::json;
namespace sy = synthesizer;
using Clock = std::chrono::steady_clock;

const std::string kCli = TUMBLEGRASP_CLI_PATH;
const std::string kTiny = std::string(TUMBLEGRASP_TEST_DATA_DIR) + "/tiny_grid.yaml";

using test::CliRun;
using test::slurp;
using test::wait_code;

CliRun run(const std::string& args, const test::TempDir& dir, const std::string& name, const std::string& env = "") {
  return test::run_cli(args, dir, name, env);
}

std::int64_t stored_count(const std::string& db) {
  if (!std::filesystem::exists(db)) return 0;
  try {
    return database::Reader(db, {.expected_signature = std::nullopt, .quick_check = false}).count();
  } catch (const Error&) {
    return 0;  // still being created
  }
}

bool wait_for_entries(const std::string& db, std::int64_t n, double seconds) {
  const auto deadline = Clock::now() + std::chrono::duration<double>(seconds);
  while (Clock::now() < deadline) {
    if (stored_count(db) >= n) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return false;
}

// Processes whose command line names `needle` (the workers are forks of the parent: same argv).
int processes_naming(const std::string& needle) {
  int n = 0;
  for (const auto& p : std::filesystem::directory_iterator("/proc")) {
    const std::string name = p.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::string cmd = slurp(p.path().string() + "/cmdline");
    for (char& c : cmd)
      if (c == '\0') c = ' ';
    const std::string stat = slurp(p.path().string() + "/stat");
    const bool zombie = stat.find(") Z ") != std::string::npos;
    if (!zombie && cmd.find(needle) != std::string::npos && cmd.find(kCli) != std::string::npos) ++n;
  }
  return n;
}

std::map<std::int64_t, sy::Entry> entries(const std::string& db) {
  std::map<std::int64_t, sy::Entry> out;
  for (sy::Entry& e : database::Reader(db).read_entries()) out[e.grid_index] = std::move(e);
  return out;
}

// The tiny grid's layout: 3 x 3 x 1, the corners (0, 2, 6, 8) out of range.
const std::vector<std::int64_t> kInRange{1, 3, 4, 5, 7};

// The sweep in progress in `db` (run_state 'sweep.state'): its number and how many nodes it has
// finished; {0, 0} when none is.
std::pair<int, std::size_t> sweep_progress(const std::string& db) {
  try {
    const auto text =
        database::Reader(db, {.expected_signature = std::nullopt, .quick_check = false}).run_state("sweep.state");
    if (!text || text->empty()) return {0, 0};
    const int k = std::atoi(text->c_str() + text->find("sweep=") + 6);
    const auto d = text->find(";done=") + 6;
    const std::string done = text->substr(d, text->find(';', d) - d);
    return {k, done.empty() ? 0 : 1 + static_cast<std::size_t>(std::count(done.begin(), done.end(), ','))};
  } catch (const Error&) {
    return {0, 0};  // not created yet
  }
}

// Runs generate into `db` with one worker and SIGKILLs it once a sweep has finished a node; returns
// the sweep it was killed in (0 if the run ended first).
int kill_during_sweep(const std::string& db, const test::TempDir& dir) {
  const pid_t pid = test::start_cli({"generate", "--scenario", kTiny, "--db", db, "--jobs", "1"}, dir.file("b1.out"),
                                    dir.file("b1.err"));
  int killed_in = 0;
  while (::waitpid(pid, nullptr, WNOHANG) == 0) {
    const auto [k, done] = sweep_progress(db);
    if (k >= 1 && done >= 1) {
      ::kill(pid, SIGKILL);
      killed_in = k;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  if (killed_in) {
    EXPECT_EQ(wait_code(pid), 128 + SIGKILL);
  }
  return killed_in;
}

// From a run's log: each sweep k > 1 re-solves exactly the nodes with a grid neighbour that improved
// in sweep k - 1 by more than `tolerance` (relative).
void check_sweep_frontiers(const std::string& log, const std::string& db, double tolerance) {
  const database::GridSpec grid = database::Reader(db).metadata().grid;
  std::map<int, std::set<std::int64_t>> moved;
  std::map<int, long> resolved;
  std::istringstream in(log);
  for (std::string line; std::getline(in, line);) {
    int k = 0;
    long n = 0, node = 0;
    char rest[64];
    if (line.find(" nodes to re-solve from") != std::string::npos &&
        std::sscanf(line.c_str(), "generate: sweep %d: %ld nodes", &k, &n) == 2)
      resolved[k] = n;
    const auto rel = line.find("(relative ");
    if (std::sscanf(line.c_str(), "generate: sweep %d: node %ld improved %63s", &k, &node, rest) == 3 &&
        rel != std::string::npos && std::strtod(line.c_str() + rel + 10, nullptr) > tolerance)
      moved[k].insert(node);
  }
  for (const auto& [k, n] : resolved) {
    if (k == 1) continue;
    long expected = 0;
    for (std::int64_t i : kInRange) {
      bool next_to_moved = false;
      for (std::int64_t j : grid.neighbours(i)) next_to_moved = next_to_moved || moved[k - 1].count(j) > 0;
      expected += next_to_moved ? 1 : 0;
    }
    EXPECT_EQ(n, expected) << "sweep " << k << "'s frontier:\n" << log;
  }
  std::cout << "sweeps re-solving: " << resolved.size() << " (frontier checked for sweeps after the first)\n";
}

TEST(CliGenerate, FillsTheGridIdenticallyAcrossJobCountsAndNoNodeImprovesFromANeighbour) {
  const test::TempDir dir("tumblegrasp-generate");
  const std::string a = dir.file("a.db"), b = dir.file("b.db");
  const CliRun g = run("generate --scenario " + kTiny + " --db " + a + " --jobs 2 --json", dir, "a");
  ASSERT_EQ(g.code, 0) << g.err;
  const json s = json::parse(g.out);
  EXPECT_EQ(s["grid_size"], 9);
  EXPECT_EQ(s["in_range"], 5);
  EXPECT_EQ(s["out_of_range"], 4);
  EXPECT_EQ(s["planned"], 5);
  EXPECT_TRUE(s["complete"].get<bool>());
  EXPECT_TRUE(s["sweep_converged"].get<bool>()) << g.err;
  EXPECT_EQ(s["database"]["missing"], 0);
  EXPECT_EQ(s["database"]["out_of_range"], 4);
  std::cout << g.err;

  // Every in-range node has an entry: the rest state (node 4) usable, each other node usable or
  // unusable with its reason in both forms (free text and structured record); each its own seed.
  const auto ea = entries(a);
  ASSERT_EQ(ea.size(), kInRange.size());
  ASSERT_TRUE(ea.count(4));
  EXPECT_TRUE(sy::is_usable(ea.at(4).status)) << "the rest state must plan: " << ea.at(4).failure;
  std::set<std::uint64_t> seeds;
  for (std::int64_t i : kInRange) {
    ASSERT_TRUE(ea.count(i)) << "node " << i;
    const sy::Entry& e = ea.at(i);
    EXPECT_EQ(e.failure.empty(), sy::is_usable(e.status)) << "node " << i << ": " << e.failure;
    EXPECT_EQ(e.failure_record.empty(), sy::is_usable(e.status))
        << "node " << i << ": " << sy::describe(e.failure_record);
    if (sy::is_usable(e.status)) {
      EXPECT_GE(e.multistart.starts, 2);
      EXPECT_NE(e.multistart.best_kind, sy::StartKind::None);
      EXPECT_GE(e.multistart.distinct_minima, 1);
    }
    seeds.insert(e.seed);
  }
  EXPECT_EQ(seeds.size(), kInRange.size()) << "each node's seed derives from the grid index";
  EXPECT_EQ(run("db validate " + a, dir, "validate").code, 0);
  const CliRun cov = run("db coverage " + a + " --json", dir, "coverage");
  ASSERT_EQ(cov.code, 0) << cov.err;
  EXPECT_EQ(json::parse(cov.out)["out_of_range"]["ranges"], "0,2,6,8");

  // Again: nothing to plan, nothing changes (the converged sweep is remembered).
  const CliRun again = run("generate --scenario " + kTiny + " --db " + a + " --jobs 2 --json", dir, "again");
  ASSERT_EQ(again.code, 0) << again.err;
  EXPECT_EQ(json::parse(again.out)["planned"], 0);
  EXPECT_EQ(json::parse(again.out)["skipped"], 5);
  EXPECT_EQ(json::parse(again.out)["sweeps"], 0);

  // The frontier: sweep k > 1 re-solves exactly the nodes next to one that improved in sweep k - 1 by
  // more than the frontier tolerance (1e-6 relative).
  check_sweep_frontiers(g.err, a, 1e-6);

  // One worker, killed (SIGKILL) in the middle of a sweep and resumed: the resumed run continues the
  // same sweep and ends bit-identical to the two-worker run (content checksums), sweep included.
  const int killed_in = kill_during_sweep(b, dir);
  ASSERT_GE(killed_in, 1) << "the run was not killed during a sweep: " << slurp(dir.file("b1.err"));
  const CliRun g1 = run("generate --scenario " + kTiny + " --db " + b + " --jobs 1 --json", dir, "b");
  ASSERT_EQ(g1.code, 0) << g1.err;
  EXPECT_EQ(json::parse(g1.out)["planned"], 0) << "the pass was complete before the kill";
  EXPECT_EQ(json::parse(g1.out)["first_sweep"], killed_in) << g1.err;
  EXPECT_NE(g1.err.find("resuming the interrupted sweep " + std::to_string(killed_in)), std::string::npos) << g1.err;
  EXPECT_EQ(g1.err.find("snapshot is gone"), std::string::npos) << g1.err;
  EXPECT_TRUE(json::parse(g1.out)["sweep_converged"].get<bool>()) << g1.err;
  EXPECT_FALSE(std::filesystem::exists(b + ".sweep-snapshot")) << "the snapshot is removed when the sweep ends";
  const CliRun d = run("db diff " + a + " " + b, dir, "diff");
  EXPECT_EQ(d.code, 0) << d.out;
  EXPECT_NE(d.out.find("0 added, 0 removed, 0 changed, 5 unchanged"), std::string::npos) << d.out;

  // Neighbour consistency after the sweep.
  const CliRun nb = run("db neighbours " + a + " --jobs 2 --tolerance 1e-3 --json", dir, "neighbours");
  EXPECT_EQ(nb.code, 0) << nb.out << nb.err;
  const json nj = json::parse(nb.out);
  EXPECT_EQ(nj["exceeding"], 0);
  EXPECT_EQ(nj["nodes"].size(), 5u);

  // A key beyond the tumble-rate limit has its own lookup code.
  const CliRun l = run("lookup --db " + a + " --key 0.03,0.03,0 --json", dir, "lookup");
  EXPECT_EQ(l.code, 65);
  EXPECT_NE(l.err.find("tumble-rate limit"), std::string::npos) << l.err;
  EXPECT_EQ(json::parse(l.out)["result"], "ErrorBeyondTumbleLimit");
}

TEST(CliGenerate, ShardsMergedThenSweptEqualAnUnshardedRun) {
  const test::TempDir dir("tumblegrasp-generate-shards");
  const std::string whole = dir.file("whole.db"), s0 = dir.file("s0.db"), s1 = dir.file("s1.db"), m = dir.file("m.db");
  ASSERT_EQ(run("generate --scenario " + kTiny + " --db " + whole + " --jobs 2 --quiet", dir, "whole").code, 0);
  const CliRun r0 = run("generate --scenario " + kTiny + " --db " + s0 + " --shard 0/2 --jobs 2 --json", dir, "s0");
  ASSERT_EQ(r0.code, 0) << r0.err;
  EXPECT_EQ(json::parse(r0.out)["sweeps"], 0) << "shards do not sweep";
  ASSERT_EQ(run("generate --scenario " + kTiny + " --db " + s1 + " --shard 1/2 --jobs 2 --quiet", dir, "s1").code, 0);
  for (const auto& [i, e] : entries(s0)) EXPECT_EQ(i % 2, 0) << "shard 0/2 holds even grid indices";
  ASSERT_EQ(run("db merge -o " + m + " " + s0 + " " + s1, dir, "merge").code, 0);
  const CliRun sw = run("generate --scenario " + kTiny + " --db " + m + " --jobs 2 --json", dir, "sweep");
  ASSERT_EQ(sw.code, 0) << sw.err;
  EXPECT_EQ(json::parse(sw.out)["planned"], 0);
  const CliRun d = run("db diff " + whole + " " + m, dir, "diff");
  EXPECT_EQ(d.code, 0) << d.out;
  EXPECT_NE(d.out.find("0 changed, 5 unchanged"), std::string::npos) << d.out;
}

TEST(CliGenerate, SigkillOfTheParentLeavesNoWorkerAndARerunCompletesWithoutReplanning) {
  const test::TempDir dir("tumblegrasp-generate-kill");
  const std::string k = dir.file("k.db");
  const pid_t pid = test::start_cli({"generate", "--scenario", kTiny, "--db", k, "--jobs", "2", "--no-sweep"},
                                    dir.file("k.out"), dir.file("k.err"));
  ASSERT_TRUE(wait_for_entries(k, 1, 300)) << slurp(dir.file("k.err"));
  ::kill(pid, SIGKILL);
  EXPECT_EQ(wait_code(pid), 128 + SIGKILL);
  // The workers die with the parent (PR_SET_PDEATHSIG).
  const auto deadline = Clock::now() + std::chrono::seconds(10);
  while (processes_naming(k) > 0 && Clock::now() < deadline) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(processes_naming(k), 0) << "an orphaned worker keeps planning";
  EXPECT_EQ(run("db validate " + k, dir, "validate").code, 0);
  const auto before = entries(k);
  ASSERT_GE(before.size(), 1u);
  ASSERT_LT(before.size(), 5u) << "the run finished before the kill; the test proves nothing";

  const CliRun re = run("generate --scenario " + kTiny + " --db " + k + " --jobs 2 --no-sweep --json", dir, "rerun");
  ASSERT_EQ(re.code, 0) << re.err;
  const json s = json::parse(re.out);
  EXPECT_EQ(s["planned"].get<std::size_t>() + before.size(), 5u) << "finished nodes are not planned again";
  EXPECT_TRUE(s["complete"].get<bool>());
  const auto after = entries(k);
  for (const auto& [i, e] : before) {  // untouched: same run statistics, not re-planned
    EXPECT_EQ(after.at(i).wall_time_s, e.wall_time_s) << "node " << i;
    EXPECT_EQ(after.at(i).cost, e.cost) << "node " << i;
  }
}

TEST(CliGenerate, AWorkerKilledByASignalCostsOnlyItsNodeWhichIsRetried) {
  const test::TempDir dir("tumblegrasp-generate-abort");
  // Node 4 (the rest state) aborts once: the retry in a fresh process plans it.
  const std::string once = dir.file("aborted-once");
  const CliRun r = run("generate --scenario " + kTiny + " --db " + dir.file("a.db") + " --jobs 2 --no-sweep --json",
                       dir, "once", "TUMBLEGRASP_TEST_ABORT_NODE=4 TUMBLEGRASP_TEST_ABORT_ONCE=" + once);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(std::filesystem::exists(once));
  EXPECT_NE(r.err.find("node 4: worker killed by signal 6"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("retrying in a fresh process"), std::string::npos) << r.err;
  const auto e1 = entries(dir.file("a.db"));
  EXPECT_EQ(e1.size(), 5u);
  EXPECT_TRUE(sy::is_usable(e1.at(4).status)) << e1.at(4).failure;

  // It aborts every time: recorded SolverFailed with the reason; the other nodes are planned.
  const CliRun r2 = run("generate --scenario " + kTiny + " --db " + dir.file("b.db") + " --jobs 2 --no-sweep --json",
                        dir, "always", "TUMBLEGRASP_TEST_ABORT_NODE=4");
  ASSERT_EQ(r2.code, 0) << r2.err;
  const auto e2 = entries(dir.file("b.db"));
  ASSERT_EQ(e2.size(), 5u);
  EXPECT_EQ(e2.at(4).status, sy::EntryStatus::SolverFailed);
  EXPECT_NE(e2.at(4).failure.find("killed by signal 6"), std::string::npos) << e2.at(4).failure;
  EXPECT_NE(e2.at(4).failure.find("twice"), std::string::npos) << e2.at(4).failure;
  EXPECT_EQ(e2.at(4).failure_record.phase, sy::FailurePhase::Worker);
  EXPECT_EQ(e2.at(4).failure_record.kind, sy::FailureKind::Process);
  EXPECT_EQ(e2.at(4).failure_record.constraint, e2.at(4).failure);
  // Node 1's own record follows its status: empty exactly when usable.
  EXPECT_EQ(e2.at(1).failure_record.empty(), sy::is_usable(e2.at(1).status)) << sy::describe(e2.at(1).failure_record);
  for (std::int64_t i : {1, 3, 5, 7}) {  // the other nodes: the same entries as without the crash
    EXPECT_EQ(e2.at(i).status, e1.at(i).status) << i;
    EXPECT_EQ(e2.at(i).cost, e1.at(i).cost) << i;
    EXPECT_TRUE(e2.at(i).approach.q == e1.at(i).approach.q) << i;
  }
}

TEST(CliGenerate, AWorkerOverItsTimeLimitIsKilledAndRecorded) {
  const test::TempDir dir("tumblegrasp-generate-hang");
  const CliRun r = run(
      "generate --scenario " + kTiny + " --db " + dir.file("h.db") + " --jobs 2 --no-sweep --node-time-limit 60 --json",
      dir, "hang", "TUMBLEGRASP_TEST_HANG_NODE=1");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto e = entries(dir.file("h.db"));
  ASSERT_EQ(e.size(), 5u);
  EXPECT_EQ(e.at(1).status, sy::EntryStatus::SolverFailed);
  EXPECT_NE(e.at(1).failure.find("exceeded the time limit of 60 s"), std::string::npos) << e.at(1).failure;
  EXPECT_EQ(sy::describe(e.at(1).failure_record).rfind("worker process (", 0), 0u)
      << sy::describe(e.at(1).failure_record);
  EXPECT_TRUE(sy::is_usable(e.at(4).status));
}

TEST(CliGenerate, SigtermLeavesAValidDatabaseAndExit143AndARerunCompletes) {
  const test::TempDir dir("tumblegrasp-generate-term");
  const std::string t = dir.file("t.db");
  const pid_t pid = test::start_cli({"generate", "--scenario", kTiny, "--db", t, "--jobs", "1", "--no-sweep"},
                                    dir.file("t.out"), dir.file("t.err"));
  ASSERT_TRUE(wait_for_entries(t, 1, 300)) << slurp(dir.file("t.err"));
  ::kill(pid, SIGTERM);
  EXPECT_EQ(wait_code(pid), 143) << slurp(dir.file("t.err"));
  const std::string err = slurp(dir.file("t.err"));
  EXPECT_NE(err.find("resume with:"), std::string::npos) << err;
  EXPECT_EQ(run("db validate " + t, dir, "validate").code, 0);
  const std::size_t n = entries(t).size();
  EXPECT_LT(n, 5u);
  const CliRun cov = run("db coverage " + t, dir, "coverage");
  EXPECT_EQ(cov.code, 2) << "missing nodes: " << cov.out;
  const CliRun re = run("generate --scenario " + kTiny + " --db " + t + " --jobs 2 --no-sweep --json", dir, "rerun");
  ASSERT_EQ(re.code, 0) << re.err;
  EXPECT_EQ(json::parse(re.out)["planned"].get<std::size_t>() + n, 5u);
  EXPECT_EQ(run("db coverage " + t, dir, "coverage2").code, 0);
}

// --retry-failed: a node stored SolverFailed (node 4 made to abort in both attempts) is left alone
// by a resume without the flag, which plans the next node instead; with the flag the resume plans
// it again (node 4 first: the solve order starts at the rest state) and stores the usable entry. No
// sweep, so that only the pass decides what is planned.
TEST(CliGenerate, RetryFailedReplansAFailedNodeOnlyWithTheFlag) {
  const test::TempDir dir("tumblegrasp-generate-retry");
  const std::string db = dir.file("r.db");
  const std::string base = "generate --scenario " + kTiny + " --db " + db + " --jobs 1 --no-sweep --max-nodes 1 --json";
  const CliRun f = run(base, dir, "fail", "TUMBLEGRASP_TEST_ABORT_NODE=4");
  ASSERT_EQ(f.code, 0) << f.err;
  const auto failed = entries(db);
  ASSERT_EQ(failed.size(), 1u);
  ASSERT_EQ(failed.at(4).status, sy::EntryStatus::SolverFailed) << failed.at(4).failure;

  // Without the flag: node 4 is skipped and untouched (re-planned without the abort it would be
  // usable), another node planned.
  const CliRun keep = run(base, dir, "keep");
  ASSERT_EQ(keep.code, 0) << keep.err;
  EXPECT_EQ(json::parse(keep.out)["skipped"], 1) << keep.err;
  EXPECT_EQ(json::parse(keep.out)["planned"], 1) << keep.err;
  const auto kept = entries(db);
  ASSERT_EQ(kept.size(), 2u);
  EXPECT_EQ(kept.at(4).status, sy::EntryStatus::SolverFailed) << "node 4 was planned again without --retry-failed";
  EXPECT_EQ(kept.at(4).failure, failed.at(4).failure);

  // With the flag: node 4 is planned again and now usable; the other stored node is skipped.
  const CliRun retry = run(base + " --retry-failed", dir, "retry");
  ASSERT_EQ(retry.code, 0) << retry.err;
  EXPECT_EQ(json::parse(retry.out)["skipped"], 1) << retry.err;
  EXPECT_EQ(json::parse(retry.out)["planned"], 1) << retry.err;
  const auto after = entries(db);
  ASSERT_EQ(after.size(), 2u);
  EXPECT_TRUE(sy::is_usable(after.at(4).status))
      << "node 4 was not planned again with --retry-failed: " << after.at(4).failure << "\n"
      << retry.err;
  EXPECT_TRUE(after.at(4).failure.empty()) << after.at(4).failure;
  for (const auto& [i, e] : kept)
    if (i != 4) {
      EXPECT_EQ(after.at(i).wall_time_s, e.wall_time_s) << "node " << i << " is usable and stays";
    }
}

// A copy of the tiny scenario in `dir` with `from` replaced by `to` (model paths made absolute).
std::string variant(const test::TempDir& dir, const std::string& name, const std::string& from, const std::string& to) {
  std::string text = slurp(kTiny);
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  for (std::string::size_type p; (p = text.find("../../../models/")) != std::string::npos;)
    text.replace(p, std::string("../../../models/").size(), std::string(TUMBLEGRASP_SOURCE_DIR) + "/models/");
  const std::string path = dir.file(name + ".yaml");
  std::ofstream(path) << text;
  return path;
}

TEST(CliGenerate, BadInputIsRefusedNamingTheFieldAndLosesNothing) {
  const test::TempDir dir("tumblegrasp-generate-bad");
  auto expect_error = [&](const std::string& args, int code, const std::string& needle, const std::string& name) {
    const CliRun r = run(args, dir, name);
    EXPECT_EQ(r.code, code) << args << "\n" << r.err;
    EXPECT_NE(r.err.find(needle), std::string::npos) << args << "\n" << r.err;
  };
  const std::string count0 = variant(dir, "count0", "omega_x_deg_s: {lower: -1.5, upper: 1.5, count: 3}",
                                     "omega_x_deg_s: {lower: -1.5, upper: 1.5, count: 0}");
  const std::string inverted = variant(dir, "inverted", "omega_x_deg_s: {lower: -1.5, upper: 1.5, count: 3}",
                                       "omega_x_deg_s: {lower: 1.5, upper: -1.5, count: 3}");
  const std::string other = variant(dir, "other", "seed: 1 ", "seed: 2 ");
  const std::string db = dir.file("x.db");
  expect_error("generate --scenario " + count0 + " --db " + db, 78, "grid.omega_x_deg_s.count", "count0");
  expect_error("generate --scenario " + inverted + " --db " + db, 78, "grid.omega_x_deg_s", "inverted");
  for (const char* shard : {"2/2", "a/b", "1", "-1/2", "0/0"})
    expect_error("generate --scenario " + kTiny + " --db " + db + " --shard " + std::string(shard), 64, "--shard",
                 "shard");
  EXPECT_FALSE(std::filesystem::exists(db)) << "no database is created for bad arguments";
  // A database of another scenario: refused before anything is planned, the file unchanged.
  ASSERT_EQ(run("generate --scenario " + kTiny + " --db " + db + " --jobs 2 --max-nodes 1 --quiet", dir, "one").code,
            0);
  const std::string before = slurp(db);
  expect_error("generate --scenario " + other + " --db " + db, 65, "another scenario", "other");
  EXPECT_EQ(slurp(db), before);
  EXPECT_EQ(entries(db).size(), 1u);
  // An output that cannot be written.
  expect_error("generate --scenario " + kTiny + " --db " + dir.file("no/such/dir/x.db"), 74, "no/such/dir",
               "unwritable");
}

}  // namespace
}  // namespace tumblegrasp
