#pragma once
/// \file
/// What a database says about itself: file identity and schema version, the scenario it was
/// planned for (a self-contained bundle), the planning grid, and the code that produced it.
/// schemas/database.sql is the DDL; docs/database.md describes every field.

#include "tumblegrasp/core/error.hpp"
#include "tumblegrasp/synthesizer/entry.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <limits>
#include <map>
#include <string>
#include <vector>

namespace tumblegrasp::database {

/// PRAGMA application_id of every tumblegrasp database: 'TGDB' as a big-endian 32-bit integer.
inline constexpr std::int32_t kApplicationId = 0x54474442;
/// PRAGMA user_version this build writes. It reads kOldestSchemaVersion (3: no structured failure
/// records; its rows read with empty ones) to kSchemaVersion; a Writer opening a version-3 file
/// migrates it in place (schemas/database.sql). Versions 1 (wall times inside the content checksum)
/// and 2 (no start kinds, failure reasons or tumble limit) are refused with a message naming both
/// versions; re-plan such a file.
inline constexpr int kSchemaVersion = 4;
inline constexpr int kOldestSchemaVersion = 3;

/// The schema DDL (schemas/database.sql), compiled into the library.
const std::string& schema_sql();

/// The planning grid: a Cartesian product of uniformly spaced node values per key dimension.
/// Node i of dimension d is lower[d] + i (upper[d] - lower[d]) / (counts[d] - 1) (lower[d] if
/// counts[d] = 1). Grid indices are row-major: the last dimension varies fastest.
struct GridSpec {
  synthesizer::KeySpec key_spec;     ///< names and units of the dimensions (SI)
  std::vector<double> lower;         ///< first node per dimension (key units)
  std::vector<double> upper;         ///< last node per dimension (key units), >= lower
  std::vector<std::int64_t> counts;  ///< nodes per dimension, >= 1
  /// Nodes whose key norm exceeds this (relative tolerance 1e-9) are out of range: not planned,
  /// reported as such by progress() and refused by the Table's lookup (the tumble-rate limit,
  /// rad/s). Infinity: no limit.
  double max_key_norm = std::numeric_limits<double>::infinity();

  std::size_t dimensions() const noexcept { return counts.size(); }
  /// Number of grid nodes (product of counts).
  std::int64_t size() const noexcept;
  /// Key of grid node `index` (0 <= index < size()). Throws Error(Usage) otherwise.
  Eigen::VectorXd key(std::int64_t index) const;
  /// True if node `index` lies within max_key_norm.
  bool in_range(std::int64_t index) const;
  /// Per-dimension node indices of grid index `index` (row-major) and back.
  std::vector<std::int64_t> coordinates(std::int64_t index) const;
  std::int64_t index(const std::vector<std::int64_t>& coordinates) const;
  /// Grid indices one node away along one dimension, ascending.
  std::vector<std::int64_t> neighbours(std::int64_t index) const;
  /// Problems (sizes, non-finite values, upper < lower, counts < 1, a single-node dimension with
  /// upper != lower, more than 2^62 nodes), each naming the field; empty when valid.
  std::vector<std::string> problems() const;
  bool operator==(const GridSpec& other) const;
};

/// A scenario as stored: everything needed to rebuild it without the source tree.
struct ScenarioBundle {
  std::string text;                          ///< full scenario file text
  std::string source;                        ///< where it was read from when planning (informational)
  std::map<std::string, std::string> files;  ///< model files: path as written -> text
  /// Signature computed by the caller (planner::scenario_signature); the database compares it,
  /// it does not compute it (the database component does not depend on the planner).
  std::string signature;
};

/// Everything in the meta, scenario_file, grid_dimension and dependency tables.
struct Metadata {
  ScenarioBundle scenario;
  GridSpec grid;
  std::string code_version;  ///< empty when writing = code_version() of this build
  /// Library and tool versions (name -> version). The writer adds sqlite, eigen and compiler.
  std::map<std::string, std::string> dependencies;
  std::uint64_t global_seed = 0;        ///< seed from which every entry's seed is derived
  std::string created_utc;              ///< ISO 8601 UTC; set when the file is created
  int schema_version = kSchemaVersion;  ///< set by the reader from PRAGMA user_version
};

/// Version of this build: "<project version> (git <commit>[-dirty])" or "<project version>".
const std::string& code_version();

/// Resume information of a database against its grid.
struct Progress {
  std::int64_t grid_size = 0;
  std::vector<std::int64_t> done;          ///< grid indices with a usable entry (Optimal, Acceptable)
  std::vector<std::int64_t> failed;        ///< entries that were planned but are not usable (Infeasible, SolverFailed)
  std::vector<std::int64_t> missing;       ///< in-range grid indices without an entry, or with status NotSolved
  std::vector<std::int64_t> out_of_range;  ///< nodes beyond GridSpec::max_key_norm without an entry
};

/// "0-3,7,9-10": ascending indices as compact ranges (e.g. for `sbatch --array`).
std::string format_ranges(const std::vector<std::int64_t>& sorted_indices);

}  // namespace tumblegrasp::database
