#pragma once
/// \file
/// A pool of forked worker processes, one task per process: a task that crashes (a signal, a
/// solver abort, the out-of-memory killer) or overruns its time limit costs only itself, and every
/// task starts in a fresh process (Ipopt 3.11 with MUMPS is not thread-safe, and a process that
/// aborted cannot be trusted with the next task). POSIX/Linux: fork, waitpid, prctl.
///
/// Children die with the parent (PR_SET_PDEATHSIG = SIGKILL, checked against a parent that died
/// before the call), run in their own process group (a terminal's Ctrl-C reaches only the parent,
/// which decides), and have the default signal dispositions.
///
/// The parent must not hold an SQLite connection (or anything else that forbids fork) while the
/// pool runs: SQLite's POSIX locking state must not be carried into a child. The callbacks below
/// run in the parent between forks and may open and close connections.

#include <csignal>
#include <cstdint>
#include <deque>
#include <functional>
#include <string>
#include <vector>

namespace tumblegrasp::generator {

struct PoolTask {
  std::int64_t id = -1;
  int attempt = 1;  ///< 1 for the first run, 2 for a retry, ...
};

enum class TaskEnd {
  Ok,         ///< the child exited with code 0
  Failed,     ///< a non-zero exit or a signal
  TimedOut,   ///< killed (SIGKILL) at the time limit
  Abandoned,  ///< killed because the run was told to stop at once (stop flag 2)
};

struct TaskResult {
  std::int64_t id = -1;
  int attempt = 1;
  TaskEnd end = TaskEnd::Ok;
  std::string output;  ///< what the child's work returned (or its exception's message)
  std::string reason;  ///< unless Ok: "killed by signal 6 (Aborted)", "exit code 3", "exceeded the time limit of 40 s"
  double wall_time_s = 0.0;
};

struct PoolOptions {
  int jobs = 1;               ///< children at once (>= 1)
  double time_limit_s = 0.0;  ///< per task, 0: none
  /// Set asynchronously (e.g. by a signal handler): 1 = start no new task and wait for the running
  /// ones, 2 = also kill the running ones (their results are Abandoned). May be null.
  const volatile std::sig_atomic_t* stop = nullptr;
  /// Set by the caller's callbacks (e.g. after a failed write, which no further task can avoid):
  /// non-zero acts as stop = 2. May be null.
  const volatile std::sig_atomic_t* halt = nullptr;
};

struct PoolCallbacks {
  /// Runs in the child; its return value reaches the parent as TaskResult::output (keep it short:
  /// it travels through a pipe, read while the child runs). An exception ends the child with exit
  /// code 3 and its message as the output.
  std::function<std::string(const PoolTask&)> work;
  /// Runs in the parent for every finished task; returns true to run the task again (attempt + 1)
  /// in a fresh process, ahead of the queue.
  std::function<bool(const TaskResult&)> done;
  /// Runs in the parent about 5 times a second and after every finished task. May be empty.
  std::function<void(int running, std::size_t queued)> tick;
};

struct PoolSummary {
  bool stopped = false;                   ///< the stop flag ended the run early
  std::vector<std::int64_t> not_started;  ///< tasks left in the queue when it stopped
};

/// Runs `tasks` in order with at most options.jobs children at a time; returns when the queue is
/// empty and no child runs, or when stopped. Throws Error(IO) if fork or pipe fails before any child
/// of the task was started (the running children are killed first).
PoolSummary run_pool(std::deque<PoolTask> tasks, const PoolOptions& options, const PoolCallbacks& callbacks);

/// "killed by signal 6 (Aborted)" / "exit code 3" for a waitpid status.
std::string describe_wait_status(int status);

}  // namespace tumblegrasp::generator
