#pragma once
// Internal to simulation/: the text of the JSON files the closed loop and the Monte Carlo write.
#include <ostream>
#include <string>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "tumblegrasp/simulation/closed_loop.hpp"

namespace tumblegrasp::simulation::detail {

using Json = nlohmann::ordered_json;  // members in the order they are set

/// The values of `v` as an array of numbers.
template <typename V>
Json list_json(const V& v) {
  Json a = Json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(double(v[i]));
  return a;
}

/// A breach as an object, null when joint == 0 (summary.json and monte_carlo.json).
Json breach_json(const JointLimitBreach& b);
/// The closest approach to the limits per phase: {"approach": .., "tracking": .., "rigidization": ..},
/// each {"joint", "margin_rad", "t"} or null when the phase was not reached.
Json margins_json(const RunOutcome& o);

/// `j` on one line with ", " and ": " between items; floating-point numbers as "%.9g" (the
/// files' 9 significant digits), NaN and infinities as null; strings escaped by nlohmann (invalid
/// UTF-8 replaced by U+FFFD).
std::string inline_text(const Json& j);

/// Writes the object `doc` one member per line (indented by 2), each value as inline_text()
/// except a non-empty array of objects, written one object per line (indented by 4); ends with
/// a line break.
void write_document(std::ostream& out, const Json& doc);

}  // namespace tumblegrasp::simulation::detail
