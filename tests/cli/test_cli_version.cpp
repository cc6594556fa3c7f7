// `tumblegrasp --version`, run as a user would: exit 0 and three lines on stdout, the CMake project
// version, the git revision (12 hex digits, "-dirty" for local changes, or "unknown" outside a git
// checkout) and the database schema this build writes with the oldest it reads.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "../common/temp_dir.hpp"
#include "tumblegrasp/database/metadata.hpp"

namespace tumblegrasp {
namespace {

struct CliResult {
  int code = -1;
  std::string out, err;
};

CliResult run(const std::string& args) {
  static const tumblegrasp::test::TempDir dir("tumblegrasp-cli-version");  // removed at exit
  const std::string base = dir.file("run");
  const std::string cmd = std::string(TUMBLEGRASP_CLI_PATH) + " " + args + " >" + base + ".out 2>" + base + ".err";
  const int status = std::system(cmd.c_str());
  CliResult r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  std::ifstream o(base + ".out"), e(base + ".err");
  r.out.assign(std::istreambuf_iterator<char>(o), {});
  r.err.assign(std::istreambuf_iterator<char>(e), {});
  return r;
}

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

TEST(CliVersion, PrintsVersionRevisionAndSchema) {
  const CliResult r = run("--version");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err, "");
  const std::vector<std::string> l = lines(r.out);
  ASSERT_EQ(l.size(), 3u) << r.out;
  EXPECT_EQ(l[0], std::string("tumblegrasp ") + TUMBLEGRASP_PROJECT_VERSION);
  EXPECT_TRUE(std::regex_match(l[1], std::regex("git revision ([0-9a-f]{12}(-dirty)?|unknown)"))) << l[1];
  EXPECT_EQ(l[2], "database schema " + std::to_string(database::kSchemaVersion) + " (reads " +
                      std::to_string(database::kOldestSchemaVersion) + " to " +
                      std::to_string(database::kSchemaVersion) + ")");
}

TEST(CliVersion, NeedsNoSubcommandAndWinsOverOne) {
  // --version alone is not a usage error (a subcommand is otherwise required), and before a
  // subcommand it prints the same text without running it.
  const CliResult alone = run("--version");
  const CliResult before = run("--version model --json");
  EXPECT_EQ(before.code, 0) << before.err;
  EXPECT_EQ(before.out, alone.out);
  EXPECT_EQ(run("").code, 64);  // no subcommand, no --version: still usage
}

}  // namespace
}  // namespace tumblegrasp
