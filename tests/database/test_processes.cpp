// Crash safety and concurrency with real processes: a writer, a merge and an export killed with
// SIGKILL while a transaction is open (test_hooks.hpp pauses them there, so the kill always hits
// a write in flight), a reader while a write is open, and several writers on one file at once.
#include "test_support.hpp"
#include "tumblegrasp/database/test_hooks.hpp"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <set>

namespace tumblegrasp::database::testing {
namespace {

// Reads one newline-terminated line from a pipe; false at EOF.
bool read_line(int fd, std::string& out) {
  out.clear();
  char c;
  while (true) {
    const ssize_t n = ::read(fd, &c, 1);
    if (n <= 0) return false;
    if (c == '\n') return true;
    out += c;
  }
}

void send(int fd, const std::string& line) {
  const std::string msg = line + "\n";
  if (::write(fd, msg.data(), msg.size()) != static_cast<ssize_t>(msg.size())) ::_exit(3);
}

// The child's side of the test hook: at the `pause_at`-th call for `point` (counting from 1), tell
// the parent "paused <index>" and wait inside the open transaction until killed.
int g_report_fd = -1;
test_hooks::Point g_pause_point = test_hooks::Point::WriterCommit;
int g_pause_at = 0;
int g_calls = 0;
void pause_in_transaction(test_hooks::Point where, std::int64_t index) {
  if (where != g_pause_point || ++g_calls != g_pause_at) return;
  send(g_report_fd, "paused " + std::to_string(index));
  while (true) ::pause();
}

// Forks a child that runs `body` with the hook armed; returns its pid and the read end of its
// report pipe. The child exits 0 if `body` returns (the hook was never reached), 2 on an exception.
template <typename Body>
pid_t fork_paused_child(test_hooks::Point point, int pause_at, int& report_fd, Body body) {
  int fds[2];
  if (::pipe(fds) != 0) return -1;
  const pid_t child = ::fork();
  if (child == 0) {
    ::close(fds[0]);
    g_report_fd = fds[1];
    g_pause_point = point;
    g_pause_at = pause_at;
    test_hooks::in_transaction = pause_in_transaction;
    try {
      body(fds[1]);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "child: %s\n", e.what());
      ::_exit(2);
    }
    ::_exit(0);
  }
  ::close(fds[1]);
  report_fd = fds[0];
  return child;
}

// Reads the child's reports up to "paused <index>": the committed indices ("<index>" lines) and
// the one in flight. False if the pipe closed first.
bool wait_until_paused(int fd, std::set<std::int64_t>& committed, std::int64_t& in_flight) {
  std::string line;
  while (read_line(fd, line)) {
    if (line.rfind("paused ", 0) == 0) {
      in_flight = std::stoll(line.substr(7));
      return true;
    }
    committed.insert(std::stoll(line));
  }
  return false;
}

void kill_and_reap(pid_t child) {
  ASSERT_EQ(::kill(child, SIGKILL), 0);
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL)
      << "child exited with " << WEXITSTATUS(status) << " instead of being killed";
}

TEST(CrashSafety, SigkillInsideAnOpenWriteTransactionLosesOnlyThatEntry) {
  TempDir dir;
  const std::string path = dir.file("crash.tgdb");
  const Metadata meta = test_metadata("fnv1a64:00000000000000aa", 9);  // 729 nodes
  // Three writers in turn on the same file, each killed with its 40th (then 45th, 50th) write
  // inside an open transaction (the test hook pauses it there, so the kill always hits a write in
  // flight); each resumes after the previous one's crash (its WAL recovered by the next connection).
  std::set<std::int64_t> committed;
  for (int round = 0; round < 3; ++round) {
    const std::int64_t first = 200 * round;
    const int pause_at = 40 + 5 * round;
    int fd = -1;
    const pid_t child = fork_paused_child(test_hooks::Point::WriterCommit, pause_at, fd, [&](int report) {
      std::mt19937_64 rng(17 + round);
      Writer w(path, meta);
      for (std::int64_t i = first; i < first + 200; ++i) {
        w.write(make_entry(meta.grid, i, rng, 64));
        send(report, std::to_string(i));  // reported only after the commit
      }
    });
    ASSERT_GT(child, 0);
    std::set<std::int64_t> this_round;
    std::int64_t in_flight = -1;
    const bool paused = wait_until_paused(fd, this_round, in_flight);
    kill_and_reap(child);
    ::close(fd);
    ASSERT_TRUE(paused) << "the writer never reached the hook";
    ASSERT_EQ(this_round.size(), static_cast<std::size_t>(pause_at - 1));
    EXPECT_EQ(in_flight, first + pause_at - 1);
    committed.insert(this_round.begin(), this_round.end());

    const ValidationReport report = validate(path, meta.scenario.signature);
    EXPECT_TRUE(report.ok()) << report.problems.front();
    const Reader r(path, {.expected_signature = meta.scenario.signature});
    std::set<std::int64_t> present;
    for (const auto& e : r.read_entries()) present.insert(e.grid_index);
    // Exactly the committed entries: the one in flight was rolled back.
    EXPECT_EQ(present, committed);
    EXPECT_FALSE(r.read_entry(in_flight).has_value());
    // The content is what the writer produced (same generator, same sequence).
    std::mt19937_64 rng(17 + round);
    for (std::int64_t k = first; k < in_flight; ++k) {
      const sy::Entry expected = make_entry(meta.grid, k, rng, 64);
      EXPECT_TRUE(bit_identical(*r.read_entry(k), expected)) << "entry " << k;
    }
  }
}

TEST(Concurrency, AReaderDuringAnOpenWriteSeesTheCommittedEntriesOnly) {
  TempDir dir;
  const std::string path = dir.file("busy.tgdb");
  const Metadata meta = test_metadata("fnv1a64:00000000000000cc", 5);  // 125 nodes
  int fd = -1;
  const pid_t child = fork_paused_child(test_hooks::Point::WriterCommit, 20, fd, [&](int report) {
    std::mt19937_64 rng(23);
    Writer w(path, meta);
    for (std::int64_t i = 0; i < meta.grid.size(); ++i) {
      w.write(make_entry(meta.grid, i, rng, 16));
      send(report, std::to_string(i));
    }
  });
  ASSERT_GT(child, 0);
  std::set<std::int64_t> committed;
  std::int64_t in_flight = -1;
  const bool paused = wait_until_paused(fd, committed, in_flight);
  if (!paused) kill_and_reap(child);
  ASSERT_TRUE(paused);
  // The writer holds the write lock with entry 19 inserted but not committed. A reader opens,
  // checks and loads the file meanwhile (WAL: no waiting) and sees the 19 committed entries.
  {
    const Reader r(path, {.expected_signature = meta.scenario.signature});
    EXPECT_EQ(r.count(), 19);
    EXPECT_FALSE(r.read_entry(in_flight).has_value());
    EXPECT_EQ(load_table(path).size(), 19u);
    EXPECT_TRUE(validate(path).ok());
    std::mt19937_64 rng(23);
    for (std::int64_t k = 0; k < 19; ++k)
      EXPECT_TRUE(bit_identical(*r.read_entry(k), make_entry(meta.grid, k, rng, 16))) << "entry " << k;
  }
  kill_and_reap(child);
  ::close(fd);
  EXPECT_EQ(Reader(path).count(), 19);
}

// Shards for the merge and export tests: 3 x 9 entries of the 27-node test grid.
std::vector<std::string> make_shards(const TempDir& dir, const Metadata& meta, std::vector<sy::Entry>& entries) {
  std::mt19937_64 rng(31);
  for (std::int64_t i = 0; i < meta.grid.size(); ++i) entries.push_back(make_entry(meta.grid, i, rng));
  std::vector<std::string> shards;
  for (int s = 0; s < 3; ++s) {
    shards.push_back(dir.file("shard" + std::to_string(s) + ".tgdb"));
    Writer w(shards.back(), meta);
    for (std::size_t i = static_cast<std::size_t>(s); i < entries.size(); i += 3) w.write(entries[i]);
  }
  return shards;
}

TEST(CrashSafety, SigkillDuringMergeKeepsTheShardsMergedBeforeAndNothingOfTheOneInFlight) {
  TempDir dir;
  const Metadata meta = test_metadata();
  std::vector<sy::Entry> entries;
  const auto shards = make_shards(dir, meta, entries);
  const std::string out = dir.file("merged.tgdb");
  int fd = -1;
  // Killed with the second shard's rows inserted and its transaction open.
  const pid_t child = fork_paused_child(test_hooks::Point::MergeCommit, 2, fd, [&](int) { merge(out, shards); });
  ASSERT_GT(child, 0);
  std::set<std::int64_t> none;
  std::int64_t in_flight = -1;
  const bool paused = wait_until_paused(fd, none, in_flight);
  kill_and_reap(child);
  ::close(fd);
  ASSERT_TRUE(paused) << "merge never reached the hook";
  EXPECT_EQ(in_flight, 1);
  EXPECT_TRUE(validate(out).ok());
  {
    const Reader r(out);
    std::set<std::int64_t> present;
    for (const auto& e : r.read_entries()) present.insert(e.grid_index);
    std::set<std::int64_t> first_shard;
    for (std::int64_t i = 0; i < meta.grid.size(); i += 3) first_shard.insert(i);
    EXPECT_EQ(present, first_shard);
  }
  // Running the merge again completes it: the first shard is identical, the others are added.
  const MergeReport again = merge(out, shards);
  EXPECT_EQ(again.identical, 9);
  EXPECT_EQ(again.added, 18);
  const Reader r(out);
  ASSERT_EQ(r.count(), meta.grid.size());
  for (const auto& e : entries) EXPECT_TRUE(bit_identical(*r.read_entry(e.grid_index), e)) << e.grid_index;
}

TEST(CrashSafety, SigkillDuringExportLeavesNoDestinationAndTheSourceIntact) {
  TempDir dir;
  const Metadata meta = test_metadata();
  std::vector<sy::Entry> entries;
  const auto shards = make_shards(dir, meta, entries);
  const std::string dst = dir.file("robot.tgdb");
  int fd = -1;
  // Killed with the copy complete and checked but not yet moved into place.
  const pid_t child =
      fork_paused_child(test_hooks::Point::ExportRename, 1, fd, [&](int) { export_database(shards[0], dst); });
  ASSERT_GT(child, 0);
  std::set<std::int64_t> none;
  std::int64_t in_flight = -1;
  const bool paused = wait_until_paused(fd, none, in_flight);
  kill_and_reap(child);
  ::close(fd);
  ASSERT_TRUE(paused) << "export never reached the hook";
  // A robot never sees a half-made file under the destination name.
  EXPECT_FALSE(std::filesystem::exists(dst));
  EXPECT_TRUE(validate(shards[0]).ok());
  EXPECT_EQ(Reader(shards[0]).count(), 9);
  // The killed run's temporary copy (destination + ".tmp-<pid>") does not stop a new export.
  export_database(shards[0], dst);
  const Reader r(dst);
  ASSERT_EQ(r.count(), 9);
  for (std::size_t i = 0; i < entries.size(); i += 3)
    EXPECT_TRUE(bit_identical(*r.read_entry(entries[i].grid_index), entries[i])) << i;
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
