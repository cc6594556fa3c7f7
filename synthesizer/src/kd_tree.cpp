#include "kd_tree.hpp"

#include <algorithm>
#include <limits>
#include <numeric>
#include <stdexcept>

namespace tumblegrasp::synthesizer::detail {

void KdTree::build(const double* points, std::size_t n, std::size_t dim) {
  if (n >= std::numeric_limits<std::uint32_t>::max()) throw std::length_error("KdTree: too many points");
  if (dim > max_dim) throw std::length_error("KdTree: dimension above max_dim");
  dim_ = dim;
  index_.resize(n);
  std::iota(index_.begin(), index_.end(), 0u);
  points_.assign(points, points + n * dim);  // original order while building
  nodes_.clear();
  nodes_.reserve(2 * (n / leaf_size + 1));
  if (n > 0) build_node(0, static_cast<std::uint32_t>(n));
  // Reorder the coordinates into tree order for locality during search.
  std::vector<double> ordered(n * dim);
  for (std::size_t i = 0; i < n; ++i)
    std::copy_n(points + static_cast<std::size_t>(index_[i]) * dim, dim,
                ordered.begin() + static_cast<std::ptrdiff_t>(i * dim));
  points_ = std::move(ordered);
}

std::uint32_t KdTree::build_node(std::uint32_t begin, std::uint32_t end) {
  const auto id = static_cast<std::uint32_t>(nodes_.size());
  nodes_.push_back(Node{});
  if (end - begin <= leaf_size || dim_ == 0) {
    nodes_[id].begin = begin;
    nodes_[id].end = end;
    return id;
  }
  // Split the dimension of largest spread at the median.
  std::size_t best_dim = 0;
  double best_spread = -1.0;
  for (std::size_t d = 0; d < dim_; ++d) {
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (std::uint32_t i = begin; i < end; ++i) {
      const double v = points_[index_[i] * dim_ + d];
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
    if (hi - lo > best_spread) {
      best_spread = hi - lo;
      best_dim = d;
    }
  }
  const std::uint32_t mid = begin + (end - begin) / 2;
  auto coord = [&](std::uint32_t i) { return points_[i * dim_ + best_dim]; };
  std::nth_element(
      index_.begin() + begin, index_.begin() + mid, index_.begin() + end,
      [&](std::uint32_t a, std::uint32_t b) { return coord(a) < coord(b) || (coord(a) == coord(b) && a < b); });
  const double split = coord(index_[mid]);
  const std::uint32_t left = build_node(begin, mid);
  const std::uint32_t right = build_node(mid, end);
  Node& node = nodes_[id];
  node.leaf = false;
  node.dim = static_cast<std::uint32_t>(best_dim);
  node.split = split;
  node.left = left;
  node.right = right;
  return id;
}

// Depth-first search with the incremental cell distance of Arya and Mount: off[d] is the offset of
// the query from the current cell along d, rd the squared distance to the cell. Recursion depth is
// the tree depth (< 40 for any 32-bit point count), so the stack use is bounded.
void KdTree::search(std::uint32_t id, double rd, double* off, const double* q, Best& best) const noexcept {
  const Node& node = nodes_[id];
  if (node.leaf) {
    for (std::uint32_t i = node.begin; i < node.end; ++i) {
      const std::size_t original = index_[i];
      if (original == best.exclude) continue;
      const double* p = &points_[static_cast<std::size_t>(i) * dim_];
      double d2 = 0.0;
      for (std::size_t d = 0; d < dim_; ++d) {
        const double diff = q[d] - p[d];
        d2 += diff * diff;
      }
      if (d2 < best.d2 || (d2 == best.d2 && original < best.index)) {
        best.d2 = d2;
        best.index = original;
      }
    }
    return;
  }
  const double diff = q[node.dim] - node.split;
  search(diff < 0.0 ? node.left : node.right, rd, off, q, best);
  const double old = off[node.dim];
  const double far_rd = rd - old * old + diff * diff;
  // The slack keeps the search exact under rounding of the incremental sum: a far point that ties
  // with the best (and may win on index) is never pruned.
  if (far_rd * (1.0 - 1e-12) <= best.d2) {
    off[node.dim] = diff;
    search(diff < 0.0 ? node.right : node.left, far_rd, off, q, best);
    off[node.dim] = old;
  }
}

std::size_t KdTree::nearest(const double* q, double& dist2, std::size_t exclude) const noexcept {
  Best best{std::numeric_limits<double>::infinity(), npos, exclude};
  double off[max_dim] = {};
  if (!nodes_.empty() && dim_ <= max_dim) search(0u, 0.0, off, q, best);
  dist2 = best.d2;
  return best.index;
}

}  // namespace tumblegrasp::synthesizer::detail
