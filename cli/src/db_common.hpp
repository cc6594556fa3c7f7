// What the `tumblegrasp db` subcommands share (cmd_db.cpp, cmd_db_export.cpp).
#pragma once

#include <string>

#include "tumblegrasp/database/database.hpp"
#include "tumblegrasp/planner/scenario.hpp"

namespace tumblegrasp::cli {

/// number_text(v, kDigitsShort): "%.6g", "nan" for NaN.
std::string fmt(double v);

/// The scenario stored in a database, rebuilt and loaded (for poses and joint limits).
struct StoredScenario {
  planner::Scenario scenario;
  planner::ScenarioModels models;
};

/// Rebuilds the database's stored scenario; a Data error naming `path` if it cannot.
StoredScenario stored_scenario(const database::Metadata& m, const std::string& path);

/// `db export` (cmd_db_export.cpp).
struct ExportOptions {
  std::string file, output, format = "sqlite", indices, scenario;
  double rate = 20.0;
  bool every_pair = false;
};
int run_export(const ExportOptions& o);

}  // namespace tumblegrasp::cli
