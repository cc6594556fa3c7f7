#pragma once
/// \file
/// The SQLite store of planned entries: writer (crash-safe, several processes on one file),
/// reader (checked load into a synthesizer Table), and maintenance (merge, export, validate,
/// diff). None of this is real-time: load once at init, then use the Table.
///
/// Errors are tumblegrasp::Error with a kind the CLI maps to sysexits.h:
///  - NoInput: the file does not exist or cannot be opened;
///  - Data: not a tumblegrasp database, a newer schema, corruption (SQLite errors, quick_check or
///    integrity_check failures, checksum mismatches, malformed rows), another scenario or grid;
///  - IO: a read or write failed (disk full, permissions while writing, lock timeout);
///  - Usage: bad arguments (e.g. an output file that already exists).
/// Every message starts with the file name.
///
/// Concurrency (SQLite WAL): every writing transaction is BEGIN IMMEDIATE, every connection has a
/// busy timeout, and each entry is written in its own transaction, so a crash loses at most the
/// entry being written and several processes on one host may write to one file. WAL needs all
/// processes on one host: on a cluster each task writes its own shard and merge() combines them.

#include "tumblegrasp/database/metadata.hpp"
#include "tumblegrasp/synthesizer/entry.hpp"
#include "tumblegrasp/synthesizer/table.hpp"

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace tumblegrasp::database {

namespace detail {
class Connection;
}

struct WriterOptions {
  int busy_timeout_ms = 60000;  ///< how long a transaction waits for another writer's lock (ms)
};

class Writer {
 public:
  /// Creates `path` with `metadata` (schema, scenario bundle, grid, versions, creation time), or
  /// opens an existing database after checking that it is a tumblegrasp database of this schema
  /// version made for the same scenario signature and grid (Error(Data) naming the difference
  /// otherwise). Safe when several processes create the same file at once.
  /// Throws Error(Usage) if metadata.grid has problems or the signature is empty.
  Writer(const std::string& path, const Metadata& metadata, WriterOptions options = {});
  ~Writer();
  Writer(Writer&&) noexcept;
  Writer& operator=(Writer&&) noexcept;

  /// Stores `entry` under entry.grid_index in one BEGIN IMMEDIATE transaction, replacing any entry
  /// already stored there. Throws Error(Usage) if the grid index is outside the grid, the key is
  /// not that grid node's key (relative tolerance 1e-9 of the spacing), or the entry has
  /// problems (synthesizer::find_problems; status-consistency rules of docs/database.md).
  void write(const synthesizer::Entry& entry);

  /// Done, failed and missing grid indices (a consistent snapshot).
  Progress progress() const;

  /// Stores `value` under `key` in the run_state table (the generator's memory between runs).
  void set_run_state(const std::string& key, const std::string& value);

  const Metadata& metadata() const noexcept { return metadata_; }
  const std::string& path() const noexcept { return path_; }

 private:
  std::string path_;
  Metadata metadata_;
  std::unique_ptr<detail::Connection> db_;
};

struct ReadOptions {
  /// If set, the stored scenario signature must equal it (Error(Data) naming both otherwise).
  std::optional<std::string> expected_signature;
  bool quick_check = true;      ///< run PRAGMA quick_check when opening
  int busy_timeout_ms = 60000;  ///< wait this long for a writer holding the lock (ms)
};

class Reader {
 public:
  /// Opens `path` read-only and checks, in this order: the file exists (NoInput), it is an SQLite
  /// database with application_id kApplicationId, user_version in [kOldestSchemaVersion, kSchemaVersion], quick_check
  /// passes, the metadata is complete and its checksum matches, and the expected signature.
  explicit Reader(const std::string& path, ReadOptions options = {});
  ~Reader();
  Reader(Reader&&) noexcept;
  Reader& operator=(Reader&&) noexcept;

  const Metadata& metadata() const noexcept { return metadata_; }
  const std::string& path() const noexcept { return path_; }

  /// Number of stored entries.
  std::int64_t count() const;
  /// All entries in ascending grid index, decoded and checked: checksums, BLOB sizes, encoding,
  /// key = grid node, and synthesizer::find_problems. Throws Error(Data) naming the grid index and
  /// field at the first bad row.
  std::vector<synthesizer::Entry> read_entries() const;
  /// The entry at `grid_index`, checked as read_entries(), or nullopt if none is stored.
  std::optional<synthesizer::Entry> read_entry(std::int64_t grid_index) const;
  /// read_entries() into a Table with the grid's KeySpec.
  synthesizer::Table load_table(synthesizer::TableOptions options = {}) const;
  Progress progress() const;
  /// The run_state value under `key`, or nullopt.
  std::optional<std::string> run_state(const std::string& key) const;
  /// "fnv1a64:<16 hex digits>" of every (grid_index, content checksum) pair in index order: equal
  /// exactly when the stored solutions are (up to checksum collisions); run statistics do not enter.
  std::string content_fingerprint() const;

 private:
  std::string path_;
  Metadata metadata_;
  std::unique_ptr<detail::Connection> db_;
};

/// Opens, checks (see Reader) and loads `path` into a Table in one call.
synthesizer::Table load_table(const std::string& path, const ReadOptions& read_options = {},
                              synthesizer::TableOptions table_options = {});

/// The merge policy: true if `a` is the better of two valid entries for the same grid index.
/// Usable beats not usable; among usable entries the lower cost wins, then the lower violation;
/// among the others the lower status value, then the lower violation; remaining ties go to the
/// entry already stored (returns false).
bool better_entry(const synthesizer::Entry& a, const synthesizer::Entry& b);

struct MergeConflict {
  std::int64_t grid_index = -1;
  std::string shard;  ///< file the incoming entry came from
  synthesizer::EntryStatus kept_status{}, other_status{};
  double kept_cost = 0.0, other_cost = 0.0;
  bool replaced = false;  ///< the incoming entry won and replaced the stored one
};

struct MergeRejection {
  std::string shard;
  std::int64_t grid_index = -1;
  std::string reason;
};

struct MergeReport {
  std::int64_t added = 0;                ///< grid indices new to the output
  std::int64_t identical = 0;            ///< entries already present with identical content (idempotence)
  std::vector<MergeConflict> conflicts;  ///< different entries for one index (the better is kept)
  std::vector<MergeRejection> rejected;  ///< invalid rows not merged
  std::vector<std::string> warnings;     ///< e.g. shards made by different code versions
};

/// Merges `shards` into `output` (created with the first shard's metadata if it does not exist),
/// one shard per BEGIN IMMEDIATE transaction. Every shard is opened as a Reader (quick_check,
/// identity, version); a shard of another scenario signature or grid is refused with Error(Data)
/// before any of its rows are written (a version-3 shard is read and its rows written as version 4). Invalid rows are
/// not merged and are reported. Idempotent: merging a shard again changes nothing.
MergeReport merge(const std::string& output, const std::vector<std::string>& shards, WriterOptions options = {});

/// Writes a self-contained copy of `source` to `destination` with VACUUM INTO (no WAL or journal
/// files, rollback journal mode, so it opens read-only on the robot), then re-opens it with full
/// checks. Throws Error(Usage) if `destination` exists.
void export_database(const std::string& source, const std::string& destination);

struct ValidationReport {
  std::int64_t entries = 0;
  std::int64_t usable = 0;
  std::vector<std::string> problems;  ///< each names the table, grid index and field
  bool ok() const noexcept { return problems.empty(); }
};

/// Full check of `path`: identity and version, PRAGMA integrity_check, metadata checksum and grid,
/// the signature if expected, and every row (checksum, BLOB sizes against dimensions, encoding,
/// NaN/inf, key inside the grid and equal to its node, status consistency, REAL copies equal to
/// the exact values, synthesizer::find_problems). Problems that prevent opening the file at all
/// (missing file, not a database, wrong application, newer version) throw as in Reader.
ValidationReport validate(const std::string& path, const std::optional<std::string>& expected_signature = {});

struct EntryDiff {
  std::int64_t grid_index = -1;
  std::optional<synthesizer::EntryStatus> status_a, status_b;  ///< empty when absent
  double cost_a = 0.0, cost_b = 0.0;                           ///< NaN when absent or not computed
  double violation_a = 0.0, violation_b = 0.0;                 ///< NaN when absent or not computed
};

/// Run statistics of one grid index present in both databases (wall times in s, host).
struct RunDiff {
  std::int64_t grid_index = -1;
  double wall_time_a = 0.0, wall_time_b = 0.0;  ///< whole entry (Entry::wall_time_s)
  std::string host_a, host_b;
};

struct DiffReport {
  std::vector<EntryDiff> added;    ///< in B only
  std::vector<EntryDiff> removed;  ///< in A only
  std::vector<EntryDiff> changed;  ///< in both with different solution content
  std::int64_t unchanged = 0;
  /// In both with different run statistics (wall times, host), whether or not the content changed.
  /// Informational: not counted by empty().
  std::vector<RunDiff> run_changes;
  std::vector<std::string> metadata_changes;  ///< e.g. "code_version: 0.1.0 -> 0.2.0"
  bool empty() const noexcept { return added.empty() && removed.empty() && changed.empty(); }
};

/// Entries added, removed and changed from `a` to `b` (both opened with full Reader checks;
/// rows compared by content checksum, which leaves out the run statistics; those are compared by
/// their own checksum into `run_changes`).
DiffReport diff(const std::string& a, const std::string& b);

}  // namespace tumblegrasp::database
