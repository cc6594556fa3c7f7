// The rest key planned with collision checking on (label "slow"): the entry is usable, its 10x
// re-checks hold every checked pair to half its margin, and the cost of the collision rows per NLP
// evaluation is measured against the rest of the evaluation.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>

#include "fixture.hpp"
#include "tumblegrasp/dynamics/algorithms.hpp"
#include "tumblegrasp/planner/approach.hpp"
#include "tumblegrasp/planner/plan.hpp"

namespace tumblegrasp::planner {
namespace {

using test::fixture;

// The wrist's coarse cylinders of links 5 and 7 overlap at the ready pose; the gripper closes on the
// ring (docs/collision.md).
constexpr const char* kSection =
    "collision: {allowed_pairs: [[iiwa_link_5, iiwa_link_7]], allowed_near_grasp: [[gripper, adapter_ring]]}\n";

double evaluation_ms(ApproachProblem& p, const Eigen::VectorXd& x, int count) {
  double f;
  Eigen::VectorXd g, grad, jac;
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < count; ++i) p.evaluate(x, true, f, g, &grad, &jac);
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count() / count;
}

TEST(PlanCollision, RestKeyIsUsableAndKeepsTheMargins) {
  const auto& f = fixture();
  const Scenario sc = scenario_from_bundle(f.sc.text + kSection, "collision_scenario.yaml", f.sc.files);
  const ScenarioModels m = load_models(sc);
  ASSERT_NE(m.collision, nullptr);
  const Eigen::Vector3d key = Eigen::Vector3d::Zero();

  ApproachProblem plain(f.sc, f.models, key), checked(sc, m, key);
  const Eigen::VectorXd x0 = plain.initial_guess();
  const double t_plain = evaluation_ms(plain, x0, 20), t_checked = evaluation_ms(checked, x0, 20);
  std::printf("approach evaluation with derivatives: %.2f ms without, %.2f ms with the collision rows (%d -> %d rows)\n",
              t_plain, t_checked, plain.num_constraints(), checked.num_constraints());

  const auto t0 = std::chrono::steady_clock::now();
  const PlanResult r = plan_entry(sc, m, key, 0);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("plan_entry with collision checks: %s in %.1f s, approach %d iterations, rigidization %d; failure '%s'\n",
              synthesizer::to_string(r.entry.status), wall, r.approach.stats.iterations,
              r.rigidization.stats.iterations, r.failure.c_str());
  ASSERT_TRUE(synthesizer::is_usable(r.entry.status)) << r.failure;
  EXPECT_LE(r.approach_recheck.max_violation, 0.0) << r.approach_recheck.worst;
  EXPECT_LE(r.rigidization_recheck.max_violation, 0.0) << r.rigidization_recheck.worst;

  // The closest approach per group over the approach at 10x the via points, against the margins.
  const int dense = sc.planner.approach.via_points * 10;
  std::vector<double> times;
  for (int i = 0; i <= dense; ++i) times.push_back(checked.duration() * i / dense);
  const collision::CollisionModel& cm = *m.collision;
  collision::CollisionData cd(cm);
  dynamics::Data fk(m.chaser);
  double closest[3] = {INFINITY, INFINITY, INFINITY};
  std::string which[3];
  for (const ApproachSample& s : checked.sample(r.approach.x, times)) {
    dynamics::forward_kinematics(m.chaser, fk, dynamics::SE3::Identity(), s.q);
    collision::compute_distances(cm, cd, fk, s.H_IB, s.H_IT, false);
    for (size_t k = 0; k < cm.pairs().size(); ++k) {
      const int grp = static_cast<int>(cm.pairs()[k].group);
      if (cd.pairs[k].distance - cm.pairs()[k].margin < closest[grp]) {
        closest[grp] = cd.pairs[k].distance - cm.pairs()[k].margin;
        which[grp] = cm.pairs()[k].name + " at t = " + std::to_string(s.t) + " s";
      }
    }
  }
  for (int grp = 0; grp < 3; ++grp)
    std::printf("approach, closest %s pair: distance - margin %.4f m (%s)\n",
                collision::group_name(static_cast<collision::PairGroup>(grp)), closest[grp], which[grp].c_str());
}

}  // namespace
}  // namespace tumblegrasp::planner
