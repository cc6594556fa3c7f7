#pragma once
// The planner issue's acceptance set of tumble states, as scripts/plan_keys.sh names them: the
// Target at rest, 1 and 2 deg/s about x, y, z of T and about (1,1,1) and (1,-2,0.5). Shared by the
// parameterized tests that plan it (test_plan_acceptance, test_plan_collision).
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <ostream>
#include <string>

namespace tumblegrasp::planner::test {

struct AcceptanceKey {
  const char* name;  // as scripts/plan_keys.sh names it
  double deg_per_s;
  Eigen::Vector3d axis;
  /// The Target's body rate at t = 0 (rad/s, in T).
  Eigen::Vector3d key() const {
    return deg_per_s == 0.0 ? Eigen::Vector3d::Zero() : Eigen::Vector3d(axis.normalized() * (deg_per_s * M_PI / 180.0));
  }
};
inline std::string acceptance_key_name(const testing::TestParamInfo<AcceptanceKey>& i) {
  return i.param.name;
}
inline void PrintTo(const AcceptanceKey& c, std::ostream* os) {
  *os << c.name;
}

inline auto acceptance_keys() {
  const Eigen::Vector3d X = Eigen::Vector3d::UnitX(), Y = Eigen::Vector3d::UnitY(), Z = Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d S1(1, 1, 1), S2(1, -2, 0.5);
  return testing::Values(AcceptanceKey{"rest", 0, X}, AcceptanceKey{"1deg_x", 1, X}, AcceptanceKey{"1deg_y", 1, Y},
                         AcceptanceKey{"1deg_z", 1, Z}, AcceptanceKey{"1deg_s111", 1, S1},
                         AcceptanceKey{"1deg_s1m21", 1, S2}, AcceptanceKey{"2deg_x", 2, X},
                         AcceptanceKey{"2deg_y", 2, Y}, AcceptanceKey{"2deg_z", 2, Z},
                         AcceptanceKey{"2deg_s111", 2, S1}, AcceptanceKey{"2deg_s1m21", 2, S2});
}

}  // namespace tumblegrasp::planner::test
