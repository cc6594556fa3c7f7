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

}  // namespace tumblegrasp::planner::test
