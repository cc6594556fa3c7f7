#pragma once
// The default scenario and its models, loaded once per test program.
#include "tumblegrasp/planner/scenario.hpp"

namespace tumblegrasp::planner::test {

struct Fixture {
  Scenario sc = default_scenario();
  ScenarioModels models = load_models(sc);
};

inline Fixture& fixture() {
  static Fixture s;
  return s;
}

// The default scenario with a collision section (the pairs the default geometry allows everywhere
// and near the grasp, default margins) and its models, loaded once per test program.
struct CollisionFixture {
  Scenario sc;
  ScenarioModels models;
  CollisionFixture()
      : sc(scenario_from_bundle(fixture().sc.text + "collision: {allowed_pairs: [[iiwa_link_5, iiwa_link_7]], "
                                                    "allowed_near_grasp: [[gripper, adapter_ring]]}\n",
                                "collision_scenario.yaml", fixture().sc.files)),
        models(load_models(sc)) {}
};

inline const CollisionFixture& collision_fixture() {
  static const CollisionFixture s;
  return s;
}

}  // namespace tumblegrasp::planner::test
