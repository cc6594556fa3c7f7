// Faults around the generator's output, through the binary (issue 27): one writer per database
// (a second generate or db merge exits 75 at once naming the holder, readers keep working, no stale
// lock after SIGKILL); a full disk during generate (a 300 kB tmpfs), db merge and db export (a file
// size limit, EFBIG) ends the command with the file and the cause, keeps what was committed, and a
// rerun after space returns completes; a read-only target (mode bits, a read-only directory, a
// read-only mount) is refused before anything is planned. The scenario is the tiny test grid cut to
// its omega_x row (3 nodes), so the planning cases stay short.
#include <gtest/gtest.h>
#include <sched.h>
#include <signal.h>
#include <sys/mount.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "../common/cli_run.hpp"
#include "../common/temp_dir.hpp"
#include "tumblegrasp/database/database.hpp"

namespace tumblegrasp {
namespace {

using nlohmann::json;
using test::CliRun;
using test::slurp;
using test::wait_code;
using Clock = std::chrono::steady_clock;
namespace sy = synthesizer;

CliRun run(const std::string& args, const test::TempDir& dir, const std::string& name, const std::string& env = "") {
  return test::run_cli(args, dir, name, env);
}

// The command under a file-size limit with SIGXFSZ ignored: a write past it fails with EFBIG.
CliRun run_limited(const std::string& args, std::size_t bytes, const test::TempDir& dir, const std::string& name) {
  return run(args, dir, name,
             "sh -c 'trap \"\" XFSZ; exec prlimit --fsize=" + std::to_string(bytes) + " \"$0\" \"$@\"'");
}

// The tiny grid's omega_x row: nodes (-1.5, 0, 0), (0, 0, 0), (1.5, 0, 0) deg/s, all in range.
std::string row_scenario(const test::TempDir& dir) {
  std::string text = slurp(std::string(TUMBLEGRASP_TEST_DATA_DIR) + "/tiny_grid.yaml");
  const std::string from = "omega_y_deg_s: {lower: -1.5, upper: 1.5, count: 3}";
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos);
  if (at != std::string::npos) text.replace(at, from.size(), "omega_y_deg_s: {lower: 0.0, upper: 0.0, count: 1}");
  for (std::string::size_type p; (p = text.find("../../../models/")) != std::string::npos;)
    text.replace(p, std::string("../../../models/").size(), std::string(TUMBLEGRASP_SOURCE_DIR) + "/models/");
  const std::string path = dir.file("row.yaml");
  std::ofstream(path) << text;
  return path;
}

std::size_t entry_count(const std::string& db) {
  return database::Reader(db).read_entries().size();
}

// A tmpfs mounted on a directory of the test, in a mount namespace of the test's own (unshare), so
// that the mount goes with the process even when ctest's timeout kills it; unmounted at the end of
// the test, also after a failed assertion. The commands the test runs inherit the namespace.
class Tmpfs {
 public:
  Tmpfs(const std::string& dir, const std::string& size) : dir_(dir) {
    std::filesystem::create_directories(dir_);
    static const bool own_namespace =
        ::unshare(CLONE_NEWNS) == 0 && ::mount(nullptr, "/", nullptr, MS_REC | MS_PRIVATE, nullptr) == 0;
    mounted_ = own_namespace && ::mount("tmpfs", dir_.c_str(), "tmpfs", 0, ("size=" + size).c_str()) == 0;
  }
  ~Tmpfs() {
    if (mounted_) ::umount2(dir_.c_str(), MNT_DETACH);
  }
  Tmpfs(const Tmpfs&) = delete;
  Tmpfs& operator=(const Tmpfs&) = delete;
  bool mounted() const noexcept { return mounted_; }
  bool remount(const std::string& options) {
    const bool ro = options == "ro";
    return ::mount("tmpfs", dir_.c_str(), "tmpfs", MS_REMOUNT | (ro ? MS_RDONLY : 0), ro ? nullptr : options.c_str()) ==
           0;
  }

 private:
  std::string dir_;
  bool mounted_ = false;
};

TEST(GenerateFaults, OneWriterPerDatabaseReadersStillWorkAndNoStaleLockAfterSigkill) {
  const test::TempDir dir("tumblegrasp-faults-lock");
  const std::string sc = row_scenario(dir), db = dir.file("l.db");
  const pid_t pid = test::start_cli({"generate", "--scenario", sc, "--db", db, "--jobs", "1", "--no-sweep"},
                                    dir.file("first.out"), dir.file("first.err"));
  // The holder records itself in the lock file once it holds the lock.
  const std::string holder = "pid " + std::to_string(pid);
  const auto deadline = Clock::now() + std::chrono::seconds(60);
  while (slurp(db + ".lock").find(holder) == std::string::npos && Clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_NE(slurp(db + ".lock").find(holder), std::string::npos) << slurp(dir.file("first.err"));
  while (!std::filesystem::exists(db) && Clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));

  // A second writer exits at once with its own code, naming the holder.
  const auto t0 = Clock::now();
  const CliRun second = run("generate --scenario " + sc + " --db " + db + " --jobs 1 --no-sweep", dir, "second");
  EXPECT_EQ(second.code, 75) << second.err;
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - t0).count(), 20.0) << "the second writer waited or planned";
  for (const std::string& needle : std::vector<std::string>{"another process is writing", holder, "since ", "host "})
    EXPECT_NE(second.err.find(needle), std::string::npos) << needle << " in: " << second.err;
  EXPECT_EQ(second.err.find("node "), std::string::npos) << "the second writer planned: " << second.err;
  const CliRun merge = run("db merge -o " + db + " " + dir.file("any-shard.db"), dir, "merge");
  EXPECT_EQ(merge.code, 75) << merge.err;
  EXPECT_NE(merge.err.find(holder), std::string::npos) << merge.err;
  // Readers are not locked out.
  const CliRun info = run("db info " + db, dir, "info");
  EXPECT_EQ(info.code, 0) << info.err;
  ASSERT_EQ(::waitpid(pid, nullptr, WNOHANG), 0) << "the first generate ended before the checks; they prove nothing";

  // SIGKILL: the kernel releases the lock; the leftover lock file is no stale lock.
  ::kill(pid, SIGKILL);
  EXPECT_EQ(wait_code(pid), 128 + SIGKILL);
  EXPECT_TRUE(std::filesystem::exists(db + ".lock"));
  const CliRun after =
      run("generate --scenario " + sc + " --db " + db + " --max-nodes 0 --no-sweep --json", dir, "after");
  EXPECT_EQ(after.code, 0) << after.err;
}

TEST(GenerateFaults, AFullDiskEndsGenerateKeepingCommittedEntriesAndAResumeCompletes) {
  const test::TempDir dir("tumblegrasp-faults-full");
  const std::string sc = row_scenario(dir);
  Tmpfs fs(dir.file("fs"), "300k");
  // Without root (no tmpfs) the same case runs under a file-size limit: EFBIG instead of ENOSPC.
  const std::size_t limit = 300 * 1024;
  auto gen = [&](const std::string& args, const std::string& name) {
    return fs.mounted() ? run(args, dir, name) : run_limited(args, limit, dir, name);
  };
  const std::string cause = fs.mounted() ? "No space left on device" : "File too large";
  const std::string db = dir.file("fs/g.db");
  const CliRun full = gen("generate --scenario " + sc + " --db " + db + " --jobs 1 --no-sweep --json", "full");
  EXPECT_EQ(full.code, 74) << full.err;
  EXPECT_NE(full.err.find(db + ": writing entry grid_index"), std::string::npos) << full.err;
  EXPECT_NE(full.err.find(cause), std::string::npos) << full.err;
  EXPECT_EQ(full.err.find("retrying in a fresh process"), std::string::npos)
      << "a failed write was retried: " << full.err;
  EXPECT_NE(full.err.find("rerun the same command to resume"), std::string::npos) << full.err;
  EXPECT_EQ(run("db validate " + db, dir, "validate").code, 0);
  const std::size_t kept = entry_count(db);
  ASSERT_GE(kept, 1u) << "nothing was committed before the disk filled: size the limit for one entry";
  ASSERT_LT(kept, 3u);
  const auto before = database::Reader(db).read_entries();

  // Space returns: the same command resumes and completes; the committed entries are untouched.
  if (fs.mounted()) {
    ASSERT_TRUE(fs.remount("size=64m"));
  }
  const CliRun resume = run("generate --scenario " + sc + " --db " + db + " --jobs 2 --no-sweep --json", dir, "resume");
  ASSERT_EQ(resume.code, 0) << resume.err;
  EXPECT_EQ(json::parse(resume.out)["planned"].get<std::size_t>() + kept, 3u);
  EXPECT_TRUE(json::parse(resume.out)["complete"].get<bool>());
  const auto after = database::Reader(db).read_entries();
  ASSERT_EQ(after.size(), 3u);
  for (const sy::Entry& e : before)
    for (const sy::Entry& a : after)
      if (a.grid_index == e.grid_index) {
        EXPECT_EQ(a.wall_time_s, e.wall_time_s) << "node " << e.grid_index << " re-planned";
      }
  if (!fs.mounted()) return;

  // db merge and db export onto a full file system: the file and the cause named.
  const std::string copy = dir.file("copy.db");
  ASSERT_EQ(run("db export " + db + " -o " + copy, dir, "copy").code, 0);
  for (const char* side : {"", "-wal", "-shm", ".lock"}) std::filesystem::remove(db + side);
  ASSERT_TRUE(fs.remount("size=300k"));
  std::ofstream(dir.file("fs/filler")) << std::string(200 * 1024, 'x');
  const std::string merged = dir.file("fs/m.db");
  const CliRun m = run("db merge -o " + merged + " " + copy, dir, "merge-full");
  EXPECT_EQ(m.code, 74) << m.err;
  EXPECT_NE(m.err.find(merged), std::string::npos) << m.err;
  EXPECT_NE(m.err.find("full"), std::string::npos) << m.err;
  if (std::filesystem::exists(merged)) {
    EXPECT_EQ(run("db validate " + merged, dir, "validate-merged").code, 0);
  }
  const std::string x = dir.file("fs/x.db");
  const CliRun e = run("db export " + copy + " -o " + x, dir, "export-full");
  EXPECT_EQ(e.code, 74) << e.err;
  EXPECT_NE(e.err.find(x), std::string::npos) << e.err;
  EXPECT_FALSE(std::filesystem::exists(x));
}

TEST(GenerateFaults, AFileSizeLimitFailsMergeAndExportNamingTheFileAndTheCauseAndARerunCompletes) {
  const test::TempDir dir("tumblegrasp-faults-fsize");
  const std::string sc = row_scenario(dir), db = dir.file("src.db");
  // One planned node is enough to make the files larger than the limit.
  ASSERT_EQ(run("generate --scenario " + sc + " --db " + db + " --jobs 1 --max-nodes 1 --quiet", dir, "plan").code, 0);
  ASSERT_EQ(entry_count(db), 1u);
  const std::size_t limit = 64 * 1024;
  ASSERT_GT(std::filesystem::file_size(db), limit);

  const std::string out = dir.file("merged.db");
  const CliRun m = run_limited("db merge -o " + out + " " + db, limit, dir, "merge");
  EXPECT_EQ(m.code, 74) << m.err;
  EXPECT_NE(m.err.find(out), std::string::npos) << m.err;
  EXPECT_NE(m.err.find("File too large"), std::string::npos) << m.err;
  if (std::filesystem::exists(out)) {
    EXPECT_EQ(run("db validate " + out, dir, "validate-merged").code, 0);
  }
  const CliRun m2 = run("db merge -o " + out + " " + db, dir, "merge2");
  EXPECT_EQ(m2.code, 0) << m2.err;
  EXPECT_EQ(entry_count(out), 1u);

  for (const std::string& format : std::vector<std::string>{"sqlite", "json", "csv"}) {
    const std::string x = dir.file("export." + format);
    const CliRun e =
        run_limited("db export " + db + " -o " + x + " --format " + format, limit, dir, "export-" + format);
    EXPECT_EQ(e.code, 74) << format << ": " << e.err;
    EXPECT_NE(e.err.find(x), std::string::npos) << format << ": " << e.err;
    EXPECT_NE(e.err.find(format == "sqlite" ? "disk" : "File too large"), std::string::npos) << format << ": " << e.err;
    EXPECT_FALSE(std::filesystem::exists(x)) << format << ": a partial export was left";
    for (const auto& f : std::filesystem::directory_iterator(dir.path()))
      EXPECT_EQ(f.path().filename().string().find("export." + format + ".tmp"), std::string::npos) << f.path();
    const CliRun e2 = run("db export " + db + " -o " + x + " --format " + format, dir, "export2-" + format);
    EXPECT_EQ(e2.code, 0) << format << ": " << e2.err;
  }
}

TEST(GenerateFaults, AReadOnlyTargetIsRefusedBeforeAnythingIsPlanned) {
  const test::TempDir dir("tumblegrasp-faults-ro");
  const std::string sc = row_scenario(dir), db = dir.file("r.db");
  ASSERT_EQ(run("generate --scenario " + sc + " --db " + db + " --max-nodes 0 --no-sweep --quiet", dir, "create").code,
            0);
  auto expect_refused = [&](const std::string& args, const std::string& needle, const std::string& name) {
    const auto t0 = Clock::now();
    const CliRun r = run(args, dir, name);
    EXPECT_EQ(r.code, 74) << args << "\n" << r.err;
    EXPECT_NE(r.err.find(needle), std::string::npos) << args << "\n" << r.err;
    EXPECT_EQ(r.err.find("node "), std::string::npos) << "planned before refusing: " << r.err;
    EXPECT_LT(std::chrono::duration<double>(Clock::now() - t0).count(), 20.0) << args;
  };
  // Mode bits (root's writes would pass them; the check is explicit).
  std::filesystem::permissions(db, std::filesystem::perms::owner_read | std::filesystem::perms::group_read);
  expect_refused("generate --scenario " + sc + " --db " + db + " --jobs 1", "is read-only (mode 0440", "mode");
  expect_refused("db merge -o " + db + " " + dir.file("any.db"), "is read-only (mode 0440", "mode-merge");
  EXPECT_EQ(entry_count(db), 0u);
  // A directory without write bits (SQLite creates the -wal and -shm files there).
  const std::string ro_dir = dir.file("ro");
  std::filesystem::create_directory(ro_dir);
  std::filesystem::permissions(ro_dir, std::filesystem::perms::owner_read | std::filesystem::perms::owner_exec);
  expect_refused("generate --scenario " + sc + " --db " + ro_dir + "/n.db --jobs 1", "directory", "dir");
  expect_refused("db export " + db + " -o " + ro_dir + "/n.db", "directory", "dir-export");
  EXPECT_FALSE(std::filesystem::exists(ro_dir + "/n.db"));
  std::filesystem::permissions(ro_dir, std::filesystem::perms::owner_all);
  // A read-only file system (root only: mounting).
  Tmpfs fs(dir.file("rofs"), "4m");
  if (!fs.mounted()) return;
  const std::string m = dir.file("rofs/m.db");
  std::filesystem::permissions(db, std::filesystem::perms::owner_read | std::filesystem::perms::owner_write);
  std::filesystem::copy_file(db, m);
  ASSERT_TRUE(fs.remount("ro"));
  expect_refused("generate --scenario " + sc + " --db " + m + " --jobs 1", "read-only file system", "rofs");
  expect_refused("db export " + db + " -o " + dir.file("rofs/e.db"), "read-only file system", "rofs-export");
}

}  // namespace
}  // namespace tumblegrasp
