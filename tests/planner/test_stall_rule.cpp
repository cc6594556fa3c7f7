// The global search's stall rule (planner/src/stall_rule.hpp) on made-up infeasibility trails: a
// converging trail never fires, a plateau above the floor fires after exactly the window, a plateau
// below the floor or a trail that halves within every window does not, and a window of 0 is off.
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

TEST(StallRule, WindowZeroIsOff) {
  EXPECT_EQ(first_fire(0, 400, [](int) { return 1.0; }), -1);
  EXPECT_EQ(first_fire(-3, 400, [](int) { return 1.0; }), -1);
}

}  // namespace
}  // namespace tumblegrasp::planner::detail
