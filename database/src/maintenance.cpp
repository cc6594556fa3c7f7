// merge, export, validate, diff.
#include "codec.hpp"
#include "sqlite.hpp"
#include "tumblegrasp/database/database.hpp"
#include "tumblegrasp/database/test_hooks.hpp"
#include "tumblegrasp/database/write_target.hpp"

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <system_error>

namespace tumblegrasp::database {

namespace sy = synthesizer;

namespace detail {
std::unique_ptr<Connection> open_for_writing(const std::string& path, Metadata& metadata, const WriterOptions& options);
std::unique_ptr<Connection> open_for_reading(const std::string& path, int busy_timeout_ms);
std::vector<std::string> run_check(Connection& db, const char* pragma);
}  // namespace detail

namespace {

bool same_file(const std::string& a, const std::string& b) {
  std::error_code ec;
  return std::filesystem::equivalent(a, b, ec) && !ec;
}

double nan() {
  return std::numeric_limits<double>::quiet_NaN();
}

}  // namespace

bool better_entry(const sy::Entry& a, const sy::Entry& b) {
  const bool ua = sy::is_usable(a.status), ub = sy::is_usable(b.status);
  if (ua != ub) return ua;
  // NaN never wins a comparison, so a finite value beats a NaN one.
  auto less = [](double x, double y) { return (x < y) || (!std::isnan(x) && std::isnan(y)); };
  if (ua) {
    if (less(a.cost, b.cost)) return true;
    if (less(b.cost, a.cost)) return false;
    return less(a.max_constraint_violation, b.max_constraint_violation);
  }
  if (a.status != b.status) return static_cast<int>(a.status) < static_cast<int>(b.status);
  return less(a.max_constraint_violation, b.max_constraint_violation);
}

namespace {

void check_merge_arguments(const std::string& output, const std::vector<std::string>& shards) {
  if (shards.empty()) throw Error(output + ": merge needs at least one shard", ErrorKind::Usage);
  for (const auto& s : shards)
    if (s == output || same_file(s, output))
      throw Error(output + ": the output is also given as a shard", ErrorKind::Usage);
}

// Reads the shard row `rows` is on into `row` and `incoming`; returns its problems (decoding, the
// entry checks against `grid`, or the Error a bad column threw), empty for a good row.
std::vector<std::string> read_incoming(const detail::Statement& rows, const std::string& shard_path,
                                       const GridSpec& grid, detail::EncodedEntry& row, sy::Entry& incoming) {
  std::vector<std::string> problems;
  try {
    row = detail::read_row(rows, shard_path);
    incoming = detail::decode(row, problems);
    if (problems.empty()) problems = detail::entry_problems(incoming, grid);
  } catch (const Error& e) {
    problems.push_back(e.what());
  }
  return problems;
}

// Compares `incoming` (encoded as `canonical`) with the output's entry at its grid index (`find`
// prepared on the output) and counts it in `report` as added, identical or a conflict; returns
// whether the incoming entry is to be written.
bool weigh_against_output(detail::Statement& find, const std::string& output, const std::string& shard_path,
                          const sy::Entry& incoming, const detail::EncodedEntry& canonical, MergeReport& report) {
  find.bind(1, incoming.grid_index);
  bool write = true;
  if (find.step()) {
    std::vector<std::string> existing_problems;
    const detail::EncodedEntry existing_row = detail::read_row(find, output);
    const sy::Entry existing = detail::decode(existing_row, existing_problems);
    if (existing_problems.empty() && existing_row.checksum == canonical.checksum) {
      ++report.identical;
      write = false;
    } else {
      const bool replace = !existing_problems.empty() || better_entry(incoming, existing);
      MergeConflict c;
      c.grid_index = incoming.grid_index;
      c.shard = shard_path;
      c.replaced = replace;
      const sy::Entry& kept = replace ? incoming : existing;
      const sy::Entry& other = replace ? existing : incoming;
      c.kept_status = kept.status;
      c.kept_cost = kept.cost;
      c.other_status = other.status;
      c.other_cost = other.cost;
      report.conflicts.push_back(c);
      write = replace;
    }
  } else {
    ++report.added;
  }
  find.reset();
  return write;
}

// Merges the rows of shard `shard_number` into `out` in one write transaction. The rows are read
// independently of the Reader API so that one bad row is reported and skipped instead of
// aborting the shard.
void merge_shard(detail::Connection& out, const Metadata& out_meta, const Reader& shard, const std::string& output,
                 const std::string& shard_path, std::size_t shard_number, const WriterOptions& options,
                 MergeReport& report) {
  auto in = detail::open_for_reading(shard_path, options.busy_timeout_ms);
  detail::Transaction read_tx(*in, "reading the shard", detail::Transaction::Kind::Read);
  detail::Statement rows(
      *in, "SELECT " + detail::entry_columns(shard.metadata().schema_version) + " FROM entry ORDER BY grid_index",
      "reading the shard's entries");
  detail::Transaction tx(out, "merging " + shard_path);
  detail::Statement find(out, "SELECT " + detail::entry_columns() + " FROM entry WHERE grid_index = ?",
                         "reading the output's entry");
  detail::Statement insert(out, detail::insert_entry_sql(), "writing a merged entry");
  while (rows.step()) {
    detail::EncodedEntry row;
    sy::Entry incoming;
    const std::vector<std::string> problems = read_incoming(rows, shard_path, out_meta.grid, row, incoming);
    if (!problems.empty()) {
      report.rejected.push_back({shard_path, row.grid_index, problems.front()});
      continue;
    }
    const detail::EncodedEntry canonical = detail::encode(incoming);
    if (weigh_against_output(find, output, shard_path, incoming, canonical, report)) {
      detail::bind(insert, canonical);
      insert.step();
      insert.reset();
    }
  }
  if (test_hooks::in_transaction)
    test_hooks::in_transaction(test_hooks::Point::MergeCommit, static_cast<std::int64_t>(shard_number));
  tx.commit();
  read_tx.commit();
}

}  // namespace

MergeReport merge(const std::string& output, const std::vector<std::string>& shards, WriterOptions options) {
  check_merge_arguments(output, shards);
  check_writable(output);
  MergeReport report;
  std::unique_ptr<detail::Connection> out;
  Metadata out_meta;
  for (std::size_t shard_number = 0; shard_number < shards.size(); ++shard_number) {
    const std::string& shard_path = shards[shard_number];
    const Reader shard(shard_path);
    if (!out) {
      out_meta = shard.metadata();
      out = detail::open_for_writing(output, out_meta, options);
    }
    detail::check_same_origin(shard.metadata(), out_meta, shard_path, "refusing to merge this shard");
    if (shard.metadata().code_version != out_meta.code_version)
      report.warnings.push_back(shard_path + ": made by code version '" + shard.metadata().code_version +
                                "', the output records '" + out_meta.code_version + "'");
    merge_shard(*out, out_meta, shard, output, shard_path, shard_number, options, report);
  }
  return report;
}

void export_database(const std::string& source, const std::string& destination) {
  std::error_code ec;
  if (std::filesystem::exists(destination, ec))
    throw Error(destination + ": already exists (export never overwrites)", ErrorKind::Usage);
  check_writable(destination);
  const Reader reader(source);
  (void)reader.read_entries();  // refuse to export rows that would not load
  const std::string tmp = destination + ".tmp-" + std::to_string(::getpid());
  std::filesystem::remove(tmp, ec);
  {
    detail::Connection db(source, detail::Connection::Mode::ReadOnly, 60000);
    detail::Statement s(db, "VACUUM INTO ?", "VACUUM INTO " + destination);
    s.bind(1, std::string_view(tmp));
    try {
      s.step();
    } catch (...) {
      std::filesystem::remove(tmp, ec);
      throw;
    }
  }
  try {
    {
      detail::Connection db(tmp, detail::Connection::Mode::ReadWriteCreate, 60000);
      detail::Statement s(db, "PRAGMA journal_mode=DELETE", "setting the rollback journal mode");
      if (!s.step() || s.column_text(0) != "delete")
        throw Error(destination + ": cannot switch the exported file to rollback journal mode", ErrorKind::IO);
    }
    const Reader check(tmp);
    (void)check.read_entries();
    if (test_hooks::in_transaction) test_hooks::in_transaction(test_hooks::Point::ExportRename, 0);
  } catch (...) {
    std::filesystem::remove(tmp, ec);
    throw;
  }
  std::filesystem::rename(tmp, destination, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    throw Error(destination + ": cannot move the exported file into place: " + ec.message(), ErrorKind::IO);
  }
}

ValidationReport validate(const std::string& path, const std::optional<std::string>& expected_signature) {
  ValidationReport report;
  auto db = detail::open_for_reading(path, 60000);
  detail::Transaction tx(*db, "validating", detail::Transaction::Kind::Read);
  for (const auto& p : detail::run_check(*db, "integrity_check")) report.problems.push_back("integrity_check: " + p);
  Metadata meta;
  try {
    meta = detail::read_metadata(*db);
  } catch (const Error& e) {
    report.problems.push_back(e.what());
    return report;
  }
  if (expected_signature && *expected_signature != meta.scenario.signature)
    report.problems.push_back("meta: made for another scenario: stored signature " + meta.scenario.signature +
                              ", expected " + *expected_signature);
  detail::Statement s(*db, "SELECT " + detail::entry_columns(meta.schema_version) + " FROM entry ORDER BY grid_index",
                      "validating entries");
  while (s.step()) {
    ++report.entries;
    std::vector<std::string> problems;
    std::int64_t index = -1;
    try {
      const detail::EncodedEntry row = detail::read_row(s, path);
      index = row.grid_index;
      const sy::Entry e = detail::decode(row, problems);
      if (problems.empty()) {
        problems = detail::entry_problems(e, meta.grid);
        detail::append_copy_problems(row, e, problems);
        if (problems.empty() && sy::is_usable(e.status)) ++report.usable;
      }
    } catch (const Error& e) {
      problems.push_back(e.what());
    }
    for (const auto& p : problems) report.problems.push_back("entry grid_index " + std::to_string(index) + ": " + p);
  }
  tx.commit();
  return report;
}

DiffReport diff(const std::string& a_path, const std::string& b_path) {
  const Reader a(a_path), b(b_path);
  DiffReport report;
  const Metadata &ma = a.metadata(), &mb = b.metadata();
  auto note = [&](const std::string& field, const std::string& x, const std::string& y) {
    if (x != y) report.metadata_changes.push_back(field + ": " + x + " -> " + y);
  };
  note("scenario.signature", ma.scenario.signature, mb.scenario.signature);
  note("code_version", ma.code_version, mb.code_version);
  note("schema_version", std::to_string(ma.schema_version), std::to_string(mb.schema_version));
  if (!(ma.grid == mb.grid)) report.metadata_changes.push_back("grid: differs");
  for (const auto& [name, version] : mb.dependencies) {
    const auto it = ma.dependencies.find(name);
    note("dependency " + name, it == ma.dependencies.end() ? "(none)" : it->second, version);
  }
  for (const auto& [name, version] : ma.dependencies)
    if (!mb.dependencies.count(name)) note("dependency " + name, version, "(none)");

  struct Stored {
    sy::Entry entry;
    std::int64_t checksum, run_checksum;
  };
  std::map<std::int64_t, Stored> in_a;
  for (auto& e : a.read_entries()) {
    const auto row = detail::encode(e);
    in_a.emplace(e.grid_index, Stored{std::move(e), row.checksum, row.run_checksum});
  }
  for (const auto& e : b.read_entries()) {
    const auto row = detail::encode(e);
    EntryDiff d;
    d.grid_index = e.grid_index;
    d.status_b = e.status;
    d.cost_b = e.cost;
    d.violation_b = e.max_constraint_violation;
    const auto it = in_a.find(e.grid_index);
    if (it == in_a.end()) {
      d.cost_a = d.violation_a = nan();
      report.added.push_back(d);
      continue;
    }
    const sy::Entry& old = it->second.entry;
    d.status_a = old.status;
    d.cost_a = old.cost;
    d.violation_a = old.max_constraint_violation;
    if (it->second.checksum == row.checksum)
      ++report.unchanged;
    else
      report.changed.push_back(d);
    if (it->second.run_checksum != row.run_checksum)
      report.run_changes.push_back({e.grid_index, old.wall_time_s, e.wall_time_s, old.host, e.host});
    in_a.erase(it);
  }
  for (const auto& [index, value] : in_a) {
    EntryDiff d;
    d.grid_index = index;
    d.status_a = value.entry.status;
    d.cost_a = value.entry.cost;
    d.violation_a = value.entry.max_constraint_violation;
    d.cost_b = d.violation_b = nan();
    report.removed.push_back(d);
  }
  return report;
}

}  // namespace tumblegrasp::database
