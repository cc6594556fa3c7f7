#include "tumblegrasp/generator/grid.hpp"

#include <algorithm>
#include <cmath>

#include "tumblegrasp/core/error.hpp"

namespace tumblegrasp::generator {

database::GridSpec grid_spec(const planner::Scenario& sc) {
  if (sc.grid.size() != 3)
    throw Error(sc.source +
                    ": has no 'grid' section (grid.omega_x_deg_s, omega_y_deg_s, omega_z_deg_s: lower, upper, "
                    "count); generate needs one",
                ErrorKind::Config);
  database::GridSpec g;
  for (const planner::GridAxis& a : sc.grid) {
    g.lower.push_back(a.lower);
    g.upper.push_back(a.upper);
    g.counts.push_back(a.count);
  }
  g.max_key_norm = sc.max_tumble_rate > 0.0 ? sc.max_tumble_rate : std::numeric_limits<double>::infinity();
  const auto problems = g.problems();
  if (!problems.empty()) throw Error(sc.source + ": field 'grid': " + problems.front(), ErrorKind::Config);
  return g;
}

database::Metadata grid_metadata(const planner::Scenario& sc) {
  database::Metadata m;
  m.scenario.text = sc.text;
  m.scenario.source = sc.source;
  m.scenario.files = sc.files;
  m.scenario.signature = planner::scenario_signature(sc);
  m.grid = grid_spec(sc);
  m.global_seed = sc.planner.seed;
  return m;
}

std::vector<std::int64_t> solve_order(const database::GridSpec& grid) {
  std::vector<std::pair<double, std::int64_t>> nodes;
  for (std::int64_t i = 0; i < grid.size(); ++i)
    if (grid.in_range(i)) nodes.emplace_back(grid.key(i).norm(), i);
  std::sort(nodes.begin(), nodes.end());
  std::vector<std::int64_t> out;
  for (const auto& [norm, i] : nodes) out.push_back(i);
  return out;
}

Shard parse_shard(const std::string& text, const std::string& option) {
  auto bad = [&](const std::string& why) {
    return Error(option + ": '" + text + "' " + why + " (expected i/n with integers 0 <= i < n, e.g. 0/4)",
                 ErrorKind::Usage);
  };
  const auto slash = text.find('/');
  if (slash == std::string::npos) throw bad("has no '/'");
  auto number = [&](const std::string& s) {
    if (s.empty() || s.size() > 9 || s.find_first_not_of("0123456789") != std::string::npos)
      throw bad("is not two non-negative integers");
    return std::stoi(s);
  };
  Shard sh{number(text.substr(0, slash)), number(text.substr(slash + 1))};
  if (sh.count < 1) throw bad("has n < 1");
  if (sh.index >= sh.count) throw bad("has i >= n");
  return sh;
}

}  // namespace tumblegrasp::generator
