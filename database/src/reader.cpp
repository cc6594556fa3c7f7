#include "codec.hpp"
#include "sqlite.hpp"
#include "tumblegrasp/database/database.hpp"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <system_error>

namespace tumblegrasp::database {

namespace sy = synthesizer;

namespace detail {

Progress read_progress(Connection& db, const GridSpec& grid) {
  Progress p;
  p.grid_size = grid.size();
  auto unplanned = [&](std::int64_t i) { (grid.in_range(i) ? p.missing : p.out_of_range).push_back(i); };
  Transaction tx(db, "reading the progress", Transaction::Kind::Read);
  Statement s(db, "SELECT grid_index, status FROM entry ORDER BY grid_index", "reading the progress");
  std::int64_t next = 0;
  while (s.step()) {
    const std::int64_t i = s.column_int(0);
    const auto status = static_cast<sy::EntryStatus>(s.column_int(1));
    if (i < next || i >= p.grid_size) continue;  // outside the grid: validation reports it
    for (; next < i; ++next) unplanned(next);
    next = i + 1;
    if (sy::is_usable(status))
      p.done.push_back(i);
    else if (status == sy::EntryStatus::NotSolved)
      unplanned(i);
    else
      p.failed.push_back(i);
  }
  for (; next < p.grid_size; ++next) unplanned(next);
  tx.commit();
  return p;
}

/// Opens a database for reading with the identity checks of Reader (shared with validate()).
std::unique_ptr<Connection> open_for_reading(const std::string& path, int busy_timeout_ms) {
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (ec || !std::filesystem::exists(status)) throw Error(path + ": no such file", ErrorKind::NoInput);
  if (!std::filesystem::is_regular_file(status)) throw Error(path + ": not a regular file", ErrorKind::NoInput);
  auto db = std::make_unique<Connection>(path, Connection::Mode::ReadOnly, busy_timeout_ms);
  bool fresh = false;
  check_identity(*db, fresh);
  if (fresh)
    throw Error(path + ": not a tumblegrasp database (an empty file or an empty SQLite database)", ErrorKind::Data);
  return db;
}

/// Runs PRAGMA quick_check or integrity_check; returns its messages ("ok" is none).
std::vector<std::string> run_check(Connection& db, const char* pragma) {
  std::vector<std::string> out;
  Statement s(db, std::string("PRAGMA ") + pragma, pragma);
  while (s.step()) {
    std::string msg = s.column_text(0);
    if (msg != "ok") out.push_back(std::move(msg));
  }
  return out;
}

sy::Entry checked_entry(const Statement& s, const std::string& path, const GridSpec& grid) {
  const EncodedEntry row = read_row(s, path);
  std::vector<std::string> problems;
  sy::Entry e = decode(row, problems);
  if (problems.empty()) problems = entry_problems(e, grid);
  if (!problems.empty()) {
    std::string msg = path + ": entry grid_index " + std::to_string(row.grid_index) + ": " + problems.front();
    if (problems.size() > 1) msg += " (and " + std::to_string(problems.size() - 1) + " more problems)";
    throw Error(msg, ErrorKind::Data);
  }
  return e;
}

}  // namespace detail

Reader::Reader(const std::string& path, ReadOptions options) : path_(path) {
  db_ = detail::open_for_reading(path, options.busy_timeout_ms);
  detail::Transaction tx(*db_, "opening", detail::Transaction::Kind::Read);
  if (options.quick_check) {
    const auto problems = detail::run_check(*db_, "quick_check");
    if (!problems.empty())
      throw Error(path + ": corrupt database (quick_check: " + problems.front() +
                      (problems.size() > 1 ? ", and " + std::to_string(problems.size() - 1) + " more)" : ")"),
                  ErrorKind::Data);
  }
  metadata_ = detail::read_metadata(*db_);
  tx.commit();
  if (options.expected_signature && *options.expected_signature != metadata_.scenario.signature)
    throw Error(path + ": made for another scenario: stored signature " + metadata_.scenario.signature + ", expected " +
                    *options.expected_signature + " (scenario '" + metadata_.scenario.source + "')",
                ErrorKind::Data);
}

Reader::~Reader() = default;
Reader::Reader(Reader&&) noexcept = default;
Reader& Reader::operator=(Reader&&) noexcept = default;

std::int64_t Reader::count() const {
  return db_->query_int("SELECT count(*) FROM entry", "counting entries");
}

std::vector<sy::Entry> Reader::read_entries() const {
  std::vector<sy::Entry> out;
  detail::Transaction tx(*db_, "reading entries", detail::Transaction::Kind::Read);
  out.reserve(static_cast<std::size_t>(count()));
  detail::Statement s(*db_,
                      "SELECT " + detail::entry_columns(metadata_.schema_version) + " FROM entry ORDER BY grid_index",
                      "reading entries");
  while (s.step()) out.push_back(detail::checked_entry(s, path_, metadata_.grid));
  tx.commit();
  return out;
}

std::optional<sy::Entry> Reader::read_entry(std::int64_t grid_index) const {
  detail::Statement s(*db_,
                      "SELECT " + detail::entry_columns(metadata_.schema_version) + " FROM entry WHERE grid_index = ?",
                      "reading an entry");
  s.bind(1, grid_index);
  if (!s.step()) return std::nullopt;
  return detail::checked_entry(s, path_, metadata_.grid);
}

sy::Table Reader::load_table(sy::TableOptions options) const {
  options.max_key_norm = std::min(options.max_key_norm, metadata_.grid.max_key_norm);
  return sy::Table(metadata_.grid.key_spec, read_entries(), std::move(options));
}

Progress Reader::progress() const {
  return detail::read_progress(*db_, metadata_.grid);
}

std::optional<std::string> Reader::run_state(const std::string& key) const {
  detail::Statement s(*db_, "SELECT value FROM run_state WHERE key = ?", "reading the run state");
  s.bind(1, std::string_view(key));
  if (!s.step()) return std::nullopt;
  return s.column_text(0);
}

std::string Reader::content_fingerprint() const {
  detail::Hasher h;
  detail::Statement s(*db_, "SELECT grid_index, checksum FROM entry ORDER BY grid_index", "reading the checksums");
  while (s.step()) {
    h.i64(s.column_int(0));
    h.i64(s.column_int(1));
  }
  char buf[32];
  std::snprintf(buf, sizeof buf, "fnv1a64:%016llx", static_cast<unsigned long long>(h.value()));
  return buf;
}

sy::Table load_table(const std::string& path, const ReadOptions& read_options, sy::TableOptions table_options) {
  return Reader(path, read_options).load_table(std::move(table_options));
}

}  // namespace tumblegrasp::database
