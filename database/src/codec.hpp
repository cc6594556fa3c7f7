#pragma once
// Entry <-> row encoding, checksums, and the checks shared by writer, reader and validation.

#include "sqlite.hpp"
#include "tumblegrasp/database/metadata.hpp"
#include "tumblegrasp/synthesizer/entry.hpp"

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace tumblegrasp::database::detail {

using Bytes = std::vector<unsigned char>;

/// FNV-1a 64 (over 64-bit little-endian words, then the tail bytes) over length-prefixed fields.
/// Detects every change confined to one word (each step is a bijection of the state); an
/// integrity check against bit rot, not a cryptographic hash.
class Hasher {
 public:
  void bytes(const void* data, std::size_t n) noexcept;
  void i64(std::int64_t v) noexcept;
  void f64(double v) noexcept;
  void field(const void* data, std::size_t n) noexcept;  // length, then bytes
  void text(const std::string& s) noexcept { field(s.data(), s.size()); }
  std::uint64_t value() const noexcept { return h_; }

 private:
  std::uint64_t h_ = 1469598103934665603ull;
};

inline constexpr int kNumScalars = 16;
inline constexpr int kNumRunScalars = 4;
inline constexpr int kNumArrays = 15;
inline constexpr int kNumStatsInts = 12;

/// One row of the entry table, exactly as stored. encode() and the SELECT path both fill it, and
/// compute_checksum() hashes it, so the writer and the reader hash the same bytes.
struct EncodedEntry {
  std::int64_t grid_index = -1, status = 0, seed = 0, key_dim = 0;
  Bytes key;
  double cost = 0, max_violation = 0, wall_time_s = 0, t_f1 = 0, t_f2 = 0, t_f3 = 0;  // REAL copies
  std::array<std::int64_t, kNumStatsInts> stats{};
  std::int64_t n_joints = 0, n_approach = 0, n_tracking = 0, n_parameters = 0;
  std::string scalar_type, byte_order;
  Bytes scalars;
  std::array<Bytes, kNumArrays> arrays;
  std::string failure;         // why the entry is not usable (solution content)
  std::string failure_record;  // the structured failure as JSON text, empty for none (stored NULL)
  std::int64_t checksum = 0;   // solution content only
  // Run statistics (wall times, host), kept out of `checksum` so that the same solution planned
  // twice has the same content checksum; `run_checksum` guards them against corruption.
  Bytes run_stats;
  std::string host;
  std::int64_t run_checksum = 0;

  std::int64_t compute_checksum() const noexcept;
  std::int64_t compute_run_checksum() const noexcept;
};

/// Column list shared by INSERT and SELECT, in EncodedEntry order. For SELECTs from a file of
/// `schema_version` 3 the missing `failure_record` is read as NULL (an empty record).
const std::string& entry_columns(int schema_version = kSchemaVersion);
/// "INSERT OR REPLACE INTO entry (...) VALUES (?, ...)".
const std::string& insert_entry_sql();

EncodedEntry encode(const synthesizer::Entry& e);
/// The failure_record column's text of `r` (empty for an empty record) and back. parse appends
/// "failure_record: ..." problems (never throws) and returns an empty record after one.
std::string encode_failure_record(const synthesizer::FailureRecord& r);
synthesizer::FailureRecord parse_failure_record(const std::string& text, std::vector<std::string>& problems);
void bind(Statement& insert, const EncodedEntry& row);
/// Reads the columns of entry_columns() from a SELECT positioned on a row. Throws Error(Data)
/// naming `path` and the grid index for a column of the wrong type.
EncodedEntry read_row(const Statement& select, const std::string& path);
/// Decodes a row; every problem (checksum, encoding, sizes) is appended to `problems` as
/// "field: message"; the result is meaningful only if no problem was added.
synthesizer::Entry decode(const EncodedEntry& row, std::vector<std::string>& problems);

/// Problems of an entry as stored at `grid_index` of `grid`: find_problems(), the key equal to the
/// grid node, and the status-consistency rules (docs/database.md).
std::vector<std::string> entry_problems(const synthesizer::Entry& e, const GridSpec& grid);

/// Differences between the REAL copies of a row and its exact values (validation only).
void append_copy_problems(const EncodedEntry& row, const synthesizer::Entry& e, std::vector<std::string>& problems);

// --- metadata

/// Checks application_id and user_version. A file with neither (a new, empty file) gives
/// `fresh` = true if it has no tables either. Throws Error(Data) otherwise.
void check_identity(Connection& db, bool& fresh);
/// Brings a readable older file (version 3) to kSchemaVersion, inside the caller's write
/// transaction: adds the failure_record column (NULL in every existing row, which stays valid).
void migrate(Connection& db, int from_version);
void write_metadata(Connection& db, const Metadata& m);
/// Reads and checks the metadata (completeness, grid, checksum); throws Error(Data).
Metadata read_metadata(Connection& db);
/// Throws Error(Data) naming `what` if `stored` was made for another scenario or grid.
void check_same_origin(const Metadata& stored, const Metadata& expected, const std::string& path,
                       const std::string& what);

std::string utc_now_iso8601();

/// `v` as number_text(v, kDigitsExact) (exact; "nan", "inf"), the form of numbers in messages and in
/// the failure_record column.
std::string num(double v);
/// The joint dimension of an entry: the largest of the rigidization plan's rows and the joint
/// arrays' rows (one rule for encoding and checking).
std::int64_t joints_of(const synthesizer::Entry& e);

}  // namespace tumblegrasp::database::detail
