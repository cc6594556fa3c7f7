// The acceptance set planned with collision checking on (label "slow"): the collision section the
// default scenario's comments give (models/default_scenario.yaml), every key usable, its 10x
// re-checks and the tracking checks holding every checked pair to half its margin, and the closest
// approach per group printed (README "Collision avoidance").
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "acceptance_keys.hpp"
#include "fixture.hpp"
#include "tumblegrasp/dynamics/algorithms.hpp"
#include "tumblegrasp/planner/approach.hpp"
#include "tumblegrasp/planner/plan.hpp"

namespace tumblegrasp::planner {
namespace {

using test::fixture;

// The section of models/default_scenario.yaml's comments (lines starting "#   "), appended.
Scenario collision_scenario() {
  const auto& f = fixture();
  std::string section;
  std::size_t pos = 0;
  while (pos < f.sc.text.size()) {
    const std::size_t end = std::min(f.sc.text.find('\n', pos), f.sc.text.size());
    const std::string line = f.sc.text.substr(pos, end - pos);
    if (line.rfind("#   ", 0) == 0) section += line.substr(4) + "\n";
    pos = end + 1;
  }
  EXPECT_EQ(section.rfind("collision:", 0), 0u) << "the default scenario's comments give no collision section";
  return scenario_from_bundle(f.sc.text + section, "collision_scenario.yaml", f.sc.files);
}

class PlanCollision : public testing::TestWithParam<test::AcceptanceKey> {};

TEST_P(PlanCollision, UsableAndKeepsTheMargins) {
  static const Scenario sc = collision_scenario();
  static const ScenarioModels m = load_models(sc);
  ASSERT_NE(m.collision, nullptr);
  const test::AcceptanceKey& c = GetParam();
  const Eigen::Vector3d key = c.key();
  const PlanResult r = plan_entry(sc, m, key, 0);
  std::printf("%s: %s, approach %d it %.1f s, rigidization %d it, start %d; failure '%s'\n", c.name,
              synthesizer::to_string(r.entry.status), r.approach.stats.iterations, r.approach.stats.wall_time_s,
              r.rigidization.stats.iterations, r.entry.multistart.best_start + 1, r.failure.c_str());
  ASSERT_TRUE(synthesizer::is_usable(r.entry.status)) << r.failure;
  EXPECT_LE(r.approach_recheck.max_violation, 0.0) << r.approach_recheck.worst;
  EXPECT_LE(r.rigidization_recheck.max_violation, 0.0) << r.rigidization_recheck.worst;
  EXPECT_EQ(r.tracking.status, TrackingStatus::Ok);
  EXPECT_GE(r.tracking.closest_pair.distance, r.tracking.closest_pair.bound) << r.tracking.closest_pair.pair;

  // The closest approach per group over the approach at 10x the via points, against the margins
  // (an independent pass over the samples: every pair, no soft minimum).
  ApproachProblem approach(sc, m, key);
  const int dense = sc.planner.approach.via_points * 10;
  std::vector<double> times;
  for (int i = 0; i <= dense; ++i) times.push_back(approach.duration() * i / dense);
  const collision::CollisionModel& cm = *m.collision;
  collision::CollisionData cd(cm);
  dynamics::Data fk(m.chaser);
  double closest[3] = {INFINITY, INFINITY, INFINITY};
  std::string which[3];
  for (const ApproachSample& s : approach.sample(r.approach.x, times)) {
    dynamics::forward_kinematics(m.chaser, fk, dynamics::SE3::Identity(), s.q);
    collision::compute_distances(cm, cd, fk, s.H_IB, s.H_IT, false);
    for (size_t k = 0; k < cm.pairs().size(); ++k) {
      const int grp = static_cast<int>(cm.pairs()[k].group);
      const double excess = cd.pairs[k].distance - 0.5 * cm.pairs()[k].margin;
      EXPECT_GE(excess, 0.0) << cm.pairs()[k].name << " at t = " << s.t;
      if (excess < closest[grp]) {
        closest[grp] = excess;
        which[grp] = cm.pairs()[k].name + " at t = " + std::to_string(s.t) + " s";
      }
    }
  }
  for (int grp = 0; grp < 3; ++grp)
    std::printf("  approach, closest %s pair: distance - half margin %.4f m (%s)\n",
                collision::group_name(static_cast<collision::PairGroup>(grp)), closest[grp], which[grp].c_str());
  std::printf("  tracking, closest pair %s %.4f m at t = %.2f s\n", r.tracking.closest_pair.pair.c_str(),
              r.tracking.closest_pair.distance, r.tracking.closest_pair.time);
}

INSTANTIATE_TEST_SUITE_P(AcceptanceSet, PlanCollision, test::acceptance_keys(), test::acceptance_key_name);

}  // namespace
}  // namespace tumblegrasp::planner
