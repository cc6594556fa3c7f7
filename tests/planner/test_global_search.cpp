// The global search of one tumble state (plan_global over search_starts) on the generator's tiny test
// scenario (tests/cli/data/tiny_grid.yaml: coarse, 2 starts): the stored entry is the cheapest usable
// start, each start's record equals that start run alone, the multi-start record says so, a start
// that repeats an earlier one is pruned without changing the entry, and improved_entry keeps the
// better of two searches with their records combined. Plus the seed and
// start construction, which need no solve.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <set>

#include "fixture.hpp"
#include "tumblegrasp/planner/approach.hpp"
#include "tumblegrasp/planner/plan.hpp"
#include "tumblegrasp/planner/scenario.hpp"

namespace tumblegrasp::planner {
namespace {

namespace sy = synthesizer;

const std::string kTiny = std::string(TUMBLEGRASP_SOURCE_DIR) + "/tests/cli/data/tiny_grid.yaml";

TEST(NodeSeed, DiffersPerNodeAndPerGlobalSeedAndIsStable) {
  std::set<std::uint64_t> seen;
  for (std::int64_t i = 0; i < 1000; ++i) seen.insert(node_seed(1, i));
  EXPECT_EQ(seen.size(), 1000u);
  EXPECT_NE(node_seed(1, 0), node_seed(2, 0));
  // An independent reference: node_seed(0, 0) is the first output of Vigna's splitmix64 seeded with 0
  // (state += golden ratio, then the mix), 0xE220A8397B1DCDAF in the published sequence.
  EXPECT_EQ(node_seed(0, 0), 0xE220A8397B1DCDAFULL);
  // The documented formula: splitmix64 of global + (index + 1) * golden ratio.
  std::uint64_t z = 1 + 0x9E3779B97F4A7C15ULL * 8;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  EXPECT_EQ(node_seed(1, 7), z ^ (z >> 31));
}

// Without collision rows (with them a blend that collides is replaced by a planned path: OmplSeed.*).
TEST(SearchStarts, BranchesFirstThenSeededPerturbationsDeterministic) {
  Scenario sc = test::mechanics_fixture().sc;
  sc.planner.global_search.starts = 8;
  const ScenarioModels models = load_models(sc);
  const Eigen::Vector3d key(0.0, 0.0, 0.01);
  const auto a = search_starts(sc, models, key), b = search_starts(sc, models, key);
  ASSERT_EQ(a.size(), 8u);
  const ApproachProblem p(sc, models, key);
  const auto branches = p.pregrasp_configurations(8);
  std::size_t k = 0;
  for (; k < branches.size(); ++k) {
    EXPECT_EQ(a[k].kind, sy::StartKind::IkBranch);
    EXPECT_TRUE(a[k].warm.approach_x == p.blend_to(branches[k]));
  }
  EXPECT_EQ(std::count_if(a.begin(), a.end(), [](const SearchStart& s) { return s.kind == sy::StartKind::IkBranch; }),
            static_cast<std::ptrdiff_t>(branches.size()))
      << "one start per IK branch, then perturbations only";
  for (; k < a.size(); ++k) {
    EXPECT_EQ(a[k].kind, sy::StartKind::Perturbation);
    EXPECT_GT((a[k].warm.approach_x - a[static_cast<std::size_t>(a[k].source)].warm.approach_x).norm(), 1e-3);
  }
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_TRUE(a[i].warm.approach_x == b[i].warm.approach_x) << i;
  // Another node seed: other perturbations, the same branches (the IK restarts may differ, but the
  // converged branches are the same configurations).
  Scenario other = sc;
  other.planner.seed = node_seed(sc.planner.seed, 3);
  const auto c = search_starts(other, models, key);
  ASSERT_EQ(c.size(), a.size());
  if (a.back().kind == sy::StartKind::Perturbation) {
    EXPECT_FALSE(c.back().warm.approach_x == a.back().warm.approach_x);
  }
  // Every start lies within the margin-tightened joint limits.
  const double margin = sc.planner.position_margin;
  const int n = models.chaser.n_joints, nb = sc.planner.approach.free_parameters;
  for (const auto& s : a)
    for (int j = 0; j < n; ++j)
      for (int l = 0; l < nb; ++l) {
        const double v = s.warm.approach_x[j * nb + l];
        EXPECT_GE(v, models.chaser.q_min[j] + margin - 1e-12);
        EXPECT_LE(v, models.chaser.q_max[j] - margin + 1e-12);
      }
}

TEST(GlobalSearch, StoresTheCheapestUsableStartAndEachRecordEqualsThatStartAlone) {
  Scenario sc = load_scenario_file(kTiny);
  sc.planner.global_search.starts = 3;
  // Every start to its end: no pruning, no iteration cap, no stopping rule (tested below).
  sc.planner.global_search.min_starts = 3;
  sc.planner.global_search.prune = false;
  sc.planner.global_search.iteration_factor = 0.0;
  sc.planner.seed = node_seed(sc.planner.seed, 4);
  const ScenarioModels models = load_models(sc);
  const Eigen::Vector3d key(0.0, 0.0, 0.0);
  const std::vector<SearchStart> starts = search_starts(sc, models, key);
  ASSERT_EQ(starts.size(), 3u);
  const PlanResult r = plan_global(sc, models, key, 4, starts);
  ASSERT_EQ(r.starts.size(), 3u);
  const sy::Entry& e = r.entry;
  ASSERT_TRUE(sy::is_usable(e.status)) << r.failure;
  int usable = 0;
  for (std::size_t k = 0; k < starts.size(); ++k) {
    const StartRecord& s = r.starts[k];
    EXPECT_EQ(s.kind, starts[k].kind);
    // The same start alone gives the same result (no state carried between starts).
    const PlanResult alone = plan_global(sc, models, key, 4, {starts[k]});
    EXPECT_EQ(alone.entry.status, s.status) << k;
    if (sy::is_usable(s.status)) {
      ++usable;
      EXPECT_EQ(alone.entry.cost, s.cost) << k;
      EXPECT_LE(e.cost, s.cost) << "the stored cost is <= every single start's (start " << k << ")";
    }
  }
  EXPECT_EQ(e.multistart.starts, 3);
  EXPECT_EQ(e.multistart.feasible_starts, usable);
  ASSERT_GE(e.multistart.best_start, 0);
  EXPECT_EQ(e.cost, r.starts[static_cast<std::size_t>(e.multistart.best_start)].cost);
  EXPECT_EQ(e.multistart.best_kind, starts[static_cast<std::size_t>(e.multistart.best_start)].kind);
  EXPECT_GE(e.multistart.distinct_minima, 1);
  EXPECT_LE(e.multistart.distinct_minima, usable);
  EXPECT_EQ(e.seed, sc.planner.seed);
  EXPECT_TRUE(e.failure.empty());

  // improved_entry: a worse candidate changes nothing; the stored one as a candidate for a failed
  // node replaces it with the records combined.
  sy::Entry worse = e;
  worse.cost = e.cost * 1.5;
  EXPECT_FALSE(improved_entry(e, worse, 1e-4).has_value());
  sy::Entry failed;
  failed.grid_index = 4;
  failed.key = e.key;
  failed.status = sy::EntryStatus::Infeasible;
  failed.multistart.starts = 2;
  failed.solver_iterations = 100;
  failed.failure = "approach: Infeasible_Problem_Detected";
  const auto better = improved_entry(failed, e, 1e-4);
  ASSERT_TRUE(better.has_value());
  EXPECT_EQ(better->cost, e.cost);
  EXPECT_EQ(better->multistart.starts, 2 + e.multistart.starts);
  EXPECT_EQ(better->multistart.best_start, 2 + e.multistart.best_start);
  EXPECT_EQ(better->solver_iterations, 100 + e.solver_iterations);
  EXPECT_TRUE(better->failure.empty());
}

// Pruning: the same start twice converges to the same approach, so the second stops there as a
// duplicate of the first; the entry is the first start's, as the first start alone gives it. Without
// pruning the second runs to its end.
TEST(GlobalSearch, PrunesAStartThatRepeatsAnEarlierOne) {
  Scenario sc = load_scenario_file(kTiny);
  sc.planner.global_search.starts = 2;
  sc.planner.seed = node_seed(sc.planner.seed, 4);
  const ScenarioModels models = load_models(sc);
  const Eigen::Vector3d key(0.0, 0.0, 0.0);
  const std::vector<SearchStart> starts = search_starts(sc, models, key);
  ASSERT_FALSE(starts.empty());
  const std::vector<SearchStart> twice = {starts[0], starts[0]};
  const PlanResult alone = plan_global(sc, models, key, 4, {starts[0]});
  ASSERT_TRUE(sy::is_usable(alone.entry.status)) << alone.failure;
  const PlanResult pruned = plan_global(sc, models, key, 4, twice);
  ASSERT_EQ(pruned.starts.size(), 2u);
  EXPECT_TRUE(pruned.starts[0].pruned.empty());
  EXPECT_EQ(to_string(pruned.starts[1].pruned), "duplicate of start 1");
  EXPECT_EQ(pruned.starts[1].status, sy::EntryStatus::NotSolved);
  EXPECT_EQ(pruned.entry.cost, alone.entry.cost);
  EXPECT_EQ(pruned.entry.multistart.best_start, 0);
  EXPECT_EQ(pruned.entry.multistart.feasible_starts, 1);
  EXPECT_LT(pruned.starts[1].iterations, pruned.starts[0].iterations)
      << "the duplicate skipped tracking and rigidization";
  sc.planner.global_search.prune = false;
  const PlanResult full = plan_global(sc, models, key, 4, twice);
  EXPECT_TRUE(full.starts[1].pruned.empty());
  EXPECT_TRUE(sy::is_usable(full.starts[1].status));
  EXPECT_EQ(full.entry.cost, alone.entry.cost);
}

// The tracking repair in the search (planner.approach.tracking_rows: repair, the default scenario):
// 2 deg/s about y's twelfth start at plan-one's seed converges where tracking breaks joint 3's rate
// limit while keeping the task; repaired, it is usable. Twice in one search, the second start's
// first approach repeats the first's, so it is pruned as a duplicate before its tracking and its
// repair: the search keeps a repaired start's first approach for the duplicate test.
TEST(GlobalSearch, RepairsATrackingRateFailureAndPrunesItsDuplicateBeforeTheRepair) {
  Scenario sc = test::fixture().sc;
  ASSERT_EQ(sc.planner.approach.tracking_rows, TrackingRows::Repair);
  sc.planner.seed = node_seed(sc.planner.seed, 0);  // as plan-one's search
  const ScenarioModels& models = test::fixture().models;
  const Eigen::Vector3d key(0.0, 2.0 * M_PI / 180.0, 0.0);
  const std::vector<SearchStart> starts = search_starts(sc, models, key);
  ASSERT_GE(starts.size(), 12u);
  const SearchStart& s = starts[11];
  const PlanResult alone = plan_global(sc, models, key, 0, {s});
  ASSERT_EQ(alone.starts.size(), 1u);
  EXPECT_TRUE(alone.starts[0].tracking_repaired);
  ASSERT_TRUE(sy::is_usable(alone.entry.status)) << alone.failure;
  EXPECT_EQ(alone.tracking.status, TrackingStatus::Ok);
  EXPECT_GT(alone.first_approach_x.size(), 0);
  EXPECT_GT((alone.first_approach_x - alone.approach.x).lpNorm<Eigen::Infinity>(),
            sc.planner.global_search.duplicate_tolerance)
      << "the repair moved the approach";
  const PlanResult twice = plan_global(sc, models, key, 0, {s, s});
  ASSERT_EQ(twice.starts.size(), 2u);
  EXPECT_TRUE(twice.starts[0].tracking_repaired);
  EXPECT_EQ(to_string(twice.starts[1].pruned), "duplicate of start 1");
  EXPECT_FALSE(twice.starts[1].tracking_repaired);
  EXPECT_EQ(twice.entry.cost, alone.entry.cost);
}

// A deadline already past: the first start's approach stops at its first iteration, so it is not
// usable, and no later start begins; a deadline far ahead changes nothing.
TEST(GlobalSearch, BeginsNoStartAfterTheDeadlineAndStopsTheSolveAtIt) {
  Scenario sc = load_scenario_file(kTiny);
  sc.planner.global_search.starts = 3;
  sc.planner.global_search.min_starts = 3;
  sc.planner.seed = node_seed(sc.planner.seed, 4);
  const ScenarioModels models = load_models(sc);
  const Eigen::Vector3d key(0.0, 0.0, 0.0);
  const std::vector<SearchStart> starts = search_starts(sc, models, key);
  ASSERT_EQ(starts.size(), 3u);
  PlanOptions past;
  past.deadline = std::chrono::steady_clock::now() - std::chrono::seconds(1);
  const PlanResult cut = plan_global(sc, models, key, 4, starts, past);
  ASSERT_EQ(cut.starts.size(), 1u) << "no start begins after the deadline";
  EXPECT_FALSE(sy::is_usable(cut.entry.status));
  EXPECT_LE(cut.starts[0].iterations, 1) << "the approach stops at its first iteration";
  PlanOptions ahead;
  ahead.deadline = std::chrono::steady_clock::now() + std::chrono::hours(1);
  const PlanResult with = plan_global(sc, models, key, 4, {starts[0]}, ahead);
  const PlanResult without = plan_global(sc, models, key, 4, {starts[0]});
  ASSERT_TRUE(sy::is_usable(with.entry.status)) << with.failure;
  EXPECT_EQ(with.entry.cost, without.entry.cost);
  EXPECT_EQ(with.entry.solver_iterations, without.entry.solver_iterations);
}

}  // namespace
}  // namespace tumblegrasp::planner
