// Damaged and foreign files: each gives a clean, specific tumblegrasp::Error (no crash), and a
// single flipped bit anywhere in a file is either detected or provably harmless.
#include "test_support.hpp"

#include <sqlite3.h>

#include <bit>
#include <cstring>
#include <filesystem>

namespace tumblegrasp::database::testing {
namespace {

// Loads everything a controller would: open with checks, decode every row, build the Table.
std::vector<sy::Entry> load_all(const std::string& path) {
  const Reader r(path, {.expected_signature = test_metadata().scenario.signature});
  auto entries = r.read_entries();
  (void)r.load_table();
  return entries;
}

class Corruption : public ::testing::Test {
 protected:
  void SetUp() override {
    good_ = dir_.file("good.tgdb");
    written_ = fill_database(good_, test_metadata());
    ASSERT_FALSE(std::filesystem::exists(good_ + "-wal"));  // checkpointed when the writer closed
    bytes_ = read_bytes(good_);
  }
  std::string damaged(const std::vector<char>& bytes, const std::string& name = "bad.tgdb") {
    const std::string p = dir_.file(name);
    std::filesystem::remove(p);
    write_bytes(p, bytes);
    return p;
  }
  std::string copy(const std::string& name) { return damaged(bytes_, name); }

  TempDir dir_;
  std::string good_;
  std::vector<sy::Entry> written_;
  std::vector<char> bytes_;
};

TEST_F(Corruption, MissingFileOrDirectoryIsNoInput) {
  expect_error([&] { Reader r(dir_.file("nope.tgdb")); }, ErrorKind::NoInput, "no such file");
  std::filesystem::create_directory(dir_.file("dir"));
  expect_error([&] { Reader r(dir_.file("dir")); }, ErrorKind::NoInput, "not a regular file");
}

TEST_F(Corruption, TruncatedFilesAreBadData) {
  for (const std::size_t size : {std::size_t{0}, std::size_t{50}, std::size_t{100}, std::size_t{4096},
                                 std::size_t{3 * 4096 + 7}, bytes_.size() / 2, bytes_.size() - 4096}) {
    SCOPED_TRACE("truncated to " + std::to_string(size) + " of " + std::to_string(bytes_.size()) + " bytes");
    const std::string p = damaged(std::vector<char>(bytes_.begin(), bytes_.begin() + static_cast<long>(size)));
    try {
      load_all(p);
      ADD_FAILURE() << "a truncated file loaded";
    } catch (const Error& e) {
      EXPECT_EQ(static_cast<int>(e.kind()), static_cast<int>(ErrorKind::Data)) << e.what();
      EXPECT_EQ(std::string(e.what()).rfind(p, 0), 0u) << "message should start with the file: " << e.what();
    }
  }
}

TEST_F(Corruption, NotADatabaseIsBadData) {
  const std::string text(5000, 'x');
  expect_error([&] { load_all(damaged(std::vector<char>(text.begin(), text.end()))); }, ErrorKind::Data,
               "file is not a database");
}

TEST_F(Corruption, WrongApplicationIsBadData) {
  const std::string other = dir_.file("other.sqlite");
  sql(other, "CREATE TABLE t (x INTEGER); INSERT INTO t VALUES (1);");
  expect_error([&] { load_all(other); }, ErrorKind::Data, "not a tumblegrasp database");
  const std::string foreign = copy("foreign.tgdb");
  sql(foreign, "PRAGMA application_id = 305419896");  // 0x12345678
  expect_error([&] { load_all(foreign); }, ErrorKind::Data, "application_id 0x12345678, expected 0x54474442");
  // And the writer refuses to touch either file.
  expect_error([&] { Writer w(other, test_metadata()); }, ErrorKind::Data, "not a tumblegrasp database");
  expect_error([&] { Writer w(foreign, test_metadata()); }, ErrorKind::Data, "application_id");
}

TEST_F(Corruption, FutureVersionIsBadData) {
  const std::string p = copy("future.tgdb");
  sql(p, "PRAGMA user_version = 5");
  expect_error([&] { load_all(p); }, ErrorKind::Data, "schema version 5 is newer than this build supports (4)");
  expect_error([&] { validate(p); }, ErrorKind::Data, "schema version 5");
}

TEST_F(Corruption, OlderVersionFilesAreRefusedWithAMessage) {
  // Version 1 kept the wall times inside the content checksum, version 2 had no start kinds,
  // failure reasons or tumble limit; this build reads versions 3 (migrated on writing) and 4.
  for (const int v : {1, 2}) {
    const std::string p = copy("v" + std::to_string(v) + ".tgdb");
    sql(p, "PRAGMA user_version = " + std::to_string(v));
    const std::string older = "schema version " + std::to_string(v) + " is older";
    expect_error([&] { load_all(p); }, ErrorKind::Data, older + " than this build reads (3-4)");
    expect_error([&] { validate(p); }, ErrorKind::Data, "re-plan the database");
    expect_error([&] { Writer w(p, test_metadata()); }, ErrorKind::Data, older);
  }
}

TEST_F(Corruption, OtherScenarioIsBadData) {
  expect_error(
      [&] { Reader r(good_, {.expected_signature = "fnv1a64:1111111111111111"}); }, ErrorKind::Data,
      "made for another scenario: stored signature fnv1a64:0123456789abcdef, expected fnv1a64:1111111111111111");
}

TEST_F(Corruption, AFlippedBitInAnEntryIsCaughtByItsChecksum) {
  // The target mass (150.0) is in every usable row's `scalars` BLOB; damage the first one.
  const double mass = 150.0;
  char pattern[8];
  std::memcpy(pattern, &mass, 8);
  const auto it = std::search(bytes_.begin(), bytes_.end(), pattern, pattern + 8);
  ASSERT_NE(it, bytes_.end());
  std::vector<char> b = bytes_;
  b[static_cast<std::size_t>(it - bytes_.begin()) + 3] ^= 0x10;
  const std::string p = damaged(b);
  expect_error([&] { load_all(p); }, ErrorKind::Data, "checksum: stored");
  const ValidationReport v = validate(p);
  ASSERT_EQ(v.problems.size(), 1u);
  EXPECT_NE(v.problems[0].find("checksum"), std::string::npos) << v.problems[0];
}

TEST_F(Corruption, AFlippedBitInTheScenarioIsCaughtByTheMetadataChecksum) {
  const std::string needle = "database test scenario";
  const auto it = std::search(bytes_.begin(), bytes_.end(), needle.begin(), needle.end());
  ASSERT_NE(it, bytes_.end());
  std::vector<char> b = bytes_;
  b[static_cast<std::size_t>(it - bytes_.begin())] ^= 0x01;  // 'd' -> 'e'
  expect_error([&] { load_all(damaged(b)); }, ErrorKind::Data, "metadata: checksum mismatch");
}

TEST_F(Corruption, EverySingleBitFlipIsDetectedOrHarmless) {
  // Fixed seed; the failing offset and bit are printed. "Harmless" means the load succeeds with
  // every entry bit-identical to what was written (e.g. a flip in free space of a page).
  std::mt19937_64 rng(4242);
  int detected = 0, harmless = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const std::size_t offset = rng() % bytes_.size();
    const int bit = static_cast<int>(rng() % 8);
    std::vector<char> b = bytes_;
    b[offset] = static_cast<char>(b[offset] ^ (1 << bit));
    const std::string p = damaged(b);
    try {
      const auto entries = load_all(p);
      ASSERT_EQ(entries.size(), written_.size()) << "offset " << offset << " bit " << bit;
      for (std::size_t i = 0; i < entries.size(); ++i)
        ASSERT_TRUE(bit_identical(entries[i], written_[i])) << "offset " << offset << " bit " << bit;
      ++harmless;
    } catch (const Error& e) {
      ++detected;
      EXPECT_NE(static_cast<int>(e.kind()), static_cast<int>(ErrorKind::Usage)) << e.what();
    }
  }
  std::printf("single-bit flips: %d detected, %d harmless\n", detected, harmless);
  EXPECT_GT(detected, 0);
}

}  // namespace
}  // namespace tumblegrasp::database::testing
