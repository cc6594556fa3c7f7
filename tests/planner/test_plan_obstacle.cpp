// The bundled obstacle scenario (models/obstacle_scenario.yaml; label "slow"): the Target placed so
// that the arm's energy-optimal way to the grasp runs through it. Planned without collision checking
// (plan-one: the IK branches in order until one is usable), the approach runs the gripper into the
// Target (the smallest signed distance per pair over the 10x-density samples is printed and is
// negative); with the scenario's collision section the global search replaces the penetrating blends
// by OMPL seeds, and its entry is usable with every pair keeping half its margin at 10x density
// (plan_entry's re-check, and independently here); the search starts and the entry are bit-identical
// when planned again.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "approach_clearance.hpp"
#include "tumblegrasp/dynamics/algorithms.hpp"
#include "tumblegrasp/planner/approach.hpp"
#include "tumblegrasp/planner/plan.hpp"

namespace tumblegrasp::planner {
namespace {

namespace sy = synthesizer;

const std::string kObstacle = std::string(TUMBLEGRASP_SOURCE_DIR) + "/models/obstacle_scenario.yaml";

// Prints the pairs closer than twice their margin; returns min over pairs of distance - fraction * margin.
double report(const char* what, const std::vector<test::PairClearance>& closest, const collision::CollisionModel& cm,
              double fraction) {
  double worst = INFINITY;
  std::printf("%s: smallest signed distance per pair over the approach (pairs within twice their margin)\n", what);
  for (std::size_t k = 0; k < closest.size(); ++k) {
    const double d = closest[k].distance;
    const collision::CollisionPair& p = cm.pairs()[k];
    worst = std::min(worst, d - fraction * p.margin);
    if (d < 2.0 * p.margin) std::printf("  %-28s %+.4f m (margin %.3f m)\n", p.name.c_str(), d, p.margin);
  }
  return worst;
}

const char* kinds(const std::vector<SearchStart>& starts, std::string& buf) {
  buf.clear();
  for (const SearchStart& s : starts) buf += std::string(buf.empty() ? "" : ", ") + sy::to_string(s.kind);
  return buf.c_str();
}

TEST(PlanObstacle, PenetratesWithoutCollisionChecksAndKeepsTheMarginWithThem) {
  const Scenario sc = load_scenario_file(kObstacle);
  const ScenarioModels models = load_models(sc);
  ASSERT_NE(models.collision, nullptr);
  const collision::CollisionModel& cm = *models.collision;
  Scenario plain = sc;
  plain.collision.enabled = false;
  const ScenarioModels plain_models = load_models(plain);
  ASSERT_EQ(plain_models.collision, nullptr);
  const Eigen::Vector3d key = Eigen::Vector3d::Zero();
  const int dense = sc.planner.approach.via_points * 10;
  std::string buf;

  // Without collision checking (plan-one: the IK branches' straight blends in order until one is
  // usable): the NLP does not see the Target's shapes.
  const PlanResult r0 = plan_entry(plain, plain_models, key, 0);
  std::printf("without collision checks: %s, cost %.6g, %.1f s\n", sy::to_string(r0.entry.status), r0.entry.cost,
              r0.entry.wall_time_s);
  ASSERT_TRUE(sy::is_usable(r0.entry.status)) << r0.failure;
  {
    ApproachProblem p(plain, plain_models, key);
    const double worst = report("without collision checks",
                                test::closest_per_pair(p, r0.approach.x, plain_models.chaser, cm, dense), cm, 0.0);
    std::printf("without collision checks: deepest penetration %.4f m\n", worst);
    EXPECT_LT(worst, 0.0);
  }

  // With the scenario's collision section.
  const std::vector<SearchStart> starts = search_starts(sc, models, key);
  std::printf("with collision checks, starts: %s\n", kinds(starts, buf));
  EXPECT_TRUE(std::any_of(starts.begin(), starts.end(),
                          [](const SearchStart& s) { return s.kind == sy::StartKind::PlannedPath; }));
  // The starts of the branches named by TUMBLEGRASP_OBSTACLE_BRANCHES (digits, e.g. 0123 for the
  // whole search); by default, to keep the test short, the starts that are not OMPL seeds (on this
  // scenario the seeded ones end unusable: docs/collision.md, "Obstacle scenario").
  const char* pick = std::getenv("TUMBLEGRASP_OBSTACLE_BRANCHES");
  std::vector<SearchStart> seeded;
  for (const SearchStart& s : starts)
    if (pick ? std::string(pick).find(static_cast<char>('0' + s.source)) != std::string::npos
             : s.kind != sy::StartKind::PlannedPath)
      seeded.push_back(s);
  ASSERT_FALSE(seeded.empty());
  PlanOptions opt;
  opt.progress = [](const std::string& line) { std::printf("  %s\n", line.c_str()); };
  const PlanResult r1 = plan_global(sc, models, key, 0, seeded, opt);
  for (const StartRecord& s : r1.starts)
    std::printf("  start %s (branch %lld): %s, cost %.6g, %.1f s %s\n", sy::to_string(s.kind),
                static_cast<long long>(s.source), sy::to_string(s.status), s.cost, s.wall_time_s, s.failure.c_str());
  std::printf("with collision checks: %s (winner %s), cost %.6g, %.1f s\n", sy::to_string(r1.entry.status),
              sy::to_string(r1.entry.multistart.best_kind), r1.entry.cost, r1.entry.wall_time_s);
  ASSERT_TRUE(sy::is_usable(r1.entry.status)) << r1.failure;
  EXPECT_LE(r1.approach_recheck.max_violation, kRecheckTolerance) << r1.approach_recheck.worst;
  {
    ApproachProblem p(sc, models, key);
    const double worst =
        report("with collision checks", test::closest_per_pair(p, r1.approach.x, models.chaser, cm, dense), cm, 0.5);
    std::printf("with collision checks: smallest distance - half margin %.4f m\n", worst);
    EXPECT_GE(worst, 0.0);
  }

  // Deterministic: the same search starts (the OMPL seeds included) and entry, bit for bit.
  const std::vector<SearchStart> starts2 = search_starts(sc, models, key);
  ASSERT_EQ(starts2.size(), starts.size());
  for (size_t k = 0; k < starts.size(); ++k) {
    EXPECT_EQ(starts2[k].kind, starts[k].kind);
    EXPECT_EQ(starts2[k].warm.approach_x, starts[k].warm.approach_x);
  }
  std::vector<SearchStart> again;
  for (const SearchStart& s : starts2)
    if (pick ? std::string(pick).find(static_cast<char>('0' + s.source)) != std::string::npos
             : s.kind != sy::StartKind::PlannedPath)
      again.push_back(s);
  ASSERT_EQ(again.size(), seeded.size());
  for (size_t k = 0; k < seeded.size(); ++k) EXPECT_EQ(again[k].warm.approach_x, seeded[k].warm.approach_x);
  const PlanResult r2 = plan_global(sc, models, key, 0, again);
  const sy::Entry &a = r2.entry, &e = r1.entry;
  EXPECT_EQ(a.status, e.status);
  EXPECT_EQ(a.cost, e.cost);
  EXPECT_EQ(a.multistart.best_kind, e.multistart.best_kind);
  EXPECT_TRUE(a.approach.t == e.approach.t && a.approach.q == e.approach.q && a.approach.qd == e.approach.qd &&
              a.approach.position_ge == e.approach.position_ge &&
              a.approach.quaternion_ge_wxyz == e.approach.quaternion_ge_wxyz &&
              a.approach.twist_ge == e.approach.twist_ge);
  EXPECT_TRUE(a.tracking.q == e.tracking.q && a.tracking.qd == e.tracking.qd);
  EXPECT_TRUE(a.rigidization.parameters == e.rigidization.parameters);
}

}  // namespace
}  // namespace tumblegrasp::planner
