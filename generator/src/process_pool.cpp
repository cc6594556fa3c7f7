#include "tumblegrasp/generator/process_pool.hpp"

#include <fcntl.h>
#include <sys/prctl.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <map>
#include <sstream>
#include <thread>

#include "tumblegrasp/core/error.hpp"

namespace tumblegrasp::generator {

namespace {

using Clock = std::chrono::steady_clock;

struct Child {
  PoolTask task;
  int fd = -1;  // read end of the result pipe
  Clock::time_point started;
  std::string output;
  bool timed_out = false, abandoned = false;
};

void drain(Child& c) {
  char buf[4096];
  while (c.fd >= 0) {
    const ssize_t n = ::read(c.fd, buf, sizeof buf);
    if (n > 0) {
      c.output.append(buf, static_cast<std::size_t>(n));
    } else if (n < 0 && errno == EINTR) {
      continue;
    } else {
      break;  // EOF or EAGAIN
    }
  }
}

void write_all(int fd, const std::string& s) {
  std::size_t off = 0;
  while (off < s.size()) {
    const ssize_t n = ::write(fd, s.data() + off, s.size() - off);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return;
    off += static_cast<std::size_t>(n);
  }
}

[[noreturn]] void child_main(const PoolTask& task, const PoolCallbacks& cb, int fd, pid_t parent) {
  ::prctl(PR_SET_PDEATHSIG, SIGKILL);
  if (::getppid() != parent) ::_exit(1);  // the parent died before prctl
  ::setpgid(0, 0);
  for (int sig : {SIGINT, SIGTERM, SIGHUP, SIGPIPE, SIGCHLD}) std::signal(sig, SIG_DFL);
  int code = 0;
  std::string out;
  try {
    out = cb.work(task);
  } catch (const std::exception& e) {
    out = e.what();
    code = 3;
  } catch (...) {
    out = "unknown exception";
    code = 3;
  }
  write_all(fd, out);
  ::close(fd);
  // No destructors, no atexit handlers, no stdio flush of the parent's buffers: the child shares
  // nothing with the parent it could tear down.
  std::fflush(stderr);
  ::_exit(code);
}

}  // namespace

std::string describe_wait_status(int status) {
  std::ostringstream os;
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    const char* name = ::strsignal(sig);
    os << "killed by signal " << sig << " (" << (name ? name : "?") << ")";
  } else if (WIFEXITED(status)) {
    os << "exit code " << WEXITSTATUS(status);
  } else {
    os << "wait status " << status;
  }
  return os.str();
}

namespace {

using Running = std::map<pid_t, Child>;

// 0 run, 1 start no new task, 2 kill the running ones too: the stop flag, or 2 once `halt` is set.
int stop_level(const PoolOptions& opt) {
  const int halt = opt.halt && *opt.halt != 0 ? 2 : 0;
  return std::max(opt.stop ? static_cast<int>(*opt.stop) : 0, halt);
}

void kill_all(const Running& running) {
  for (const auto& [pid, c] : running) ::kill(pid, SIGKILL);
}

// Forks a worker for `task` (child_main runs cb.work in it) with a non-blocking result pipe and
// adds it to `running`. Throws Error(IO) after killing every worker if pipe or fork fails.
void start_child(const PoolTask& task, const PoolCallbacks& cb, pid_t self, Running& running) {
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) {
    kill_all(running);
    throw Error(std::string("process pool: pipe failed: ") + std::strerror(errno), ErrorKind::IO);
  }
  std::fflush(nullptr);  // the child must not inherit unwritten output
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(fds[0]);
    ::close(fds[1]);
    kill_all(running);
    throw Error(std::string("process pool: fork failed: ") + std::strerror(errno), ErrorKind::IO);
  }
  if (pid == 0) {
    ::close(fds[0]);
    child_main(task, cb, fds[1], self);
  }
  ::close(fds[1]);
  ::fcntl(fds[0], F_SETFL, ::fcntl(fds[0], F_GETFL) | O_NONBLOCK);
  Child c;
  c.task = task;
  c.fd = fds[0];
  c.started = Clock::now();
  running.emplace(pid, std::move(c));
}

// The result of a worker that ended with wait status `status` (its output drained and closed).
TaskResult result_of(Child& c, int status, const PoolOptions& opt) {
  drain(c);
  ::close(c.fd);
  TaskResult r;
  r.id = c.task.id;
  r.attempt = c.task.attempt;
  r.output = std::move(c.output);
  r.wall_time_s = std::chrono::duration<double>(Clock::now() - c.started).count();
  if (c.abandoned) {
    r.end = TaskEnd::Abandoned;
    r.reason = "abandoned: the run was stopped";
  } else if (c.timed_out) {
    r.end = TaskEnd::TimedOut;
    std::ostringstream os;
    os << "exceeded the time limit of " << opt.time_limit_s << " s";
    r.reason = os.str();
  } else if (WIFEXITED(status) && WEXITSTATUS(status) == 0) {
    r.end = TaskEnd::Ok;
  } else {
    r.end = TaskEnd::Failed;
    r.reason = describe_wait_status(status);
  }
  return r;
}

// Reaps every worker that has ended, hands its result to cb.done and queues the retry cb.done
// asks for (unless stopping); returns whether any was reaped.
bool reap_ended(Running& running, std::deque<PoolTask>& queue, const PoolOptions& opt, const PoolCallbacks& cb) {
  bool reaped = false;
  while (true) {
    int status = 0;
    const pid_t pid = ::waitpid(-1, &status, WNOHANG);
    if (pid <= 0) break;
    const auto it = running.find(pid);
    if (it == running.end()) continue;  // not ours
    reaped = true;
    Child c = std::move(it->second);
    running.erase(it);
    const TaskResult r = result_of(c, status, opt);
    if (cb.done && cb.done(r) && stop_level(opt) == 0) queue.push_front({r.id, r.attempt + 1});
  }
  return reaped;
}

// Reads what the running workers wrote so far and kills those over the time limit.
void drain_and_time_out(Running& running, const PoolOptions& opt, Clock::time_point now) {
  for (auto& [pid, c] : running) {
    drain(c);
    if (opt.time_limit_s > 0.0 && !c.timed_out &&
        std::chrono::duration<double>(now - c.started).count() > opt.time_limit_s) {
      c.timed_out = true;
      ::kill(pid, SIGKILL);
    }
  }
}

}  // namespace

PoolSummary run_pool(std::deque<PoolTask> queue, const PoolOptions& opt, const PoolCallbacks& cb) {
  if (opt.jobs < 1)
    throw Error("process pool: jobs = " + std::to_string(opt.jobs) + ", expected >= 1", ErrorKind::Usage);
  Running running;
  PoolSummary summary;
  const pid_t self = ::getpid();
  auto last_tick = Clock::now();
  while (true) {
    const int stop = stop_level(opt);
    if (stop >= 2)
      for (auto& [pid, c] : running)
        if (!c.abandoned) {
          c.abandoned = true;
          ::kill(pid, SIGKILL);
        }
    while (stop == 0 && !queue.empty() && static_cast<int>(running.size()) < opt.jobs) {
      start_child(queue.front(), cb, self, running);
      queue.pop_front();
    }
    if (running.empty() && (queue.empty() || stop > 0)) break;

    const bool reaped = reap_ended(running, queue, opt, cb);
    const auto now = Clock::now();
    drain_and_time_out(running, opt, now);
    if (cb.tick && (reaped || now - last_tick > std::chrono::milliseconds(200))) {
      cb.tick(static_cast<int>(running.size()), queue.size());
      last_tick = now;
    }
    if (!reaped) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  summary.stopped = stop_level(opt) > 0;
  for (const PoolTask& t : queue) summary.not_started.push_back(t.id);
  return summary;
}

}  // namespace tumblegrasp::generator
