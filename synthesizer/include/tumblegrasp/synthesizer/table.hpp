#pragma once
/// \file
/// The in-memory table of entries and its real-time lookup.
///
/// Distance. Keys are compared in the scaled Euclidean metric d(a, b) = |(a - b) ./ key_scale|
/// (key_scale defaults to 1, so with the default key the distance is in rad/s).
///
/// Index. If the keys of all entries (usable or not) form a full regular grid (every node of a
/// Cartesian product of uniformly spaced values present exactly once), select() finds the nearest
/// node in O(1) by rounding. A kd-tree over the usable entries serves scattered or partial sets,
/// and grids whose nearest node is not usable. Ties go to the smallest entry index, exactly as a
/// brute-force scan.
///
/// Coverage. A query is Inside when its distance to the selected usable entry is at most
/// coverage_radius and, for a regular grid, it also lies in the grid's box. The default radius is
/// half the diagonal of a grid cell (every point of a complete grid's box is that close to a node)
/// and, for scattered sets, sqrt(dim)/2 times the largest nearest-neighbour distance between usable
/// entries (the same rule for a grid with missing nodes). Outside queries still get the nearest
/// usable entry with Result::OutsideCoverage, unless farther than max_distance (ErrorOutOfRange).
///
/// Blending (BlendMode::Multilinear, full regular grids only). Inside the grid box the
/// rigidization plan is the multilinear interpolation of the 2^dim corners of the enclosing cell,
/// but only if every corner with a non-zero weight is usable and compatible with the nearest
/// corner: the same number of joints and parameters, the same duration (within 1e-12 s), and
/// max |difference| <= blend_max_parameter_difference in every parameter (rad), q_start (rad) and
/// qd_start (rad/s). Neighbours that converged to different local minima (different elbow or wrist
/// branches) fail this test, and the nearest entry's plan is used unblended. Approach/tracking
/// references are always the nearest entry's. Scattered sets are never blended.

#include "tumblegrasp/synthesizer/entry.hpp"
#include "tumblegrasp/synthesizer/result.hpp"

#include <Eigen/Core>

#include <cstddef>
#include <limits>
#include <memory>
#include <span>
#include <vector>

namespace tumblegrasp::synthesizer {

namespace detail {
class KdTree;
}

enum class BlendMode {
  Nearest,      ///< always the nearest usable entry's plan (default: every plan served is a solved NLP)
  Multilinear,  ///< multilinear blending of compatible grid neighbours (see file comment)
};

struct TableOptions {
  /// Per-dimension scale of the distance metric (units of the key); empty = all 1.
  std::vector<double> key_scale;
  /// Detect a full regular grid and use O(1) indexing for it.
  bool detect_grid = true;
  BlendMode blend = BlendMode::Nearest;
  /// Compatibility threshold for blending (rad, rad/s).
  double blend_max_parameter_difference = 0.1;
  /// Coverage radius in the scaled metric; NaN = automatic (see file comment).
  double coverage_radius = std::numeric_limits<double>::quiet_NaN();
  /// Queries farther than this (scaled metric) from every usable entry give ErrorOutOfRange.
  double max_distance = std::numeric_limits<double>::infinity();
  /// Queries whose key norm (key units, unscaled) exceeds this by more than kMaxKeyNormSlack
  /// relative give ErrorBeyondTumbleLimit: the database's tumble-rate limit (database::load_table
  /// sets it from the grid). Infinity: no limit.
  double max_key_norm = std::numeric_limits<double>::infinity();
  /// The relative slack of max_key_norm: a key on the limit up to rounding is served.
  static constexpr double kMaxKeyNormSlack = 1e-9;
};

enum class Coverage { Inside, Outside };

/// Regular-grid description (valid when Table::is_regular_grid()).
struct GridInfo {
  std::vector<double> lower;        ///< first node value per dimension (key units)
  std::vector<double> spacing;      ///< node spacing per dimension (0 for a single node)
  std::vector<std::size_t> counts;  ///< nodes per dimension
};

/// Result of a select(); caller-owned, created once by Table::make_selection().
struct Selection {
  static constexpr std::size_t npos = static_cast<std::size_t>(-1);
  const Entry* entry = nullptr;  ///< nearest usable entry (references come from it); null on error
  std::size_t index = npos;      ///< its index in Table::entries()
  double distance = std::numeric_limits<double>::quiet_NaN();  ///< scaled key distance to `entry`
  Coverage coverage = Coverage::Outside;
  bool blended = false;  ///< plan() is a blend of `blend_sources` grid neighbours
  int blend_sources = 0;
  RigidizationPlan blend_plan;  ///< storage for the blended plan (sized by make_selection)

  /// The rigidization plan to hand to RigidizationSynthesizer::start(). Valid while the Table lives
  /// and this Selection is not modified. Requires a successful select (entry != nullptr).
  const RigidizationPlan& plan() const noexcept { return blended ? blend_plan : entry->rigidization; }
};

class Table {
 public:
  /// Builds the index. Throws tumblegrasp::Error naming the entry (index and grid index) and field
  /// for any problem found by find_problems(), key_scale entries that are not finite and > 0, or
  /// Multilinear blending with more than 4 key dimensions (16 corners is the real-time cap).
  /// Infeasible entries are kept (for round trips and statistics) but never selected.
  Table(KeySpec key_spec, std::vector<Entry> entries, TableOptions options = {});
  ~Table();
  Table(Table&&) noexcept;
  Table& operator=(Table&&) noexcept;
  Table(const Table&) = delete;
  Table& operator=(const Table&) = delete;

  const KeySpec& key_spec() const noexcept { return key_spec_; }
  std::size_t key_size() const noexcept { return key_spec_.size(); }
  const TableOptions& options() const noexcept { return options_; }
  std::span<const Entry> entries() const noexcept { return entries_; }
  std::size_t size() const noexcept { return entries_.size(); }
  std::size_t num_usable() const noexcept { return usable_.size(); }
  /// Joints of the usable entries (all equal; 0 if none).
  int num_joints() const noexcept { return num_joints_; }
  bool is_regular_grid() const noexcept { return grid_; }
  const GridInfo& grid() const noexcept { return grid_info_; }
  /// Effective coverage radius (scaled metric).
  double coverage_radius() const noexcept { return coverage_radius_; }

  /// A Selection with buffers sized for this table (allocates; call at init).
  Selection make_selection() const;

  /// Nearest usable entry to `key` (key_size() values, SI). Returns Ok (Inside), OutsideCoverage,
  /// ErrorInvalidInput (NaN/inf or null), ErrorOutOfRange (beyond max_distance), or
  /// ErrorNoUsableEntry; on errors out.entry is null. Allocation-free, noexcept.
  Result select(const double* key, Selection& out) const noexcept;
  Result select(const Eigen::VectorXd& key, Selection& out) const noexcept;

 private:
  std::size_t grid_nearest(const double* scaled) const noexcept;
  bool in_grid_box(const double* key) const noexcept;
  bool blend(const double* key, std::size_t nearest, Selection& out) const noexcept;
  double scaled_distance2(const double* scaled_query, std::size_t entry) const noexcept;

  KeySpec key_spec_;
  std::vector<Entry> entries_;
  TableOptions options_;
  std::size_t dim_ = 0;
  int num_joints_ = 0;
  std::vector<double> inv_scale_;
  std::vector<double> scaled_keys_;  // size() x dim, row-major
  std::vector<std::size_t> usable_;  // usable entry indices (kd-tree point i = usable_[i])
  std::unique_ptr<detail::KdTree> tree_;
  bool grid_ = false;
  GridInfo grid_info_;
  std::vector<std::size_t> strides_;
  std::vector<std::size_t> node_entry_;  // grid node -> entry index
  double coverage_radius_ = 0.0;
};

}  // namespace tumblegrasp::synthesizer
