#pragma once
// The default scenario (the flight configuration: collision rows on, 8 deg kept from the joint limits)
// and its models, and the scenario of the unit tests (below), each loaded once per test program.
#include <stdexcept>
#include <string>
#include <utility>

#include "../common/rows_free_scenario.hpp"
#include "tumblegrasp/planner/scenario.hpp"

namespace tumblegrasp::planner::test {

struct Fixture {
  Scenario sc;
  ScenarioModels models;
  explicit Fixture(Scenario s = default_scenario()) : sc(std::move(s)), models(load_models(sc)) {}
};

inline Fixture& fixture() {
  static Fixture s;
  return s;
}

// text with 2 deg kept from the joint limits instead of the default's 8; throws if the line is not there.
inline std::string with_two_degree_margin(std::string text) {
  const std::string from = "position_margin_deg: 8.0", to = "position_margin_deg: 2.0";
  const std::size_t at = text.find(from);
  if (at == std::string::npos) throw std::runtime_error("fixture.hpp: the default scenario has no '" + from + "'");
  return text.replace(at, from.size(), to);
}

// The default scenario as it was before it became the flight configuration: no collision section and
// 2 deg kept from the joint limits. The tests of the NLPs' evaluation and derivatives, the tracking law,
// the workspaces and the failure records were written against it (their random and hand-picked states
// lie within its bounds, and they compare the rows-free NLPs with the default's).
inline Fixture& mechanics_fixture() {
  static Fixture s(scenario_from_bundle(with_two_degree_margin(tumblegrasp::test::without_collision(fixture().sc.text)),
                                        "mechanics_scenario.yaml", fixture().sc.files));
  return s;
}

}  // namespace tumblegrasp::planner::test
