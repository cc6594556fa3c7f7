#pragma once
// Runs the tumblegrasp binary (TUMBLEGRASP_CLI_PATH, defined by the test target) through the shell
// with stdout and stderr captured in files of the test's own directory.
#include <sys/wait.h>

#include <cstdlib>
#include <fstream>
#include <iterator>
#include <string>

#include "temp_dir.hpp"

namespace tumblegrasp::test {

struct CliRun {
  int code = -1;  ///< exit code, or 128 + signal
  std::string out, err;
};

inline std::string slurp(const std::string& path) {
  std::ifstream f(path);
  return {std::istreambuf_iterator<char>(f), {}};
}

/// `env` (e.g. "VAR=1") is put before the command; `name` names the output files.
inline CliRun run_cli(const std::string& args, const TempDir& dir, const std::string& name = "run",
                      const std::string& env = "") {
  const std::string out = dir.file(name + ".out"), err = dir.file(name + ".err");
  const int status =
      std::system((env + " " + std::string(TUMBLEGRASP_CLI_PATH) + " " + args + " >" + out + " 2>" + err).c_str());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status), slurp(out), slurp(err)};
}

}  // namespace tumblegrasp::test
