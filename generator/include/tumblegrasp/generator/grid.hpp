#pragma once
/// \file
/// The planning grid of a scenario as the database stores it, the order nodes are planned in, and
/// shards (strided subsets for cluster array jobs).

#include <cstdint>
#include <string>
#include <vector>

#include "tumblegrasp/database/metadata.hpp"
#include "tumblegrasp/planner/scenario.hpp"

namespace tumblegrasp::generator {

/// The scenario's `grid` section as a database grid (rad/s, omega_x/y/z in T) with the tumble-rate
/// limit as max_key_norm. Throws Error(Config) naming the scenario if it has no grid.
database::GridSpec grid_spec(const planner::Scenario& scenario);

/// The metadata a generated database carries: the scenario bundle, its signature, the grid and the
/// global seed.
database::Metadata grid_metadata(const planner::Scenario& scenario);

/// The in-range nodes in the order they are planned: outward from the rest state (ascending key
/// norm, ties by grid index), so that an interrupted or --max-nodes run has covered the slowest
/// tumble states first and the neighbour sweep starts from a compact solved region.
std::vector<std::int64_t> solve_order(const database::GridSpec& grid);

/// A strided subset of the nodes: shard i of n holds the nodes whose grid index is i mod n.
struct Shard {
  int index = 0;  ///< 0 <= index < count
  int count = 1;
  bool contains(std::int64_t grid_index) const noexcept { return grid_index % count == index; }
};

/// Parses "i/n" (0 <= i < n, n >= 1). Throws Error(Usage) naming `option` and what was expected.
Shard parse_shard(const std::string& text, const std::string& option = "shard");

}  // namespace tumblegrasp::generator
