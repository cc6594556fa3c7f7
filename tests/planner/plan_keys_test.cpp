// The default scenario planned end to end for the set of tumble states (label "slow"):
// 1 and 2 deg/s about x, y, z of T and about (1,1,1) and (1,-2,0.5) (rest: plan_test.cpp). Each
// entry must be usable with both NLPs at Solve_Succeeded and pass the outside re-check of the
// stored entry (E at the pre-grasp pose at t_f1 within 1 mm / 0.1 deg and at G at t_f2 within
// 2 cm / 1 deg, every joint limit, camera band and pixel bound at 10x the via-point density,
// recomputed from the dynamics, tests/common/entry_recheck.hpp); the multi-start record must name
// the start stored
// (2 deg/s about (1,-2,0.5) needs the second: the first approach ends where tracking drives joint 3
// past its velocity limit).
#include <gtest/gtest.h>

#include <cmath>
#include <ostream>

#include "../common/entry_recheck.hpp"
#include "../common/temp_dir.hpp"
#include "fixture.hpp"
#include "tumblegrasp/planner/approach.hpp"
#include "tumblegrasp/planner/plan.hpp"

namespace tumblegrasp::planner {
namespace {

struct Case {
  const char* name;
  double deg_per_s;
  Eigen::Vector3d axis;
};

std::string case_name(const testing::TestParamInfo<Case>& i) { return i.param.name; }
// Names the parameter in gtest's and ctest's listings instead of its bytes.
void PrintTo(const Case& c, std::ostream* os) { *os << c.name; }

class PlanKeys : public testing::TestWithParam<Case> {};

TEST_P(PlanKeys, EntryIsUsableMeetsThePreGraspPoseAndKeepsEveryLimit) {
  const auto& f = test::fixture();
  const Case& c = GetParam();
  const Eigen::Vector3d key = c.axis.normalized() * (c.deg_per_s * M_PI / 180.0);
  const PlanResult r = plan_entry(f.sc, f.models, key, 0);
  std::cout << c.name << ": " << synthesizer::to_string(r.entry.status) << ", approach "
            << r.approach.stats.iterations << " it " << r.approach.stats.wall_time_s << " s, rigidization "
            << r.rigidization.stats.iterations << " it " << r.rigidization.stats.wall_time_s << " s"
            << (r.failure.empty() ? "" : ", " + r.failure) << "\n";
  ASSERT_TRUE(synthesizer::is_usable(r.entry.status)) << r.failure;
  EXPECT_EQ(r.approach.stats.ipopt_status, 0) << r.approach.stats.ipopt_status_name;
  EXPECT_TRUE(r.rigidization.stats.succeeded()) << r.rigidization.stats.ipopt_status_name;
  // The outside re-check of the entry as stored (tests/common/entry_recheck.hpp) instead of the
  // planner's own flags, which plan_entry already requires of every usable entry.
  const tumblegrasp::test::TempDir dir("tumblegrasp-plan-keys");
  tumblegrasp::test::write_single_entry_database(dir.file("entry.db"), f.sc, r.entry);
  const auto check = tumblegrasp::test::recheck_stored_entry(dir.file("entry.db"), 0);
  EXPECT_TRUE(check.ok()) << c.name << ": " << check.summary();
  std::cout << c.name << ": outside re-check: " << check.summary() << "\n";
  const synthesizer::MultiStartStats& ms = r.entry.multistart;
  EXPECT_EQ(ms.feasible_starts, 1);
  EXPECT_GE(ms.best_start, 0);
  EXPECT_EQ(ms.starts, ms.best_start + 1);
  EXPECT_LE(ms.starts, f.sc.planner.starts);
  std::cout << c.name << ": stored start " << ms.best_start + 1 << " of " << f.sc.planner.starts << "\n";
}

const Eigen::Vector3d X = Eigen::Vector3d::UnitX(), Y = Eigen::Vector3d::UnitY(), Z = Eigen::Vector3d::UnitZ();
const Eigen::Vector3d S1(1, 1, 1), S2(1, -2, 0.5);

INSTANTIATE_TEST_SUITE_P(DefaultScenario, PlanKeys,
                         testing::Values(Case{"x1", 1, X}, Case{"y1", 1, Y}, Case{"z1", 1, Z}, Case{"skew1_1", 1, S1},
                                         Case{"skew2_1", 1, S2}, Case{"x2", 2, X}, Case{"y2", 2, Y}, Case{"z2", 2, Z},
                                         Case{"skew1_2", 2, S1}, Case{"skew2_2", 2, S2}),
                         case_name);

}  // namespace
}  // namespace tumblegrasp::planner
