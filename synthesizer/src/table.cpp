#include "tumblegrasp/synthesizer/table.hpp"

#include "kd_tree.hpp"

#include <tumblegrasp/core/error.hpp>

#include <algorithm>
#include <cmath>
#include <string>

namespace tumblegrasp::synthesizer {
namespace {

constexpr std::size_t max_key_dim = 16;   // scaled queries live in a stack buffer of this size
constexpr std::size_t max_blend_dim = 4;  // 2^4 = 16 corners at most in the hot path

std::string where(std::size_t i, const Entry& e) {
  return "Table: entry " + std::to_string(i) + " (grid index " + std::to_string(e.grid_index) + "): ";
}

// Checks the key spec and the options for a key of `dim` dimensions (an empty key_scale becomes
// all ones) and returns 1 / key_scale per dimension. Throws Error naming the bad field.
std::vector<double> checked_inverse_scale(const KeySpec& key_spec, std::size_t dim, TableOptions& options) {
  if (dim < 1 || dim > max_key_dim)
    throw Error("Table: key_spec has " + std::to_string(dim) + " dimensions, expected 1.." +
                std::to_string(max_key_dim));
  if (key_spec.units.size() != dim)
    throw Error("Table: key_spec.units has " + std::to_string(key_spec.units.size()) + " entries, expected " +
                std::to_string(dim) + " (one per name)");
  if (options.key_scale.empty()) options.key_scale.assign(dim, 1.0);
  if (options.key_scale.size() != dim)
    throw Error("Table: options.key_scale has " + std::to_string(options.key_scale.size()) + " values, expected " +
                std::to_string(dim));
  std::vector<double> inv_scale(dim);
  for (std::size_t d = 0; d < dim; ++d) {
    const double s = options.key_scale[d];
    if (!(std::isfinite(s) && s > 0.0))
      throw Error("Table: options.key_scale[" + std::to_string(d) + "] = " + std::to_string(s) +
                  ", expected finite > 0");
    inv_scale[d] = 1.0 / s;
  }
  if (options.blend == BlendMode::Multilinear && dim > max_blend_dim)
    throw Error("Table: options.blend = Multilinear supports at most " + std::to_string(max_blend_dim) +
                " key dimensions, the key has " + std::to_string(dim));
  if (!(options.blend_max_parameter_difference >= 0.0))
    throw Error("Table: options.blend_max_parameter_difference must be >= 0, got " +
                std::to_string(options.blend_max_parameter_difference));
  if (!(options.max_distance > 0.0))
    throw Error("Table: options.max_distance must be > 0, got " + std::to_string(options.max_distance));
  if (!(options.max_key_norm > 0.0))
    throw Error("Table: options.max_key_norm must be > 0, got " + std::to_string(options.max_key_norm));
  return inv_scale;
}

// Axis `d` of the entries' keys as a grid: its first value, spacing and node count into `grid`,
// the axis's tolerance (1e-9 of its range) into `tol`; false if the distinct values (within tol)
// are not evenly spaced.
bool grid_axis(const std::vector<Entry>& entries, std::size_t d, GridInfo& grid, double& tol) {
  const std::size_t n = entries.size();
  std::vector<double> v(n);
  for (std::size_t i = 0; i < n; ++i) v[i] = entries[i].key(static_cast<Eigen::Index>(d));
  std::sort(v.begin(), v.end());
  const double range = v.back() - v.front();
  tol = 1e-9 * range;
  std::vector<double> uniq{v.front()};
  for (double x : v)
    if (x - uniq.back() > tol) uniq.push_back(x);
  const std::size_t c = uniq.size();
  const double spacing = (c > 1) ? range / static_cast<double>(c - 1) : 0.0;
  bool even = true;
  for (std::size_t i = 0; i < c; ++i)
    if (std::abs(uniq[i] - (v.front() + static_cast<double>(i) * spacing)) > tol) even = false;
  grid.lower[d] = v.front();
  grid.spacing[d] = spacing;
  grid.counts[d] = c;
  return even;
}

// Each entry's grid node (column-major `strides`) into `node_entry`; false if a key is off its
// node (beyond `tol`) or two entries share a node.
bool assign_grid_nodes(const std::vector<Entry>& entries, const GridInfo& grid, const std::vector<double>& tol,
                       const std::vector<std::size_t>& strides, std::vector<std::size_t>& node_entry) {
  const std::size_t dim = strides.size();
  node_entry.assign(entries.size(), static_cast<std::size_t>(-1));
  for (std::size_t i = 0; i < entries.size(); ++i) {
    std::size_t node = 0;
    bool on_node = true;
    for (std::size_t d = 0; d < dim; ++d) {
      const double x = entries[i].key(static_cast<Eigen::Index>(d));
      const double sp = grid.spacing[d];
      const auto k = sp > 0.0 ? static_cast<std::size_t>(std::llround((x - grid.lower[d]) / sp)) : 0;
      if (std::abs(x - (grid.lower[d] + static_cast<double>(k) * sp)) > tol[d]) on_node = false;
      node += k * strides[d];
    }
    if (!on_node) return false;
    if (node_entry[node] != static_cast<std::size_t>(-1)) return false;  // duplicate key
    node_entry[node] = i;
  }
  return true;
}

// Regular-grid detection on all entries of a `dim`-dimensional key (a grid with infeasible nodes is
// still a grid): true with `grid`, `strides` and `node_entry` filled if the keys are exactly the
// nodes of a full grid, one entry per node; false with all three empty otherwise.
bool detect_grid(const std::vector<Entry>& entries, std::size_t dim, GridInfo& grid, std::vector<std::size_t>& strides,
                 std::vector<std::size_t>& node_entry) {
  const std::size_t n = entries.size();
  bool regular = true;
  grid.lower.assign(dim, 0.0);
  grid.spacing.assign(dim, 0.0);
  grid.counts.assign(dim, 1);
  std::vector<double> tol(dim, 0.0);
  std::size_t product = 1;
  for (std::size_t d = 0; d < dim && regular; ++d) {
    if (!grid_axis(entries, d, grid, tol[d])) regular = false;
    const std::size_t c = grid.counts[d];
    if (product > n / c + 1) regular = false;  // overflow guard; the product test below decides
    product *= c;
  }
  if (regular && product != n) regular = false;
  if (regular) {
    strides.assign(dim, 1);
    for (std::size_t d = 1; d < dim; ++d) strides[d] = strides[d - 1] * grid.counts[d - 1];
    regular = assign_grid_nodes(entries, grid, tol, strides, node_entry);
  }
  if (!regular) {
    grid = GridInfo{};
    strides.clear();
    node_entry.clear();
  }
  return regular;
}

}  // namespace

Table::~Table() = default;
Table::Table(Table&&) noexcept = default;
Table& Table::operator=(Table&&) noexcept = default;

Table::Table(KeySpec key_spec, std::vector<Entry> entries, TableOptions options)
    : key_spec_(std::move(key_spec)), entries_(std::move(entries)), options_(std::move(options)) {
  dim_ = key_spec_.size();
  inv_scale_ = checked_inverse_scale(key_spec_, dim_, options_);

  const std::size_t n = entries_.size();
  scaled_keys_.resize(n * dim_);
  for (std::size_t i = 0; i < n; ++i) {
    const Entry& e = entries_[i];
    const auto problems = find_problems(e, dim_);
    if (!problems.empty()) {
      std::string msg = where(i, e) + problems.front();
      for (std::size_t p = 1; p < problems.size(); ++p) msg += "; " + problems[p];
      throw Error(msg);
    }
    for (std::size_t d = 0; d < dim_; ++d)
      scaled_keys_[i * dim_ + d] = e.key(static_cast<Eigen::Index>(d)) * inv_scale_[d];
    if (is_usable(e.status)) {
      if (usable_.empty()) {
        num_joints_ = e.num_joints();
      } else if (e.num_joints() != num_joints_) {
        throw Error(where(i, e) + "has " + std::to_string(e.num_joints()) + " joints, expected " +
                    std::to_string(num_joints_) + " like entry " + std::to_string(usable_.front()));
      }
      usable_.push_back(i);
    }
  }
  std::vector<double> usable_points(usable_.size() * dim_);
  for (std::size_t u = 0; u < usable_.size(); ++u)
    std::copy_n(&scaled_keys_[usable_[u] * dim_], dim_, &usable_points[u * dim_]);
  tree_ = std::make_unique<detail::KdTree>();
  tree_->build(usable_points.data(), usable_.size(), dim_);

  if (options_.detect_grid && n > 0) grid_ = detect_grid(entries_, dim_, grid_info_, strides_, node_entry_);
  if (options_.blend == BlendMode::Multilinear && !grid_) options_.blend = BlendMode::Nearest;

  if (std::isnan(options_.coverage_radius)) {
    if (grid_) {
      double diag2 = 0.0;
      for (std::size_t d = 0; d < dim_; ++d) diag2 += std::pow(grid_info_.spacing[d] * inv_scale_[d], 2);
      coverage_radius_ = 0.5 * std::sqrt(diag2);
    } else {
      double worst2 = 0.0;
      for (std::size_t u = 0; u < usable_.size() && usable_.size() > 1; ++u) {
        double d2 = 0.0;
        tree_->nearest(&usable_points[u * dim_], d2, u);
        worst2 = std::max(worst2, d2);
      }
      coverage_radius_ = 0.5 * std::sqrt(static_cast<double>(dim_) * worst2);
    }
  } else if (options_.coverage_radius >= 0.0) {
    coverage_radius_ = options_.coverage_radius;
  } else {
    throw Error("Table: options.coverage_radius must be >= 0 or NaN (automatic), got " +
                std::to_string(options_.coverage_radius));
  }
}

Selection Table::make_selection() const {
  Selection s;
  if (!usable_.empty()) {
    const RigidizationPlan& p = entries_[usable_.front()].rigidization;
    s.blend_plan.duration = p.duration;
    s.blend_plan.q_start = Eigen::VectorXd::Zero(p.num_joints());
    s.blend_plan.qd_start = Eigen::VectorXd::Zero(p.num_joints());
    s.blend_plan.parameters = Eigen::MatrixXd::Zero(p.num_joints(), p.num_parameters());
  }
  return s;
}

double Table::scaled_distance2(const double* sq, std::size_t e) const noexcept {
  const double* p = &scaled_keys_[e * dim_];
  double d2 = 0.0;
  for (std::size_t d = 0; d < dim_; ++d) {
    const double diff = sq[d] - p[d];
    d2 += diff * diff;
  }
  return d2;
}

std::size_t Table::grid_nearest(const double* key) const noexcept {
  std::size_t node = 0;
  for (std::size_t d = 0; d < dim_; ++d) {
    const double sp = grid_info_.spacing[d];
    if (sp <= 0.0) continue;
    const double s = std::nearbyint((key[d] - grid_info_.lower[d]) / sp);
    const double hi = static_cast<double>(grid_info_.counts[d] - 1);
    node += static_cast<std::size_t>(std::clamp(s, 0.0, hi)) * strides_[d];
  }
  return node_entry_[node];
}

bool Table::in_grid_box(const double* key) const noexcept {
  for (std::size_t d = 0; d < dim_; ++d) {
    const double lo = grid_info_.lower[d];
    const double hi = lo + grid_info_.spacing[d] * static_cast<double>(grid_info_.counts[d] - 1);
    const double tol = 1e-12 * (1.0 + std::abs(lo) + std::abs(hi));
    if (key[d] < lo - tol || key[d] > hi + tol) return false;
  }
  return true;
}

namespace {
bool within(const double* a, const double* b, Eigen::Index n, double tol) noexcept {
  for (Eigen::Index i = 0; i < n; ++i)
    if (!(std::abs(a[i] - b[i]) <= tol)) return false;
  return true;
}

bool compatible(const RigidizationPlan& a, const RigidizationPlan& b, double tol) noexcept {
  if (a.num_joints() != b.num_joints() || a.num_parameters() != b.num_parameters()) return false;
  if (!(std::abs(a.duration - b.duration) <= 1e-12)) return false;
  return within(a.parameters.data(), b.parameters.data(), a.parameters.size(), tol) &&
         within(a.q_start.data(), b.q_start.data(), a.q_start.size(), tol) &&
         within(a.qd_start.data(), b.qd_start.data(), a.qd_start.size(), tol);
}
}  // namespace

bool Table::blend(const double* key, std::size_t nearest, Selection& out) const noexcept {
  std::size_t base[max_blend_dim] = {};
  double frac[max_blend_dim] = {};
  for (std::size_t d = 0; d < dim_; ++d) {
    const std::size_t c = grid_info_.counts[d];
    if (c < 2) continue;
    const double s = (key[d] - grid_info_.lower[d]) / grid_info_.spacing[d];
    const double i0 = std::clamp(std::floor(s), 0.0, static_cast<double>(c - 2));
    base[d] = static_cast<std::size_t>(i0);
    frac[d] = std::clamp(s - i0, 0.0, 1.0);
  }
  const RigidizationPlan& ref = entries_[nearest].rigidization;
  RigidizationPlan& bp = out.blend_plan;
  if (bp.parameters.rows() != ref.parameters.rows() || bp.parameters.cols() != ref.parameters.cols() ||
      bp.q_start.size() != ref.q_start.size() || bp.qd_start.size() != ref.qd_start.size())
    return false;  // the Selection's buffer was sized for other plans: no allocation here, so no blend

  const std::size_t corners = std::size_t{1} << dim_;
  int sources = 0;
  for (int pass = 0; pass < 2; ++pass) {
    if (pass == 1) {
      bp.parameters.setZero();
      bp.q_start.setZero();
      bp.qd_start.setZero();
      bp.duration = ref.duration;
    }
    for (std::size_t c = 0; c < corners; ++c) {
      double w = 1.0;
      std::size_t node = 0;
      for (std::size_t d = 0; d < dim_; ++d) {
        const bool up = (c >> d) & 1u;
        if (grid_info_.counts[d] < 2 && up) w = 0.0;
        w *= up ? frac[d] : 1.0 - frac[d];
        node += (base[d] + (up ? 1 : 0)) * (strides_.empty() ? 0 : strides_[d]);
      }
      if (w == 0.0) continue;
      const Entry& e = entries_[node_entry_[node]];
      if (pass == 0) {
        if (!is_usable(e.status) || !compatible(ref, e.rigidization, options_.blend_max_parameter_difference))
          return false;
        ++sources;
      } else {
        bp.parameters += w * e.rigidization.parameters;
        bp.q_start += w * e.rigidization.q_start;
        bp.qd_start += w * e.rigidization.qd_start;
      }
    }
    if (pass == 0 && sources <= 1) return false;  // on a node: the node's own plan, unblended
  }
  out.blended = true;
  out.blend_sources = sources;
  return true;
}

Result Table::select(const Eigen::VectorXd& key, Selection& out) const noexcept {
  if (static_cast<std::size_t>(key.size()) != dim_) {
    out.entry = nullptr;
    out.index = Selection::npos;
    return Result::ErrorInvalidInput;
  }
  return select(key.data(), out);
}

Result Table::select(const double* key, Selection& out) const noexcept {
  out.entry = nullptr;
  out.index = Selection::npos;
  out.distance = std::numeric_limits<double>::quiet_NaN();
  out.coverage = Coverage::Outside;
  out.blended = false;
  out.blend_sources = 0;
  if (key == nullptr) return Result::ErrorInvalidInput;
  double sq[max_key_dim];
  double norm2 = 0.0;
  for (std::size_t d = 0; d < dim_; ++d) {
    if (!std::isfinite(key[d])) return Result::ErrorInvalidInput;
    sq[d] = key[d] * inv_scale_[d];
    norm2 += key[d] * key[d];
  }
  if (std::sqrt(norm2) > options_.max_key_norm * (1.0 + TableOptions::kMaxKeyNormSlack))
    return Result::ErrorBeyondTumbleLimit;
  if (usable_.empty()) return Result::ErrorNoUsableEntry;

  std::size_t e = Selection::npos;
  double d2 = 0.0;
  if (grid_) {
    e = grid_nearest(key);
    if (is_usable(entries_[e].status))
      d2 = scaled_distance2(sq, e);
    else
      e = Selection::npos;
  }
  if (e == Selection::npos) e = usable_[tree_->nearest(sq, d2)];
  const double dist = std::sqrt(d2);
  if (dist > options_.max_distance) return Result::ErrorOutOfRange;

  out.entry = &entries_[e];
  out.index = e;
  out.distance = dist;
  const bool inside = dist <= coverage_radius_ * (1.0 + 1e-12) && (!grid_ || in_grid_box(key));
  out.coverage = inside ? Coverage::Inside : Coverage::Outside;
  if (inside && options_.blend == BlendMode::Multilinear) blend(key, e, out);
  return inside ? Result::Ok : Result::OutsideCoverage;
}

}  // namespace tumblegrasp::synthesizer
