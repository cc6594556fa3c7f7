#pragma once
// Exact nearest-neighbour kd-tree over points of a run-time dimension.
//
// Why not nanoflann: its search keeps a per-query std::vector of per-dimension distances when the
// dimension is a run-time value (the key dimension of a Table is), which is a heap allocation in the
// hot path; and it is not needed for anything else. This tree is ~100 lines, allocates only in
// build(), and breaks distance ties by the smallest point index, so it returns exactly what a
// brute-force scan returns (the tests compare them).

#include <cstddef>
#include <cstdint>
#include <vector>

namespace tumblegrasp::synthesizer::detail {

class KdTree {
 public:
  static constexpr std::size_t npos = static_cast<std::size_t>(-1);

  /// points: n x dim, row-major (point i at points[i*dim]). Copies what it needs.
  void build(const double* points, std::size_t n, std::size_t dim);

  std::size_t size() const noexcept { return index_.size(); }

  /// Index of the nearest point (squared Euclidean distance in dist2), ties to the smallest index;
  /// `exclude` is skipped (npos: none). Returns npos when the tree has no eligible point.
  std::size_t nearest(const double* query, double& dist2, std::size_t exclude = npos) const noexcept;

 private:
  struct Node {
    double split = 0.0;  // left: coordinate <= split, right: coordinate >= split
    std::uint32_t dim = 0;
    std::uint32_t left = 0, right = 0;  // child node indices (inner nodes)
    std::uint32_t begin = 0, end = 0;   // point range in tree order (leaves)
    bool leaf = true;
  };
  struct Best {
    double d2;
    std::size_t index;
    std::size_t exclude;
  };
  std::uint32_t build_node(std::uint32_t begin, std::uint32_t end);
  void search(std::uint32_t node, double rd, double* off, const double* q, Best& best) const noexcept;

  static constexpr std::uint32_t leaf_size = 8;

 public:
  static constexpr std::size_t max_dim = 16;  // build() rejects more (the Table key has at most 16)

 private:
  std::size_t dim_ = 0;
  std::vector<double> points_;        // tree order, row-major
  std::vector<std::uint32_t> index_;  // tree order -> original index
  std::vector<Node> nodes_;
};

}  // namespace tumblegrasp::synthesizer::detail
