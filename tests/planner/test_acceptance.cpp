// The planner-speed issue's acceptance set against what the planner stored before it (label "slow"):
// every key of the set (rest, 1 and 2 deg/s about x, y, z, (1,1,1), (1,-2,0.5)) plans Optimal on the
// default scenario (collision rows on), except a key the data file records unusable with its reason
// (then every start whose approach converged must fail with that reason); its entry's cost is
// within 1e-6 relative of, or lower than, the cost recorded from the earlier code
// (tests/planner/data/acceptance_costs.txt, which says how it was made) and within 1e-5 of the
// integrals computed apart from the NLPs (independent_cost.hpp), and the joint motion is smooth
// through the tracking phase: joint rates continuous across t_f1 and across the end of homing, joint
// accelerations bounded; the stored entry passes the outside re-check
// (tests/common/entry_recheck.hpp), every checked pair keeps half its margin over the approach at
// 10x the via points (an independent pass over every pair) and through tracking, and its
// multi-start record names the start stored.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "../common/entry_recheck.hpp"
#include "../common/temp_dir.hpp"
#include "acceptance_keys.hpp"
#include "approach_clearance.hpp"
#include "fixture.hpp"
#include "independent_cost.hpp"
#include "tumblegrasp/planner/approach.hpp"
#include "tumblegrasp/planner/plan.hpp"

namespace tumblegrasp::planner {
namespace {

// One line of tests/planner/data/acceptance_costs.txt: the cost recorded and the largest ratio
// allowed (1 + 1e-6 unless the file states a measured exception), or, for a key recorded as
// "unusable WHAT", the words every start's failure must contain.
struct Recorded {
  double cost = NAN;
  double allowed = 1.0 + 1e-6;
  std::string unusable;     // empty: the key must plan
  bool acceptable = false;  // "acceptable": an entry status Acceptable is allowed (else Optimal)
  double max_qdd = NAN;     // "max_qdd=A": the bound on |qdd| in tracking (rad/s^2) for this key
  bool repaired = false;    // "repaired": the entry's start was repaired (PlanResult::tracking_repaired)
};

std::map<std::string, Recorded> recorded_costs() {
  std::ifstream in(std::string(TUMBLEGRASP_SOURCE_DIR) + "/tests/planner/data/acceptance_costs.txt");
  EXPECT_TRUE(in.good()) << "tests/planner/data/acceptance_costs.txt missing";
  std::map<std::string, Recorded> costs;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream s(line);
    std::string name, second;
    s >> name >> second;
    Recorded r;
    if (second == "unusable") {
      std::getline(s >> std::ws, r.unusable);
    } else {
      r.cost = std::stod(second);
      std::string word;
      while (s >> word) {
        if (word == "acceptable")
          r.acceptable = true;
        else if (word == "repaired")
          r.repaired = true;
        else if (word.rfind("max_qdd=", 0) == 0)
          r.max_qdd = std::stod(word.substr(8));
        else
          r.allowed = std::stod(word);
      }
    }
    costs[name] = r;
  }
  return costs;
}

// Bound on |qdd| through tracking (rad/s^2). The homing hand-over stays near 1 rad/s^2; the largest
// accelerations (13.5 rad/s^2 at 2 deg/s about y, 19.7 at 2 deg/s about (1,-2,0.5), in the dwell
// before the grasp) are where the saturation in the null space switches a joint onto its rate bound
// (10 1/s times its distance to a limit): the rates stay continuous, their slope does not.
constexpr double kMaxTrackingAcceleration = 25.0;

// The closest approach per group over the approach at 10x the via points, every pair (no soft
// minimum), against half its margin; printed per group.
void expect_approach_keeps_half_the_margins(const Scenario& sc, const ScenarioModels& m, const Eigen::Vector3d& key,
                                            const Eigen::VectorXd& x, const char* name) {
  ASSERT_NE(m.collision, nullptr) << "the default scenario has no collision section";
  const collision::CollisionModel& cm = *m.collision;
  const std::vector<test::PairClearance> pairs =
      test::closest_per_pair(ApproachProblem(sc, m, key), x, m.chaser, cm, sc.planner.approach.via_points * 10);
  double closest[3] = {INFINITY, INFINITY, INFINITY};
  std::string which[3];
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    const int grp = static_cast<int>(cm.pairs()[k].group);
    const double excess = pairs[k].distance - 0.5 * cm.pairs()[k].margin;
    EXPECT_GE(excess, 0.0) << name << ": " << cm.pairs()[k].name << " at t = " << pairs[k].t;
    if (excess < closest[grp]) {
      closest[grp] = excess;
      which[grp] = cm.pairs()[k].name + " at t = " + std::to_string(pairs[k].t) + " s";
    }
  }
  for (int grp = 0; grp < 3; ++grp)
    std::printf("%s: approach, closest %s pair: distance - half margin %.4f m (%s)\n", name,
                collision::group_name(static_cast<collision::PairGroup>(grp)), closest[grp], which[grp].c_str());
}

class Acceptance : public testing::TestWithParam<test::AcceptanceKey> {};

TEST_P(Acceptance, PlansOptimalNoDearerThanBeforeAndSmoothThroughTracking) {
  const auto& f = test::fixture();
  const test::AcceptanceKey& c = GetParam();
  static const std::map<std::string, Recorded> before = recorded_costs();
  ASSERT_TRUE(before.count(c.name)) << c.name << " not in acceptance_costs.txt";
  const Eigen::Vector3d key = c.key();
  const PlanResult r = plan_entry(f.sc, f.models, key, 0);
  const Recorded& rec = before.at(c.name);
  if (!rec.unusable.empty()) {
    // A key the file records as unusable from these starts, with the reason: every start whose
    // approach converged must still fail with it (a change that plans the key fails here, and the
    // file is re-recorded), and at least one start must get that far.
    EXPECT_FALSE(synthesizer::is_usable(r.entry.status)) << c.name << " now plans: re-record it";
    EXPECT_EQ(static_cast<int>(r.starts.size()), f.sc.planner.starts) << r.failure;
    int converged = 0;
    for (const StartRecord& st : r.starts) {
      std::printf("%s: start (%s): %s\n", c.name, synthesizer::to_string(st.kind), st.failure.c_str());
      if (st.failure_record.phase == synthesizer::FailurePhase::Approach) continue;  // its NLP did not converge
      ++converged;
      EXPECT_NE(st.failure.find(rec.unusable), std::string::npos)
          << c.name << ": '" << st.failure << "' lacks '" << rec.unusable << "'";
    }
    EXPECT_GE(converged, 1) << r.failure;
    return;
  }
  if (rec.acceptable)
    ASSERT_TRUE(synthesizer::is_usable(r.entry.status)) << r.failure;
  else
    ASSERT_EQ(r.entry.status, synthesizer::EntryStatus::Optimal) << r.failure;
  EXPECT_EQ(r.tracking_repaired, rec.repaired) << c.name << ": the tracking repair ran or did not, unlike the record";
  const double old_cost = rec.cost, allowed = rec.allowed;
  std::printf("%s: cost %.9g (before %.9g, ratio %.6f), approach %d it %.2f s, rigidization %d it %.2f s, start %d\n",
              c.name, r.entry.cost, old_cost, r.entry.cost / old_cost, r.approach.stats.iterations,
              r.approach.stats.wall_time_s, r.rigidization.stats.iterations, r.rigidization.stats.wall_time_s,
              r.entry.multistart.best_start + 1);
  EXPECT_LE(r.entry.cost, old_cost * allowed) << c.name;
  // The stored cost against the integrals computed apart from the NLPs (independent_cost.hpp).
  {
    const ApproachProblem ap(f.sc, f.models, key);
    const RigidizationProblem rp(f.sc, f.models, rigidization_start(r.tracking.final_state));
    const test::IndependentCost ia = test::approach_cost(ap, r.approach.x, f.models.chaser);
    const test::IndependentCost ir =
        test::rigidization_cost(rp, r.rigidization.x, f.sc.planner.rigidization.acceleration_weight);
    std::printf("%s: independent cost %.9g (approach %.9g, rigidization %.9g), relative difference %.2g\n", c.name,
                ia.cost + ir.cost, ia.cost, ir.cost, std::abs(ia.cost + ir.cost - r.entry.cost) / r.entry.cost);
    EXPECT_NEAR(ia.cost + ir.cost, r.entry.cost, 1e-5 * r.entry.cost) << c.name;
    EXPECT_LT(std::max(ia.torque_difference, ir.torque_difference), 1e-9) << c.name;
  }
  EXPECT_EQ(r.approach.stats.solver_status, 0) << r.approach.stats.ipopt_status_name;
  EXPECT_TRUE(r.rigidization.stats.succeeded()) << r.rigidization.stats.ipopt_status_name;

  // The outside re-check of the entry as stored (tests/common/entry_recheck.hpp) instead of the
  // planner's own flags, which plan_entry already requires of every usable entry: E at the
  // pre-grasp pose at t_f1 within 1 mm / 0.1 deg and at G at t_f2 within 2 cm / 1 deg, every joint
  // limit, camera band and pixel bound at 10x the via-point density, recomputed from the dynamics.
  const tumblegrasp::test::TempDir dir("tumblegrasp-acceptance");
  tumblegrasp::test::write_single_entry_database(dir.file("entry.db"), f.sc, r.entry);
  const auto check = tumblegrasp::test::recheck_stored_entry(dir.file("entry.db"), 0);
  EXPECT_TRUE(check.ok()) << c.name << ": " << check.summary();
  std::printf("%s: outside re-check: %s\n", c.name, check.summary().c_str());
  expect_approach_keeps_half_the_margins(f.sc, f.models, key, r.approach.x, c.name);
  EXPECT_GE(r.tracking.closest_pair.distance, r.tracking.closest_pair.bound) << r.tracking.closest_pair.pair;
  std::printf("%s: tracking, closest pair %s %.4f m at t = %.2f s\n", c.name, r.tracking.closest_pair.pair.c_str(),
              r.tracking.closest_pair.distance, r.tracking.closest_pair.time);
  // The multi-start record names the start stored (2 deg/s about (1,-2,0.5) needs the fourth: the
  // earlier approaches end where tracking drives a joint past its velocity limit).
  const synthesizer::MultiStartStats& ms = r.entry.multistart;
  EXPECT_EQ(ms.feasible_starts, 1);
  EXPECT_GE(ms.best_start, 0);
  EXPECT_EQ(ms.starts, ms.best_start + 1);
  EXPECT_LE(ms.starts, f.sc.planner.starts);

  // Joint rates across t_f1: the approach's last stored sample against tracking's first.
  const TrackingResult& tr = r.tracking;
  const Eigen::MatrixXd& qa = r.entry.approach.qd;
  ASSERT_GT(qa.cols(), 0);
  EXPECT_NEAR(r.entry.approach.t[qa.cols() - 1], f.sc.t_approach, 1e-12);
  const double jump_f1 = (qa.col(qa.cols() - 1) - tr.qd.col(0)).cwiseAbs().maxCoeff();
  // Across the end of homing: the doubled node's two samples (1 us apart).
  const double ts = f.sc.t_approach + f.sc.planner.homing_duration;
  Eigen::Index k = -1;
  for (Eigen::Index i = 0; i + 1 < tr.times.size(); ++i)
    if (std::abs(tr.times[i] - ts) < 1e-12) k = i;
  ASSERT_GE(k, 0);
  const double jump_h = (tr.qd.col(k + 1) - tr.qd.col(k)).cwiseAbs().maxCoeff();
  // Accelerations: differences of the rates between samples at least 1 ms apart.
  double acc = 0.0;
  for (Eigen::Index i = 0; i + 1 < tr.times.size(); ++i) {
    const double dt = tr.times[i + 1] - tr.times[i];
    if (dt < 1e-3) continue;
    acc = std::max(acc, ((tr.qd.col(i + 1) - tr.qd.col(i)) / dt).cwiseAbs().maxCoeff());
  }
  std::printf(
      "%s: joint-rate jump at t_f1 %.3g rad/s, at the end of homing %.3g rad/s, max |qdd| in tracking %.3g rad/s^2\n",
      c.name, jump_f1, jump_h, acc);
  EXPECT_LE(jump_f1, 1e-6);
  EXPECT_LE(jump_h, 1e-6);
  EXPECT_LE(acc, std::isnan(rec.max_qdd) ? kMaxTrackingAcceleration : rec.max_qdd);
}

INSTANTIATE_TEST_SUITE_P(DefaultScenario, Acceptance, test::acceptance_keys(), test::acceptance_key_name);

}  // namespace
}  // namespace tumblegrasp::planner
