#pragma once
// Each subcommand lives in its own cmd_<name>.cpp and registers itself through one function here.
#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <vector>

#include "tumblegrasp/core/error.hpp"

namespace tumblegrasp::cli {

struct Command {
  CLI::App* app = nullptr;
  std::function<int()> run;  ///< returns the process exit code; may throw tumblegrasp::Error
};

Command add_model_command(CLI::App& parent);
Command add_db_command(CLI::App& parent);        ///< db info|validate|merge|export|diff (cmd_db.cpp)
Command add_lookup_command(CLI::App& parent);    ///< lookup (cmd_lookup.cpp)
Command add_plan_one_command(CLI::App& parent);  ///< plan-one (cmd_plan_one.cpp)
Command add_simulate_command(CLI::App& parent);  ///< simulate (cmd_simulate.cpp)
Command add_generate_command(CLI::App& parent);  ///< generate (cmd_generate.cpp)

/// db coverage (cmd_db_grid.cpp): exit 0 when no in-range node is missing, 2 otherwise.
int run_coverage(const std::string& file, bool as_json);
/// db neighbours (cmd_db_grid.cpp): exit 1 when a node improves by more than `tolerance`.
int run_neighbours(const std::string& file, int jobs, double tolerance, bool as_json);

/// This machine's host name (recorded in entries as a run statistic), empty if unknown.
std::string host_name();

/// Parses "a,b,c" into numbers; throws Error(Usage) naming the option on bad input or wrong count
/// (`expected` < 0 accepts any count).
std::vector<double> parse_number_list(const std::string& text, const std::string& option, int expected);

}  // namespace tumblegrasp::cli
