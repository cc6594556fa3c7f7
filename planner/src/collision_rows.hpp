#pragma once
// The NLPs' collision rows (approach and rigidization): one soft-minimum row per via point and pair
// group present (collision::soft_minimum), over the pairs a phase counts.
#include <vector>

#include "tumblegrasp/collision/collision.hpp"

namespace tumblegrasp::planner::detail {

// 1/m: sharpness of the soft minimum over a group's distances (collision::soft_minimum): at most
// log(2) / 200 = 3.5 mm below the true minimum when two pairs tie.
constexpr double kCollisionSharpness = 200.0;

// The groups (target, bus, self, in that order) with at least one pair for which keep(pair) holds.
template <class Keep>
std::vector<collision::PairGroup> present_groups(const collision::CollisionModel& cm, Keep keep) {
  std::vector<collision::PairGroup> out;
  for (collision::PairGroup g : {collision::PairGroup::Target, collision::PairGroup::Bus, collision::PairGroup::Self})
    for (const collision::CollisionPair& p : cm.pairs())
      if (p.group == g && keep(p)) {
        out.push_back(g);
        break;
      }
  return out;
}

// Per pair: counted (1) when it is in group g and keep(pair) holds.
template <class Keep>
std::vector<char> group_mask(const collision::CollisionModel& cm, collision::PairGroup g, Keep keep) {
  std::vector<char> m(cm.pairs().size(), 0);
  for (size_t i = 0; i < m.size(); ++i) m[i] = cm.pairs()[i].group == g && keep(cm.pairs()[i]);
  return m;
}

}  // namespace tumblegrasp::planner::detail
