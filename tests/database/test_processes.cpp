// Crash safety and concurrent writers, with real processes: a writer killed with SIGKILL in the
// middle of its write loop, and several writers appending to one file at once.
#include "test_support.hpp"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <set>

namespace tumblegrasp::database::testing {
namespace {

// Reads one whitespace-terminated integer from a pipe; false at EOF.
bool read_index(int fd, std::int64_t& out) {
  std::string s;
  char c;
  while (true) {
    const ssize_t n = ::read(fd, &c, 1);
    if (n <= 0) return false;
    if (c == '\n') break;
    s += c;
  }
  out = std::stoll(s);
  return true;
}

TEST(CrashSafety, SigkillMidWriteLoopLeavesAValidDatabaseWithEveryCommittedEntry) {
  TempDir dir;
  const std::string path = dir.file("crash.tgdb");
  const Metadata meta = test_metadata("fnv1a64:00000000000000aa", 9);  // 729 nodes
  // Three writers in turn on the same file, each killed in the middle of its loop; each resumes
  // after the previous one's crash (its WAL recovered by the next connection).
  std::vector<std::set<std::int64_t>> committed(3);
  for (int round = 0; round < 3; ++round) {
    const std::int64_t first = 200 * round;
    int fds[2];
    ASSERT_EQ(::pipe(fds), 0);
    const pid_t child = ::fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      ::close(fds[0]);
      try {
        std::mt19937_64 rng(17 + round);
        Writer w(path, meta);
        for (std::int64_t i = first;; ++i) {
          if (i == first + 200) ::_exit(5);  // the kill should have come long before
          w.write(make_entry(meta.grid, i, rng, 64));
          const std::string msg = std::to_string(i) + "\n";  // reported only after the commit
          if (::write(fds[1], msg.data(), msg.size()) < 0) ::_exit(3);
        }
      } catch (...) {
        ::_exit(2);
      }
    }
    ::close(fds[1]);
    std::int64_t i = 0;
    // Let it commit some entries, then kill it while it is writing the next ones.
    while (committed[round].size() < 40 && read_index(fds[0], i)) committed[round].insert(i);
    ASSERT_EQ(::kill(child, SIGKILL), 0);
    int status = 0;
    ASSERT_EQ(::waitpid(child, &status, 0), child);
    ASSERT_TRUE(WIFSIGNALED(status)) << "writer exited with " << WEXITSTATUS(status) << " before the kill";
    while (read_index(fds[0], i)) committed[round].insert(i);  // reported before the kill landed
    ::close(fds[0]);
    ASSERT_GE(committed[round].size(), 40u);

    const ValidationReport report = validate(path, meta.scenario.signature);
    EXPECT_TRUE(report.ok()) << report.problems.front();
    const Reader r(path, {.expected_signature = meta.scenario.signature});
    std::set<std::int64_t> present;
    for (const auto& e : r.read_entries()) present.insert(e.grid_index);
    std::size_t expected_total = 0;
    for (int k = 0; k <= round; ++k) {
      expected_total += committed[k].size();
      for (auto c : committed[k]) EXPECT_TRUE(present.count(c)) << "committed entry " << c << " lost";
    }
    // At most the entry being written when each signal arrived may be there unreported.
    EXPECT_LE(present.size(), expected_total + static_cast<std::size_t>(round + 1));
    // The content is what the writer produced (same generator, same sequence).
    std::mt19937_64 rng(17 + round);
    for (std::int64_t k = first; k <= *committed[round].rbegin(); ++k) {
      const sy::Entry expected = make_entry(meta.grid, k, rng, 64);
      EXPECT_TRUE(bit_identical(*r.read_entry(k), expected)) << "entry " << k;
    }
  }
}

TEST(Concurrency, SeveralWriterProcessesOnOneFileLoseNothing) {
  TempDir dir;
  const std::string path = dir.file("shared.tgdb");
  const Metadata meta = test_metadata("fnv1a64:00000000000000bb", 5);  // 125 nodes
  constexpr int kWriters = 4;
  int go[2];
  ASSERT_EQ(::pipe(go), 0);
  std::vector<pid_t> children;
  for (int w = 0; w < kWriters; ++w) {
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      ::close(go[1]);
      char c;
      if (::read(go[0], &c, 1) != 0) ::_exit(4);  // start together when the pipe closes
      try {
        // All of them create the file at once, then interleave their commits.
        Writer writer(path, meta, {.busy_timeout_ms = 120000});
        std::mt19937_64 rng(100 + w);
        for (std::int64_t i = w; i < meta.grid.size(); i += kWriters) writer.write(make_entry(meta.grid, i, rng, 16));
      } catch (const std::exception& e) {
        std::fprintf(stderr, "writer %d: %s\n", w, e.what());
        ::_exit(1);
      }
      ::_exit(0);
    }
    children.push_back(pid);
  }
  ::close(go[0]);
  ::close(go[1]);
  for (pid_t pid : children) {
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "writer process failed";
  }
  const Reader r(path);
  EXPECT_EQ(r.count(), meta.grid.size());
  EXPECT_TRUE(r.progress().missing.empty());
  for (int w = 0; w < kWriters; ++w) {
    std::mt19937_64 rng(100 + w);
    for (std::int64_t i = w; i < meta.grid.size(); i += kWriters)
      EXPECT_TRUE(bit_identical(*r.read_entry(i), make_entry(meta.grid, i, rng, 16))) << "entry " << i;
  }
  EXPECT_TRUE(validate(path).ok());
}

}  // namespace
}  // namespace tumblegrasp::database::testing
