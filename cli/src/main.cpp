// tumblegrasp: the command-line front end (`tumblegrasp --version`: version, git revision, database
// schema). Exit codes follow sysexits.h (64 usage, 65 bad data, 66 no input, 74 I/O error, 75
// another process holds the database's writer lock, 78 bad config); see each subcommand for its
// success codes.
#include <unistd.h>

#include <cstdlib>
#include <iostream>
#include <sstream>

#include "commands.hpp"
#include "tumblegrasp/database/metadata.hpp"
#include "tumblegrasp/database/write_target.hpp"

namespace tumblegrasp::cli {

// Defined in the source generated at build time (cli/version/version.cpp.in).
const char* project_version();  // CMake's project version
const char* git_revision();     // 12 hex digits, "-dirty" appended for local changes, or "unknown"

namespace {

// What `tumblegrasp --version` prints: three lines, "tumblegrasp X.Y.Z", "git revision R",
// "database schema N (reads M to N)".
std::string version_text() {
  return std::string("tumblegrasp ") + project_version() + "\ngit revision " + git_revision() + "\ndatabase schema " +
         std::to_string(database::kSchemaVersion) + " (reads " + std::to_string(database::kOldestSchemaVersion) +
         " to " + std::to_string(database::kSchemaVersion) + ")";
}

}  // namespace

std::string host_name() {
  char buf[256] = {};
  if (::gethostname(buf, sizeof buf - 1) != 0) return {};
  return buf;
}

std::vector<double> parse_number_list(const std::string& text, const std::string& option, int expected) {
  std::vector<double> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    try {
      size_t used = 0;
      const double v = std::stod(item, &used);
      if (used != item.size() || !std::isfinite(v)) throw std::invalid_argument(item);
      out.push_back(v);
    } catch (const std::exception&) {
      throw Error(option + ": '" + item + "' is not a finite number (expected a comma-separated list)",
                  ErrorKind::Usage);
    }
  }
  if (expected >= 0 && static_cast<int>(out.size()) != expected) {
    throw Error(option + ": expected " + std::to_string(expected) + " comma-separated values, got " +
                    std::to_string(out.size()),
                ErrorKind::Usage);
  }
  return out;
}

}  // namespace tumblegrasp::cli

int main(int argc, char** argv) {
  using namespace tumblegrasp;
  CLI::App app{
      "tumblegrasp: plans and serves the motions a free-floating space robot needs to grasp "
      "a tumbling satellite"};
  app.set_version_flag("--version", cli::version_text, "Print the version, git revision and database schema");
  app.require_subcommand(1);
  std::vector<cli::Command> commands;
  commands.push_back(cli::add_model_command(app));
  commands.push_back(cli::add_db_command(app));
  commands.push_back(cli::add_lookup_command(app));
  commands.push_back(cli::add_plan_one_command(app));
  commands.push_back(cli::add_simulate_command(app));
  commands.push_back(cli::add_generate_command(app));
  try {
    app.parse(argc, argv);
  } catch (const CLI::Success& e) {  // --help, --version: printed, exit 0
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return 64;
  }
  for (auto& c : commands) {
    if (!c.app->parsed()) continue;
    try {
      return c.run();
    } catch (const database::LockedError& e) {  // another writer holds the database: EX_TEMPFAIL
      std::cerr << "tumblegrasp " << c.app->get_name() << ": error: " << e.what() << "\n";
      return 75;
    } catch (const Error& e) {
      std::cerr << "tumblegrasp " << c.app->get_name() << ": error: " << e.what() << "\n";
      return exit_code(e.kind());
    } catch (const std::exception& e) {
      std::cerr << "tumblegrasp " << c.app->get_name() << ": internal error: " << e.what() << "\n";
      return 70;  // EX_SOFTWARE
    }
  }
  return 64;
}
