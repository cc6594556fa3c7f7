// `tumblegrasp db coverage` and `db neighbours`: how completely a database covers its grid, and
// whether any node would improve from a neighbour's solution (the generator's sweep criterion).
#include <cmath>
#include <csignal>
#include <iostream>
#include <map>
#include <set>

#include "commands.hpp"
#include "json_util.hpp"
#include "tumblegrasp/database/database.hpp"
#include "tumblegrasp/generator/generate.hpp"

namespace tumblegrasp::cli {

namespace sy = synthesizer;
namespace db = database;
using nlohmann::json;

int run_coverage(const std::string& file, bool as_json) {
  const db::Reader r(file);
  const db::Progress p = r.progress();
  std::map<std::string, std::vector<std::int64_t>> by_status;
  std::map<std::string, int> kinds;
  // Failed nodes by what failed ("phase/kind" of their failure records; "unrecorded" for rows
  // planned before records existed).
  std::map<std::string, std::vector<std::int64_t>> by_cause;
  std::vector<std::int64_t> not_solved;
  for (const sy::Entry& e : r.read_entries()) {
    if (e.grid_index < 0 || e.grid_index >= p.grid_size) continue;
    by_status[sy::to_string(e.status)].push_back(e.grid_index);
    if (sy::is_usable(e.status))
      ++kinds[sy::to_string(e.multistart.best_kind)];
    else if (e.status != sy::EntryStatus::NotSolved)
      by_cause[e.failure_record.empty()
                   ? std::string("unrecorded")
                   : std::string(sy::to_string(e.failure_record.phase)) + "/" + sy::to_string(e.failure_record.kind)]
          .push_back(e.grid_index);
  }
  const std::int64_t in_range = p.grid_size - static_cast<std::int64_t>(p.out_of_range.size());
  if (as_json) {
    json st = json::object();
    for (const auto& [k, v] : by_status) st[k] = {{"count", v.size()}, {"ranges", db::format_ranges(v)}};
    json causes = json::object();
    for (const auto& [k, v] : by_cause) causes[k] = {{"count", v.size()}, {"ranges", db::format_ranges(v)}};
    json out = {{"file", file},
                {"grid_size", p.grid_size},
                {"in_range", in_range},
                {"usable", p.done.size()},
                {"failed", {{"count", p.failed.size()}, {"ranges", db::format_ranges(p.failed)}}},
                {"missing", {{"count", p.missing.size()}, {"ranges", db::format_ranges(p.missing)}}},
                {"out_of_range", {{"count", p.out_of_range.size()}, {"ranges", db::format_ranges(p.out_of_range)}}},
                {"statuses", st},
                {"failure_causes", causes},
                {"best_start_kinds", kinds},
                {"complete", p.missing.empty()}};
    std::cout << out.dump(2) << "\n";
  } else {
    std::cout << file << ": " << p.grid_size << " grid nodes, " << in_range << " within the tumble-rate limit\n"
              << "  usable        " << p.done.size() << "\n";
    for (const auto& [k, v] : by_status)
      if (k != "Optimal" && k != "Acceptable")
        std::cout << "  " << k << (k.size() < 13 ? std::string(14 - k.size(), ' ') : " ") << v.size() << ": "
                  << db::format_ranges(v) << "\n";
    for (const auto& [k, v] : by_cause)
      std::cout << "    " << k << " " << v.size() << ": " << db::format_ranges(v) << "\n";
    std::cout << "  missing       " << p.missing.size()
              << (p.missing.empty() ? "" : ": " + db::format_ranges(p.missing)) << "\n  out of range  "
              << p.out_of_range.size() << (p.out_of_range.empty() ? "" : ": " + db::format_ranges(p.out_of_range))
              << "\n  winning starts";
    for (const auto& [k, v] : kinds) std::cout << " " << k << " " << v;
    std::cout << "\n";
  }
  return p.missing.empty() ? 0 : 2;
}

int run_neighbours(const std::string& file, int jobs, double tolerance, bool as_json) {
  generator::NeighbourOptions o;
  o.jobs = jobs;
  static volatile std::sig_atomic_t stop = 0;
  o.stop = &stop;
  const std::vector<generator::NeighbourCheck> checks = generator::check_neighbours(file, o);
  int worse = 0, errors = 0;
  json rows = json::array();
  for (const auto& c : checks) {
    const bool bad = c.reachable && c.relative_improvement > tolerance;
    worse += bad;
    errors += !c.error.empty();
    rows.push_back({{"grid_index", c.grid_index},
                    {"stored_status", sy::to_string(c.stored_status)},
                    {"stored_cost", js::number(c.stored_cost)},
                    {"neighbours", c.neighbours},
                    {"reachable", c.reachable},
                    {"best_neighbour_cost", c.reachable ? js::number(c.best_cost) : json(nullptr)},
                    {"best_from", c.best_from},
                    {"relative_improvement", c.reachable ? js::number(c.relative_improvement) : json(nullptr)},
                    {"exceeds_tolerance", bad},
                    {"error", c.error}});
    if (!as_json) {
      std::cout << "node " << c.grid_index << " (" << sy::to_string(c.stored_status) << ", cost " << c.stored_cost
                << "): ";
      if (c.neighbours == 0)
        std::cout << "no usable neighbour";
      else if (!c.reachable)
        std::cout << "no neighbour's solution gives a usable entry" << (c.error.empty() ? "" : " (" + c.error + ")");
      else
        std::cout << "best from neighbour " << c.best_from << " " << c.best_cost << ", relative improvement "
                  << c.relative_improvement << (bad ? "  EXCEEDS " : "");
      std::cout << "\n";
    }
  }
  if (as_json) {
    std::cout
        << json({{"file", file}, {"tolerance", tolerance}, {"nodes", rows}, {"exceeding", worse}, {"errors", errors}})
               .dump(2)
        << "\n";
  } else {
    std::cout << checks.size() << " nodes checked, " << worse << " improve by more than " << tolerance
              << " relative from a neighbour's solution, " << errors << " worker errors\n";
  }
  return worse > 0 || errors > 0 ? 1 : 0;
}

}  // namespace tumblegrasp::cli
