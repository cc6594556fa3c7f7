// The global search's stall rule (planner/src/stall_rule.hpp) on made-up infeasibility trails: a
// converging trail never fires, a plateau above the floor fires after exactly the window, a plateau
// below the floor, a trail that halves within every window or falls steadily after a climb does
// not, and a window of 0 is off.
#include <gtest/gtest.h>

#include <cmath>

#include "stall_rule.hpp"

namespace tumblegrasp::planner::detail {
namespace {

constexpr double kFloor = GlobalSearchSettings::kStallInfeasibility;

// The first iteration (0-based) at which the rule fires on trail(k), k < n, or -1.
template <typename Trail>
int first_fire(int window, int n, Trail trail) {
  StallRule rule(window);
  for (int k = 0; k < n; ++k)
    if (rule.stalled(trail(k))) return k;
  return -1;
}

TEST(StallRule, AConvergingTrailNeverFires) {
  // Ipopt's typical start: infeasibility falling by a third per iteration to 1e-12.
  EXPECT_EQ(first_fire(50, 400, [](int k) { return std::max(1.0 * std::pow(0.67, k), 1e-12); }), -1);
  // A feasible point working on optimality: infeasibility flat far below the floor.
  EXPECT_EQ(first_fire(50, 400, [](int) { return 1e-9; }), -1);
  EXPECT_EQ(first_fire(50, 400, [](int) { return 0.1 * kFloor; }), -1);
}

TEST(StallRule, APlateauAboveTheFloorFiresAfterTheWindow) {
  // Falls to 0.05 by iteration 10, then stays: the last W values reach no lower than half of the
  // best before them once the window holds plateau values only (iteration 10 + W).
  const auto trail = [](int k) { return k < 10 ? 1.0 - 0.095 * k : 0.05; };
  EXPECT_EQ(first_fire(50, 400, trail), 60);
  EXPECT_EQ(first_fire(20, 400, trail), 30);
  // A plateau that wobbles within a factor 2 of its best counts as one.
  EXPECT_EQ(first_fire(50, 400, [](int k) { return k < 10 ? 1.0 : (k % 2 ? 0.03 : 0.05); }), 60);
}

TEST(StallRule, ATrailThatHalvesInEveryWindowDoesNotFire) {
  // Slow but steady: a factor 2 every 40 iterations, from 1 to below the floor.
  EXPECT_EQ(first_fire(50, 400, [](int k) { return std::pow(0.5, k / 40.0); }), -1);
}

TEST(StallRule, ASteadyFallAfterAClimbFromANearlyFeasibleStartDoesNotFire) {
  // 0.02 at the start point, a climb to 5 within 10 iterations, then a fall by a factor 2 every 8
  // iterations to below the floor: no value of the fall reaches half the start point's before
  // iteration 60, but the start point is not the solve's progress.
  const auto trail = [](int k) { return k == 0 ? 0.02 : k <= 10 ? 0.5 * k : 5.0 * std::pow(0.5, (k - 10) / 8.0); };
  EXPECT_EQ(first_fire(50, 400, trail), -1);
  // A solve that falls by half every 30 iterations after such a climb is stalled once a window of
  // 50 holds no value below half of the best before it (here the best of the climb, 0.5).
  const auto slow = [](int k) { return k == 0 ? 0.02 : k <= 10 ? 0.5 * k : 5.0 * std::pow(0.5, (k - 10) / 30.0); };
  EXPECT_EQ(first_fire(50, 400, slow), 51);
}

TEST(StallRule, WindowZeroIsOff) {
  EXPECT_EQ(first_fire(0, 400, [](int) { return 1.0; }), -1);
  EXPECT_EQ(first_fire(-3, 400, [](int) { return 1.0; }), -1);
}

}  // namespace
}  // namespace tumblegrasp::planner::detail
