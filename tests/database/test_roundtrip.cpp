// Writer -> Reader round trips are bit-identical; metadata, resume information and the writer's
// input checks.
#include "test_support.hpp"

#include <sqlite3.h>

#include <limits>
#include <regex>

namespace tumblegrasp::database::testing {
namespace {

TEST(GridSpec, IndexingIsRowMajorAndEndsExactlyAtUpper) {
  GridSpec g;
  g.key_spec = {{"a", "b"}, {"rad/s", "rad/s"}};
  g.lower = {-1.0, 0.0};
  g.upper = {1.0, 0.3};
  g.counts = {3, 4};
  ASSERT_TRUE(g.problems().empty());
  EXPECT_EQ(g.size(), 12);
  EXPECT_EQ(g.key(0), Eigen::Vector2d(-1.0, 0.0));
  EXPECT_EQ(g.key(1)(0), -1.0);  // last dimension fastest
  EXPECT_EQ(g.key(1)(1), 0.0 + 1 * (0.3 / 3));
  EXPECT_EQ(g.key(4)(0), 0.0);
  EXPECT_EQ(g.key(11), Eigen::Vector2d(1.0, 0.3));  // exactly upper, not lower + 3 * 0.1
  EXPECT_THROW(g.key(12), Error);
  EXPECT_THROW(g.key(-1), Error);
  g.counts = {1, 4};
  EXPECT_FALSE(g.problems().empty());  // one node needs upper == lower
  g.counts = {3};
  EXPECT_FALSE(g.problems().empty());
}

TEST(FormatRanges, CompactsRuns) {
  EXPECT_EQ(format_ranges({}), "");
  EXPECT_EQ(format_ranges({0, 1, 2, 3, 7, 9, 10}), "0-3,7,9-10");
  EXPECT_EQ(format_ranges({5}), "5");
}

TEST(RoundTrip, WriteThenReadIsBitIdentical) {
  TempDir dir;
  const std::string path = dir.file("a.tgdb");
  const Metadata meta = test_metadata();
  std::vector<sy::Entry> written = fill_database(path, meta, 11);

  // Awkward values that SQLite's REAL type would not keep: -0.0, NaN, subnormals, infinities
  // in fields that allow them, and a seed with the top bit set.
  std::mt19937_64 rng(3);
  sy::Entry odd = make_entry(meta.grid, 5, rng);
  odd.approach.position_ge(0, 0) = -0.0;
  odd.approach.twist_ge(2, 1) = std::numeric_limits<double>::denorm_min();
  odd.rigidization_stats.cost = -0.0;
  odd.tracking_stats.wall_time_s = std::numeric_limits<double>::infinity();
  odd.approach_stats.cost = std::numeric_limits<double>::quiet_NaN();
  odd.seed = 0xfedcba9876543210ull;
  odd.wall_time_s = -0.0;
  odd.host =
      "kn\xc3\xb6"
      "del-7";  // UTF-8 survives the TEXT column
  {
    Writer w(path, meta);
    w.write(odd);
  }
  written.push_back(odd);
  std::sort(written.begin(), written.end(), [](auto& a, auto& b) { return a.grid_index < b.grid_index; });

  const Reader r(path, {.expected_signature = meta.scenario.signature});
  const auto read = r.read_entries();
  ASSERT_EQ(read.size(), written.size());
  for (std::size_t i = 0; i < read.size(); ++i) EXPECT_TRUE(bit_identical(read[i], written[i])) << "entry " << i;
  const auto one = r.read_entry(5);
  ASSERT_TRUE(one.has_value());
  EXPECT_TRUE(bit_identical(*one, odd));
  EXPECT_FALSE(r.read_entry(16).has_value());  // 16 % 11 == 5: never written
  EXPECT_EQ(r.count(), static_cast<std::int64_t>(written.size()));
}

TEST(RoundTrip, MetadataIsStoredCompletely) {
  TempDir dir;
  const std::string path = dir.file("a.tgdb");
  Metadata meta = test_metadata();
  meta.grid.lower[0] = -0.0;  // normalized to +0 (SQLite REAL), consistently on write and read
  meta.grid.upper[0] = 0.0;
  meta.grid.counts[0] = 1;
  { Writer w(path, meta); }
  const Reader r(path);
  const Metadata& m = r.metadata();
  EXPECT_EQ(m.scenario.text, meta.scenario.text);
  EXPECT_EQ(m.scenario.source, meta.scenario.source);
  EXPECT_EQ(m.scenario.files, meta.scenario.files);
  EXPECT_EQ(m.scenario.signature, meta.scenario.signature);
  EXPECT_TRUE(m.grid == meta.grid);
  EXPECT_EQ(m.global_seed, meta.global_seed);
  EXPECT_EQ(m.schema_version, kSchemaVersion);
  EXPECT_EQ(m.code_version, code_version());
  EXPECT_EQ(m.dependencies.at("ipopt"), meta.dependencies.at("ipopt"));
  EXPECT_EQ(m.dependencies.at("sqlite"), sqlite3_libversion());
  EXPECT_TRUE(m.dependencies.count("eigen"));
  EXPECT_TRUE(m.dependencies.count("compiler"));
  EXPECT_TRUE(std::regex_match(m.created_utc, std::regex(R"(\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ)"))) << m.created_utc;
  EXPECT_NE(schema_sql().find("PRAGMA application_id = 1413956674"), std::string::npos);
  EXPECT_EQ(kApplicationId, 1413956674);
}

TEST(RoundTrip, LoadsIntoATableThatSelectsTheNearestUsableEntry) {
  TempDir dir;
  const std::string path = dir.file("a.tgdb");
  const Metadata meta = test_metadata();
  const auto written = fill_database(path, meta);
  const sy::Table table = load_table(path, {.expected_signature = meta.scenario.signature});
  EXPECT_EQ(table.size(), written.size());
  EXPECT_EQ(table.key_spec().names, meta.grid.key_spec.names);
  EXPECT_EQ(table.num_joints(), 7);
  sy::Selection sel = table.make_selection();
  for (const auto& e : written) {
    if (!sy::is_usable(e.status)) continue;
    const Eigen::VectorXd q = e.key + Eigen::VectorXd::Constant(3, 1e-4);
    ASSERT_EQ(table.select(q, sel), sy::Result::Ok);
    EXPECT_EQ(sel.entry->grid_index, e.grid_index);
  }
}

TEST(Writer, ReopeningAppendsAndReplaces) {
  TempDir dir;
  const std::string path = dir.file("a.tgdb");
  const Metadata meta = test_metadata();
  std::mt19937_64 rng(5);
  {
    Writer w(path, meta);
    w.write(make_entry(meta.grid, 0, rng));
  }
  sy::Entry replacement = make_entry(meta.grid, 0, rng);
  replacement.cost = 0.125;
  {
    Writer w(path, meta);
    EXPECT_FALSE(w.metadata().created_utc.empty());
    w.write(replacement);
    w.write(make_entry(meta.grid, 1, rng));
  }
  const Reader r(path);
  ASSERT_EQ(r.count(), 2);
  EXPECT_TRUE(bit_identical(*r.read_entry(0), replacement));
}

TEST(Writer, RefusesAnotherScenarioOrGrid) {
  TempDir dir;
  const std::string path = dir.file("a.tgdb");
  { Writer w(path, test_metadata()); }
  expect_error([&] { Writer w(path, test_metadata("fnv1a64:ffffffffffffffff")); }, ErrorKind::Data,
               "made for another scenario");
  expect_error([&] { Writer w(path, test_metadata("fnv1a64:0123456789abcdef", 5)); }, ErrorKind::Data, "another grid");
  Metadata bad = test_metadata();
  bad.scenario.signature.clear();
  expect_error([&] { Writer w(dir.file("b.tgdb"), bad); }, ErrorKind::Usage, "signature is empty");
}

TEST(Writer, RejectsEntriesThatWouldNotLoad) {
  TempDir dir;
  const Metadata meta = test_metadata();
  Writer w(dir.file("a.tgdb"), meta);
  std::mt19937_64 rng(9);
  sy::Entry e = make_entry(meta.grid, 4, rng);

  sy::Entry off_node = e;
  off_node.key(1) += 1e-3;
  expect_error([&] { w.write(off_node); }, ErrorKind::Usage, "expected the grid node value");
  sy::Entry outside = e;
  outside.grid_index = meta.grid.size();
  expect_error([&] { w.write(outside); }, ErrorKind::Usage, "outside the grid");
  sy::Entry nan = e;
  nan.rigidization.parameters(2, 3) = std::nan("");
  expect_error([&] { w.write(nan); }, ErrorKind::Usage, "rigidization: contains NaN");
  sy::Entry usable_without_cost = e;
  usable_without_cost.cost = std::nan("");
  expect_error([&] { w.write(usable_without_cost); }, ErrorKind::Usage, "needs a finite cost");
  sy::Entry infeasible_with_feasible_start = make_failed_entry(meta.grid, 4, sy::EntryStatus::Infeasible, 1);
  infeasible_with_feasible_start.multistart.feasible_starts = 1;
  expect_error([&] { w.write(infeasible_with_feasible_start); }, ErrorKind::Usage, "feasible_starts");
  sy::Entry ragged = e;
  ragged.tracking.q.conservativeResize(6, Eigen::NoChange);
  expect_error([&] { w.write(ragged); }, ErrorKind::Usage, "tracking");
  EXPECT_EQ(w.progress().done.size(), 0u);
}

TEST(Writer, ProgressListsDoneFailedAndMissing) {
  TempDir dir;
  const std::string path = dir.file("a.tgdb");
  const Metadata meta = test_metadata();
  std::mt19937_64 rng(2);
  Writer w(path, meta);
  w.write(make_entry(meta.grid, 0, rng));
  w.write(make_entry(meta.grid, 2, rng));
  w.write(make_failed_entry(meta.grid, 3, sy::EntryStatus::SolverFailed, 1));
  sy::Entry placeholder = make_failed_entry(meta.grid, 4, sy::EntryStatus::NotSolved, 1);
  placeholder.multistart = {};
  w.write(placeholder);
  const Progress p = w.progress();
  EXPECT_EQ(p.grid_size, 27);
  EXPECT_EQ(p.done, (std::vector<std::int64_t>{0, 2}));
  EXPECT_EQ(p.failed, (std::vector<std::int64_t>{3}));
  ASSERT_EQ(p.missing.size(), 24u);
  EXPECT_EQ(format_ranges(p.missing), "1,4-26");
  EXPECT_EQ(Reader(path).progress().missing, p.missing);
}

}  // namespace
}  // namespace tumblegrasp::database::testing
