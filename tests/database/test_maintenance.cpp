// merge (== single writer, idempotent, conflicts, refusals), export (VACUUM INTO), validate, diff.
#include "test_support.hpp"

#include <sqlite3.h>

#include <filesystem>

namespace tumblegrasp::database::testing {
namespace {

int try_sql(const std::string& path, const std::string& statement) {
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  const int rc = sqlite3_exec(db, statement.c_str(), nullptr, nullptr, nullptr);
  sqlite3_close(db);
  return rc;
}

// The logical content: every entry row (all columns, in grid order) as one string.
std::string dump_entries(const std::string& path) {
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  sqlite3_stmt* s = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(db, "SELECT * FROM entry ORDER BY grid_index", -1, &s, nullptr), SQLITE_OK);
  std::string out;
  while (sqlite3_step(s) == SQLITE_ROW) {
    for (int c = 0; c < sqlite3_column_count(s); ++c) {
      const auto* p = static_cast<const char*>(sqlite3_column_blob(s, c));
      out +=
          std::to_string(sqlite3_column_type(s, c)) + ":" + std::string(p ? p : "", sqlite3_column_bytes(s, c)) + "|";
    }
    out += "\n";
  }
  sqlite3_finalize(s);
  sqlite3_close(db);
  return out;
}

class Maintenance : public ::testing::Test {
 protected:
  // The same entries, once through one writer and once split over three shards.
  void SetUp() override {
    std::mt19937_64 rng(77);
    for (std::int64_t i = 0; i < meta_.grid.size(); ++i)
      entries_.push_back(i % 6 == 1 ? make_failed_entry(meta_.grid, i, sy::EntryStatus::SolverFailed, rng())
                                    : make_entry(meta_.grid, i, rng));
    single_ = dir_.file("single.tgdb");
    {
      Writer w(single_, meta_);
      for (const auto& e : entries_) w.write(e);
    }
    for (int s = 0; s < 3; ++s) {
      shards_.push_back(dir_.file("shard" + std::to_string(s) + ".tgdb"));
      Writer w(shards_.back(), meta_);
      for (std::size_t i = static_cast<std::size_t>(s); i < entries_.size(); i += 3) w.write(entries_[i]);
    }
  }
  TempDir dir_;
  Metadata meta_ = test_metadata();
  std::vector<sy::Entry> entries_;
  std::string single_;
  std::vector<std::string> shards_;
};

TEST_F(Maintenance, MergingShardsGivesTheSameDatabaseAsASingleWriter) {
  const std::string out = dir_.file("merged.tgdb");
  const MergeReport report = merge(out, shards_);
  EXPECT_EQ(report.added, meta_.grid.size());
  EXPECT_EQ(report.identical, 0);
  EXPECT_TRUE(report.conflicts.empty());
  EXPECT_TRUE(report.rejected.empty());
  EXPECT_EQ(dump_entries(out), dump_entries(single_));
  const Reader ra(out), rb(single_);
  const Metadata &a = ra.metadata(), &b = rb.metadata();
  EXPECT_EQ(a.scenario.text, b.scenario.text);
  EXPECT_EQ(a.scenario.files, b.scenario.files);
  EXPECT_EQ(a.scenario.signature, b.scenario.signature);
  EXPECT_TRUE(a.grid == b.grid);
  EXPECT_EQ(a.code_version, b.code_version);
  EXPECT_EQ(a.dependencies, b.dependencies);
  EXPECT_TRUE(validate(out).ok());
}

TEST_F(Maintenance, MergeIsIdempotent) {
  const std::string out = dir_.file("merged.tgdb");
  merge(out, shards_);
  const std::string before = dump_entries(out);
  const MergeReport again = merge(out, {shards_[1], shards_[0], shards_[2], shards_[1]});
  EXPECT_EQ(again.added, 0);
  EXPECT_EQ(again.identical, 4 * static_cast<std::int64_t>(entries_.size() / 3));  // 4 shards of 9
  EXPECT_TRUE(again.conflicts.empty());
  EXPECT_EQ(dump_entries(out), before);
}

TEST_F(Maintenance, ConflictsKeepTheBetterEntryAndAreReported) {
  // A rerun of two grid points: index 0 got a lower cost (wins), index 3 a higher one (loses),
  // and index 1 (SolverFailed before) is now usable (wins).
  const std::string rerun = dir_.file("rerun.tgdb");
  std::mt19937_64 rng(5);
  sy::Entry better = make_entry(meta_.grid, 0, rng);
  better.cost = entries_[0].cost - 0.5;
  sy::Entry worse = make_entry(meta_.grid, 3, rng);
  worse.cost = entries_[3].cost + 0.5;
  sy::Entry now_usable = make_entry(meta_.grid, 1, rng);
  {
    Writer w(rerun, meta_);
    w.write(better);
    w.write(worse);
    w.write(now_usable);
  }
  const std::string out = dir_.file("merged.tgdb");
  merge(out, shards_);
  const MergeReport r = merge(out, {rerun});
  ASSERT_EQ(r.conflicts.size(), 3u);
  EXPECT_EQ(r.conflicts[0].grid_index, 0);
  EXPECT_TRUE(r.conflicts[0].replaced);
  EXPECT_EQ(r.conflicts[1].grid_index, 1);
  EXPECT_TRUE(r.conflicts[1].replaced);
  EXPECT_EQ(r.conflicts[1].other_status, sy::EntryStatus::SolverFailed);
  EXPECT_EQ(r.conflicts[2].grid_index, 3);
  EXPECT_FALSE(r.conflicts[2].replaced);
  EXPECT_EQ(r.conflicts[2].shard, rerun);
  const Reader reader(out);
  EXPECT_TRUE(bit_identical(*reader.read_entry(0), better));
  EXPECT_TRUE(bit_identical(*reader.read_entry(1), now_usable));
  EXPECT_TRUE(bit_identical(*reader.read_entry(3), entries_[3]));
  // The policy itself.
  EXPECT_TRUE(better_entry(better, entries_[0]));
  EXPECT_FALSE(better_entry(entries_[0], better));
  EXPECT_FALSE(better_entry(entries_[0], entries_[0]));  // ties keep the stored entry
  EXPECT_TRUE(better_entry(entries_[0], make_failed_entry(meta_.grid, 0, sy::EntryStatus::Infeasible, 1)));
  EXPECT_TRUE(better_entry(make_failed_entry(meta_.grid, 0, sy::EntryStatus::Infeasible, 1),
                           make_failed_entry(meta_.grid, 0, sy::EntryStatus::SolverFailed, 1)));
}

TEST_F(Maintenance, MergeRefusesShardsOfAnotherScenarioOrGrid) {
  const std::string out = dir_.file("merged.tgdb");
  merge(out, {shards_[0]});
  const std::string other = dir_.file("other.tgdb");
  fill_database(other, test_metadata("fnv1a64:9999999999999999"));
  expect_error([&] { merge(out, {shards_[1], other}); }, ErrorKind::Data, "made for another scenario");
  // Shards before the refused one are merged (one transaction per shard), nothing of it is: the
  // rows are exactly those of merging the two good shards alone.
  const std::string expected = dir_.file("expected.tgdb");
  merge(expected, {shards_[0], shards_[1]});
  const std::string before = dump_entries(out);
  EXPECT_EQ(before, dump_entries(expected));
  EXPECT_EQ(Reader(out).count(), static_cast<std::int64_t>(2 * (entries_.size() / 3)));
  // Refusals that come before any row is read leave the output's rows untouched.
  const std::string grid = dir_.file("grid.tgdb");
  { Writer w(grid, test_metadata("fnv1a64:0123456789abcdef", 4)); }
  expect_error([&] { merge(out, {grid}); }, ErrorKind::Data, "another grid");
  expect_error([&] { merge(out, {out}); }, ErrorKind::Usage, "also given as a shard");
  expect_error([&] { merge(out, {}); }, ErrorKind::Usage, "at least one shard");
  EXPECT_EQ(dump_entries(out), before);
}

TEST_F(Maintenance, MergeSkipsAndReportsInvalidRows) {
  sql(shards_[2], "UPDATE entry SET seed = seed + 1 WHERE grid_index = 2");  // breaks its checksum
  const std::string out = dir_.file("merged.tgdb");
  const MergeReport r = merge(out, shards_);
  ASSERT_EQ(r.rejected.size(), 1u);
  EXPECT_EQ(r.rejected[0].grid_index, 2);
  EXPECT_EQ(r.rejected[0].shard, shards_[2]);
  EXPECT_NE(r.rejected[0].reason.find("checksum"), std::string::npos) << r.rejected[0].reason;
  EXPECT_EQ(r.added, meta_.grid.size() - 1);
  EXPECT_FALSE(Reader(out).read_entry(2).has_value());
}

TEST_F(Maintenance, ExportWritesASelfContainedRollbackJournalFile) {
  const std::string out = dir_.file("robot.tgdb");
  export_database(single_, out);
  EXPECT_FALSE(std::filesystem::exists(out + "-wal"));
  EXPECT_EQ(dump_entries(out), dump_entries(single_));
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open_v2(out.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  sqlite3_stmt* s = nullptr;
  sqlite3_prepare_v2(db, "PRAGMA journal_mode", -1, &s, nullptr);
  ASSERT_EQ(sqlite3_step(s), SQLITE_ROW);
  EXPECT_STREQ(reinterpret_cast<const char*>(sqlite3_column_text(s, 0)), "delete");
  sqlite3_finalize(s);
  sqlite3_close(db);
  // Read-only on a read-only file (the robot's file system).
  std::filesystem::permissions(out, std::filesystem::perms::owner_read);
  EXPECT_EQ(load_table(out).size(), entries_.size());
  expect_error([&] { export_database(single_, out); }, ErrorKind::Usage, "already exists");
  std::filesystem::permissions(out, std::filesystem::perms::owner_all);
}

TEST_F(Maintenance, ValidateReportsEveryBadRow) {
  EXPECT_TRUE(validate(single_).ok());
  EXPECT_EQ(validate(single_).entries, meta_.grid.size());
  const std::string p = dir_.file("tampered.tgdb");
  std::filesystem::copy_file(single_, p);
  sql(p, "UPDATE entry SET cost = 1e9 WHERE grid_index = 4");  // the REAL copy disagrees
  // The schema's CHECK constraints refuse a BLOB whose size does not match its dimensions.
  EXPECT_EQ(try_sql(p, "UPDATE entry SET approach_t = zeroblob(8) WHERE grid_index = 6"), SQLITE_CONSTRAINT);
  const ValidationReport r = validate(p, meta_.scenario.signature);
  ASSERT_EQ(r.problems.size(), 1u) << r.problems.front();
  EXPECT_NE(r.problems[0].find("entry grid_index 4: cost: REAL column 1000000000 differs"), std::string::npos)
      << r.problems[0];
  const ValidationReport other = validate(single_, std::string("fnv1a64:2222222222222222"));
  ASSERT_EQ(other.problems.size(), 1u);
  EXPECT_NE(other.problems[0].find("another scenario"), std::string::npos);
  // A bad size that bypasses the CHECK constraints (ignore_check_constraints) is found too.
  sql(p, "PRAGMA ignore_check_constraints = ON; UPDATE entry SET rigid_q_start = zeroblob(8) WHERE grid_index = 8;");
  const ValidationReport sizes = validate(p);
  bool found = false;
  for (const auto& m : sizes.problems) found |= m.find("entry grid_index 8: checksum") != std::string::npos;
  EXPECT_TRUE(found);
}

TEST_F(Maintenance, DiffReportsAddedRemovedAndChanged) {
  const std::string a = dir_.file("a.tgdb"), b = dir_.file("b.tgdb");
  std::mt19937_64 rng(8);
  {
    Writer wa(a, meta_), wb(b, meta_);
    for (std::int64_t i = 0; i < 6; ++i) wa.write(entries_[static_cast<std::size_t>(i)]);
    for (std::int64_t i = 2; i < 8; ++i) {
      sy::Entry e = entries_[static_cast<std::size_t>(i)];
      if (i == 3) e.cost += 0.25;
      if (i == 4) {  // the same solution planned again, elsewhere and slower: run statistics only
        e.wall_time_s += 10.0;
        e.approach_stats.wall_time_s += 5.0;
        e.host = "other-host";
      }
      wb.write(e);
    }
  }
  const DiffReport d = diff(a, b);
  ASSERT_EQ(d.added.size(), 2u);
  EXPECT_EQ(d.added[0].grid_index, 6);
  ASSERT_EQ(d.removed.size(), 2u);
  EXPECT_EQ(d.removed[1].grid_index, 1);
  ASSERT_EQ(d.changed.size(), 1u);
  EXPECT_EQ(d.changed[0].grid_index, 3);
  EXPECT_NEAR(d.changed[0].cost_b - d.changed[0].cost_a, 0.25, 1e-12);
  EXPECT_EQ(d.unchanged, 3);  // 2, 4 and 5: entry 4 differs in its run statistics only
  EXPECT_TRUE(d.metadata_changes.empty());
  ASSERT_EQ(d.run_changes.size(), 1u);
  EXPECT_EQ(d.run_changes[0].grid_index, 4);
  EXPECT_EQ(d.run_changes[0].wall_time_b - d.run_changes[0].wall_time_a, 10.0);
  EXPECT_EQ(d.run_changes[0].host_a, entries_[4].host);
  EXPECT_EQ(d.run_changes[0].host_b, "other-host");
  EXPECT_TRUE(diff(a, a).empty());
  EXPECT_TRUE(diff(a, a).run_changes.empty());
}

}  // namespace
}  // namespace tumblegrasp::database::testing
