#pragma once
// The default scenario without its collision section (which is the default scenario file's last,
// "collision:" to the end), for the tests whose synthetic entries or rows-free NLPs must not meet
// collision shapes. Header-only; throws std::runtime_error if the default text has no such section.
#include <stdexcept>
#include <string>

#include "tumblegrasp/planner/scenario.hpp"

namespace tumblegrasp::test {

/// `text` without its collision section; unchanged if it has none.
inline std::string without_collision(const std::string& text) {
  const std::size_t at = text.find("\ncollision:");
  return at == std::string::npos ? text : text.substr(0, at + 1);
}

/// The default scenario without its collision section (source "rows_free_scenario.yaml").
inline planner::Scenario rows_free_default_scenario() {
  const planner::Scenario sc = planner::default_scenario();
  const std::string text = without_collision(sc.text);
  if (text == sc.text)
    throw std::runtime_error("rows_free_scenario.hpp: the default scenario has no collision section");
  return planner::scenario_from_bundle(text, "rows_free_scenario.yaml", sc.files);
}

}  // namespace tumblegrasp::test
