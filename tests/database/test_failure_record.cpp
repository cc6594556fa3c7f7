// The structured failure record (synthesizer::FailureRecord) in the database: its text encoding,
// the round trip through Writer and Reader, the codec's checks, corrupt record text, and the
// migration of a schema-version-3 file (no failure_record column) to version 4.
#include "test_support.hpp"

#include <sqlite3.h>

#include <cmath>
#include <limits>

#include "codec.hpp"  // database/src: the record's text encoding and the row checksum

namespace tumblegrasp::database::testing {
namespace {

// The first column of the first row of `query`, as text ("NULL" for NULL).
std::string sql_text(const std::string& path, const std::string& query) {
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(db, query.c_str(), -1, &st, nullptr), SQLITE_OK) << sqlite3_errmsg(db);
  std::string out = "(no row)";
  if (sqlite3_step(st) == SQLITE_ROW) {
    const unsigned char* t = sqlite3_column_text(st, 0);
    out = t ? reinterpret_cast<const char*>(t) : "NULL";
  }
  sqlite3_finalize(st);
  sqlite3_close(db);
  return out;
}

sy::FailureRecord odd_record() {
  sy::FailureRecord r;
  r.phase = sy::FailurePhase::RigidizationRecheck;
  r.kind = sy::FailureKind::JointTorque;
  r.index = 6;
  r.t = 20.125;
  r.value = -0.0;
  r.bound = -std::numeric_limits<double>::infinity();
  r.solver_status = "";
  r.constraint =
      "tau[6] \"quoted\" \\ back\nslash kn\xc3\xb6"
      "del \x01";
  return r;
}

TEST(FailureRecordNames, RoundTripAndUnknownNamesAreRefused) {
  for (int p = 0; p <= 6; ++p) {
    sy::FailurePhase back{};
    const auto phase = static_cast<sy::FailurePhase>(p);
    ASSERT_TRUE(sy::from_string(sy::to_string(phase), back)) << p;
    EXPECT_EQ(back, phase);
  }
  for (int k = 0; k <= 14; ++k) {
    sy::FailureKind back{};
    const auto kind = static_cast<sy::FailureKind>(k);
    ASSERT_TRUE(sy::from_string(sy::to_string(kind), back)) << k;
    EXPECT_EQ(back, kind);
  }
  sy::FailurePhase p{};
  sy::FailureKind k{};
  EXPECT_FALSE(sy::from_string("Approach", p));
  EXPECT_FALSE(sy::from_string("unknown", k));
  EXPECT_STREQ(sy::to_string(static_cast<sy::FailureKind>(99)), "unknown");
  EXPECT_EQ(sy::describe({}), "none");
  sy::FailureRecord r;
  r.phase = sy::FailurePhase::ApproachRecheck;
  r.kind = sy::FailureKind::JointVelocity;
  r.index = 3;
  r.t = 7.35;
  r.value = 1.52;
  r.bound = 1.48;
  r.constraint = "qd[3]";
  EXPECT_EQ(sy::describe(r), "approach_recheck joint_velocity[3] at t=7.35 s: 1.52 beyond 1.48 (qd[3])");
}

TEST(FailureRecordText, RoundTripsExactlyAndEmptyIsNoText) {
  EXPECT_EQ(detail::encode_failure_record({}), "");
  const sy::FailureRecord r = odd_record();
  const std::string text = detail::encode_failure_record(r);
  std::printf("encoded: %s\n", text.c_str());
  std::vector<std::string> problems;
  const sy::FailureRecord back = detail::parse_failure_record(text, problems);
  ASSERT_TRUE(problems.empty()) << problems.front();
  EXPECT_TRUE(back == r) << sy::describe(back);
  EXPECT_TRUE(std::signbit(back.value));  // -0 kept
  EXPECT_EQ(back.bound, -std::numeric_limits<double>::infinity());
  sy::FailureRecord nan_fields = r;
  nan_fields.t = nan_fields.value = std::numeric_limits<double>::quiet_NaN();
  const std::string t2 = detail::encode_failure_record(nan_fields);
  EXPECT_NE(t2.find("\"t\":null"), std::string::npos) << t2;
  EXPECT_TRUE(detail::parse_failure_record(t2, problems) == nan_fields);
  EXPECT_TRUE(problems.empty());
  // Keys in another order and whitespace are the same record.
  const std::string reordered =
      " { \"constraint\" : \"q[1]\", \"kind\":\"joint_position\",\"phase\":\"tracking\", \"index\": 1,"
      "\"t\":15.5,\"value\":2.1,\"bound\":2.0,\"solver_status\":\"\" } ";
  const sy::FailureRecord b = detail::parse_failure_record(reordered, problems);
  ASSERT_TRUE(problems.empty()) << problems.front();
  EXPECT_EQ(b.phase, sy::FailurePhase::Tracking);
  EXPECT_EQ(b.kind, sy::FailureKind::JointPosition);
  EXPECT_EQ(b.index, 1);
  EXPECT_EQ(b.constraint, "q[1]");
}

TEST(FailureRecordText, InvalidTextIsAProblemNamingTheColumnNeverACrash) {
  const std::string good = detail::encode_failure_record(odd_record());
  const std::vector<std::string> bad = {
      "{",
      "not json",
      "[]",
      "{}",
      good + "x",
      good.substr(0, good.size() / 2),
      "{\"phase\":\"approach\"}",
      "{\"phase\":\"approach\",\"phase\":\"approach\"}",
      "{\"phase\":\"warp\",\"kind\":\"depth\",\"index\":-1,\"t\":1,\"value\":1,\"bound\":1,\"solver_status\":\"\","
      "\"constraint\":\"\"}",
      "{\"phase\":\"approach\",\"kind\":\"depth\",\"index\":1.5,\"t\":1,\"value\":1,\"bound\":1,"
      "\"solver_status\":\"\",\"constraint\":\"\"}",
      "{\"phase\":\"approach\",\"kind\":\"depth\",\"index\":-1,\"t\":\"soon\",\"value\":1,\"bound\":1,"
      "\"solver_status\":\"\",\"constraint\":\"\"}",
      "{\"phase\":\"approach\",\"kind\":\"depth\",\"index\":-1,\"t\":1,\"value\":1,\"bound\":1,"
      "\"solver_status\":\"\",\"constraint\":\"\",\"extra\":1}",
      "{\"phase\":\"approach\",\"kind\":\"depth\",\"index\":-1,\"t\":1e,\"value\":1,\"bound\":1,"
      "\"solver_status\":\"\",\"constraint\":\"\\ud800\"}",
      std::string("{\"phase\":\"appr\0ach\"}", 21),
  };
  for (const std::string& text : bad) {
    std::vector<std::string> problems;
    const sy::FailureRecord r = detail::parse_failure_record(text, problems);
    ASSERT_EQ(problems.size(), 1u) << text;
    EXPECT_EQ(problems.front().rfind("failure_record: not a valid record at offset ", 0), 0u) << problems.front();
    EXPECT_TRUE(r.empty());
  }
}

class FailureRecordDb : public ::testing::Test {
 protected:
  TempDir dir_;
  Metadata meta_ = test_metadata();
  std::mt19937_64 rng_{5};
};

TEST_F(FailureRecordDb, IsStoredReadBackBitIdenticalAndQueryable) {
  const std::string path = dir_.file("r.tgdb");
  sy::Entry failed = make_failed_entry(meta_.grid, 3, sy::EntryStatus::Infeasible, 9);
  failed.failure_record = odd_record();
  const sy::Entry usable = make_entry(meta_.grid, 4, rng_);
  const sy::Entry solver = make_failed_entry(meta_.grid, 10, sy::EntryStatus::SolverFailed, 10);
  {
    Writer w(path, meta_);
    w.write(failed);
    w.write(usable);
    w.write(solver);
  }
  const Reader r(path);
  EXPECT_EQ(r.metadata().schema_version, 4);
  const auto read = r.read_entries();
  ASSERT_EQ(read.size(), 3u);
  EXPECT_TRUE(bit_identical(read[0], failed));
  EXPECT_TRUE(bit_identical(read[1], usable));
  EXPECT_TRUE(read[1].failure_record.empty());
  EXPECT_TRUE(bit_identical(read[2], solver));
  EXPECT_EQ(read[2].failure_record.kind, sy::FailureKind::SolverStatus);
  // One JSON column, NULL where there is no record: SQLite's JSON functions read it.
  EXPECT_EQ(sql_text(path, "SELECT failure_record FROM entry WHERE grid_index = 4"), "NULL");
  EXPECT_EQ(sql_text(path, "SELECT json_extract(failure_record, '$.kind') FROM entry WHERE grid_index = 3"),
            "joint_torque");
  EXPECT_EQ(sql_text(path, "SELECT json_extract(failure_record, '$.index') FROM entry WHERE grid_index = 10"), "3");
  EXPECT_EQ(sql_text(path, "SELECT json_extract(failure_record, '$.solver_status') FROM entry WHERE grid_index = 10"),
            "Maximum_Iterations_Exceeded");
  EXPECT_TRUE(validate(path).ok());
  // The record is solution content: another record is another checksum.
  detail::EncodedEntry a = detail::encode(failed), b = a;
  b.failure_record = detail::encode_failure_record(solver.failure_record);
  EXPECT_NE(a.compute_checksum(), b.compute_checksum());
}

TEST_F(FailureRecordDb, TheCodecRefusesARecordOnAUsableEntryAndAnIncompleteOne) {
  const std::string path = dir_.file("c.tgdb");
  Writer w(path, meta_);
  sy::Entry e = make_entry(meta_.grid, 2, rng_);
  e.failure_record = odd_record();
  try {
    w.write(e);
    ADD_FAILURE() << "a usable entry with a failure record was written";
  } catch (const Error& err) {
    EXPECT_EQ(err.kind(), ErrorKind::Usage);
    EXPECT_NE(std::string(err.what()).find("failure_record: rigidization_recheck joint_torque[6]"), std::string::npos)
        << err.what();
    EXPECT_NE(std::string(err.what()).find("on a usable entry, expected empty"), std::string::npos) << err.what();
  }
  sy::Entry f = make_failed_entry(meta_.grid, 3, sy::EntryStatus::Infeasible, 1);
  f.failure_record.kind = sy::FailureKind::None;
  expect_error([&] { w.write(f); }, ErrorKind::Usage, "failure_record: phase approach with kind none");
  f.failure_record = {};
  f.failure_record.index = 4;
  expect_error([&] { w.write(f); }, ErrorKind::Usage, "failure_record: phase none with fields set");
  f.failure_record = odd_record();
  f.failure_record.index = -2;
  expect_error([&] { w.write(f); }, ErrorKind::Usage, "failure_record.index: -2, expected >= -1");
  f.failure_record = {};  // an unusable entry may have no record (e.g. from version 3)
  w.write(f);
}

TEST_F(FailureRecordDb, CorruptRecordTextIsAClearErrorNamingTheRowAndColumn) {
  const std::string path = dir_.file("bad.tgdb");
  const sy::Entry failed = make_failed_entry(meta_.grid, 3, sy::EntryStatus::Infeasible, 9);
  {
    Writer w(path, meta_);
    w.write(failed);
    w.write(make_entry(meta_.grid, 4, rng_));
  }
  // Damaged text whose row checksum was recomputed (a checksum mismatch is caught first otherwise).
  detail::EncodedEntry row = detail::encode(failed);
  row.failure_record = "{\"phase\":\"approach\",\"kind\":\"joint_veloc";
  sql(path, "UPDATE entry SET failure_record = '" + row.failure_record +
                "', checksum = " + std::to_string(row.compute_checksum()) + " WHERE grid_index = 3");
  expect_error([&] { Reader(path).read_entries(); }, ErrorKind::Data,
               path + ": entry grid_index 3: failure_record: not a valid record at offset");
  const ValidationReport v = validate(path);
  ASSERT_FALSE(v.ok());
  EXPECT_NE(v.problems.front().find("entry grid_index 3: failure_record: not a valid record"), std::string::npos)
      << v.problems.front();
  EXPECT_EQ(v.entries, 2);
  // Merge reports the row and keeps the others.
  const MergeReport m = merge(dir_.file("m.tgdb"), {path});
  ASSERT_EQ(m.rejected.size(), 1u);
  EXPECT_EQ(m.rejected.front().grid_index, 3);
  EXPECT_NE(m.rejected.front().reason.find("failure_record"), std::string::npos) << m.rejected.front().reason;
  EXPECT_EQ(m.added, 1);
  // Without the recomputed checksum the content checksum catches it.
  sql(path, "UPDATE entry SET failure_record = '{}' WHERE grid_index = 3");
  expect_error([&] { Reader(path).read_entries(); }, ErrorKind::Data, "entry grid_index 3: checksum");
  // A value of the wrong SQL type (a number would become text in this TEXT column; a BLOB stays).
  sql(path, "UPDATE entry SET failure_record = X'7b7d' WHERE grid_index = 4");
  expect_error([&] { Reader(path).read_entry(4); }, ErrorKind::Data,
               "entry grid_index 4: column 'failure_record' has the wrong SQL type");
}

// A file of schema version 3: the version-4 schema without the failure_record column (DROP COLUMN
// restores version 3's entry table exactly: the column was appended last), with entries that have
// no record, as version 3 wrote them.
class Version3 : public FailureRecordDb {
 protected:
  void SetUp() override {
    path_ = dir_.file("v3.tgdb");
    Writer w(path_, meta_);
    for (std::int64_t i = 0; i < meta_.grid.size(); ++i) {
      sy::Entry e = i % 4 == 1 ? make_failed_entry(meta_.grid, i, sy::EntryStatus::Infeasible, rng_())
                               : make_entry(meta_.grid, i, rng_, 8);
      e.failure_record = {};
      w.write(e);
      written_.push_back(e);
    }
  }
  void downgrade() { sql(path_, "ALTER TABLE entry DROP COLUMN failure_record; PRAGMA user_version = 3;"); }

  std::string path_;
  std::vector<sy::Entry> written_;
};

TEST_F(Version3, IsReadAsIsAndMigratedByTheFirstWriterWithItsRowsValid) {
  downgrade();
  EXPECT_EQ(sql_text(path_, "SELECT count(*) FROM pragma_table_info('entry') WHERE name = 'failure_record'"), "0");
  {
    const Reader r(path_);  // read-only: the file is not changed
    EXPECT_EQ(r.metadata().schema_version, 3);
    const auto read = r.read_entries();
    ASSERT_EQ(read.size(), written_.size());
    for (std::size_t i = 0; i < read.size(); ++i) EXPECT_TRUE(bit_identical(read[i], written_[i])) << i;
    ASSERT_TRUE(r.read_entry(1).has_value());
    EXPECT_TRUE(r.read_entry(1)->failure_record.empty());
    EXPECT_TRUE(validate(path_).ok());
  }
  EXPECT_EQ(sql_text(path_, "PRAGMA user_version"), "3");

  // A merge reads the version-3 shard into a version-4 output.
  const MergeReport m = merge(dir_.file("merged.tgdb"), {path_});
  EXPECT_TRUE(m.rejected.empty());
  EXPECT_EQ(m.added, static_cast<std::int64_t>(written_.size()));
  EXPECT_EQ(Reader(dir_.file("merged.tgdb")).metadata().schema_version, 4);

  // The first writer migrates: version 4, the column added, every old row still valid.
  sy::Entry fresh = make_failed_entry(meta_.grid, 1, sy::EntryStatus::SolverFailed, 77);
  {
    Writer w(path_, meta_);
    EXPECT_EQ(w.metadata().schema_version, 4);
    w.write(fresh);
  }
  EXPECT_EQ(sql_text(path_, "PRAGMA user_version"), "4");
  EXPECT_EQ(sql_text(path_, "SELECT count(*) FROM entry WHERE failure_record IS NULL"),
            std::to_string(written_.size() - 1));
  const ValidationReport v = validate(path_);
  EXPECT_TRUE(v.ok()) << (v.problems.empty() ? "" : v.problems.front());
  const Reader r(path_);
  EXPECT_EQ(r.metadata().schema_version, 4);
  const auto read = r.read_entries();
  ASSERT_EQ(read.size(), written_.size());
  for (std::size_t i = 0; i < read.size(); ++i) EXPECT_TRUE(bit_identical(read[i], i == 1 ? fresh : written_[i])) << i;
  // Merging the migrated file into the merge of its version-3 self: only entry 1 changed.
  const MergeReport m2 = merge(dir_.file("merged.tgdb"), {path_});
  EXPECT_EQ(m2.identical, static_cast<std::int64_t>(written_.size()) - 1);
  EXPECT_EQ(m2.conflicts.size(), 1u);
}

TEST_F(Version3, AVersion3FileOfAnotherScenarioIsNotMigrated) {
  downgrade();
  expect_error([&] { Writer w(path_, test_metadata("fnv1a64:1111111111111111")); }, ErrorKind::Data,
               "made for another scenario");
  EXPECT_EQ(sql_text(path_, "PRAGMA user_version"), "3");
  EXPECT_EQ(sql_text(path_, "SELECT count(*) FROM pragma_table_info('entry') WHERE name = 'failure_record'"), "0");
}

}  // namespace
}  // namespace tumblegrasp::database::testing
