#pragma once
// Runs the tumblegrasp binary (TUMBLEGRASP_CLI_PATH, defined by the test target) through the shell
// with stdout and stderr captured in files of the test's own directory.
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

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

/// Starts the binary with `args` in the background (fork + exec, so the PID is the caller's to
/// signal and wait for), stdout and stderr into the files `out` and `err`. The child exits 126 if it
/// cannot open them, 127 if it cannot execute the binary.
inline pid_t start_cli(const std::vector<std::string>& args, const std::string& out, const std::string& err) {
  const std::string cli = TUMBLEGRASP_CLI_PATH;
  const pid_t pid = ::fork();
  if (pid == 0) {
    if (!std::freopen(out.c_str(), "w", stdout) || !std::freopen(err.c_str(), "w", stderr)) ::_exit(126);
    std::vector<char*> argv{const_cast<char*>(cli.c_str())};
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ::execv(cli.c_str(), argv.data());
    ::_exit(127);
  }
  return pid;
}

/// Waits for `pid`: its exit code, or 128 + the signal that ended it.
inline int wait_code(pid_t pid) {
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

}  // namespace tumblegrasp::test
