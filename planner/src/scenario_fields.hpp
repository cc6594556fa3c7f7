#pragma once
// The scenario's field readers (private to the planner): a YAML document that the scenario schema
// accepted, read into a Scenario section by section with the checks the schema cannot express.

#include <yaml-cpp/yaml.h>

#include <string>

#include "tumblegrasp/planner/scenario.hpp"

namespace tumblegrasp::planner::detail {

/// The Scenario of `root` (already checked against the schema), its model files fetched with
/// `resolve`; `text` is stored as Scenario::text, `source` names the text in errors. Throws Error
/// naming the source and the field, or YAML::Exception from a field of a kind the schema let through.
Scenario scenario_from_yaml(YAML::Node& root, const std::string& text, const std::string& source,
                            const FileResolver& resolve);

}  // namespace tumblegrasp::planner::detail
