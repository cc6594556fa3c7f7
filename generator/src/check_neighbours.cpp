// check_neighbours (`tumblegrasp db neighbours`): every stored node planned from each usable
// neighbour's solution, as sweep 1 does, in the process pool; the database is only read.
#include <map>
#include <optional>
#include <sstream>

#include "generate_internal.hpp"
#include "tumblegrasp/core/error.hpp"
#include "tumblegrasp/generator/generate.hpp"

namespace tumblegrasp::generator {

using namespace detail;
namespace sy = synthesizer;

std::vector<NeighbourCheck> check_neighbours(const std::string& db, const NeighbourOptions& opt) {
  const int jobs = resolve_jobs(opt.jobs, "NeighbourOptions");
  std::map<std::int64_t, NeighbourCheck> checks;
  std::map<std::int64_t, std::vector<std::int64_t>> sources;
  std::optional<planner::Scenario> scp;
  database::GridSpec grid;
  {
    const database::Reader r(db);
    const database::Metadata& m = r.metadata();
    scp = planner::scenario_from_bundle(m.scenario.text, db + " (stored scenario)", m.scenario.files);
    if (planner::scenario_signature(*scp) != m.scenario.signature)
      throw Error(db + ": the stored scenario does not match its signature (corrupt database)", ErrorKind::Data);
    grid = m.grid;
    std::map<std::int64_t, Stored> stored;
    for (const sy::Entry& e : r.read_entries()) stored[e.grid_index] = {e.status, e.cost};
    for (const auto& [i, s] : stored) {
      NeighbourCheck c;
      c.grid_index = i;
      c.stored_status = s.status;
      c.stored_cost = s.cost;
      for (std::int64_t j : grid.neighbours(i))
        if (stored.count(j) && sy::is_usable(stored.at(j).status)) sources[i].push_back(j);
      c.neighbours = static_cast<std::int32_t>(sources[i].size());
      checks[i] = c;
    }
  }
  const planner::Scenario& sc = *scp;
  const planner::ScenarioModels models = planner::load_models(sc);
  // As a node's limit, with one start per neighbour: at most 2 per grid dimension.
  const double neighbour_starts = 2.0 * static_cast<double>(grid.dimensions());
  const double limit =
      opt.node_time_limit_s > 0.0 ? opt.node_time_limit_s : (2.0 * neighbour_starts + 1.0) * sc.planner.max_wall_time;
  std::deque<PoolTask> tasks;
  for (const auto& [i, from] : sources)
    if (!from.empty()) tasks.push_back({i, 1});
  PoolCallbacks cb;
  cb.work = [&](const PoolTask& t) {
    const database::Reader snapshot(db, fast_read());
    const planner::PlanResult r = plan_from_neighbours(sc, models, grid, snapshot, t.id, sources.at(t.id));
    const std::int64_t from = r.entry.multistart.best_start >= 0
                                  ? sources.at(t.id)[static_cast<std::size_t>(r.entry.multistart.best_start)]
                                  : -1;
    return "from=" + std::to_string(from) + " " + encode_summary(r.entry);
  };
  cb.done = [&](const TaskResult& r) {
    NeighbourCheck& c = checks.at(r.id);
    if (r.end != TaskEnd::Ok) {
      c.error = r.reason + (r.output.empty() ? "" : ": " + r.output);
    } else {
      const auto sp = r.output.find(' ');
      c.best_from = std::strtoll(r.output.c_str() + 5, nullptr, 10);
      const NodeRecord n = decode_summary(r.id, r.output.substr(sp + 1));
      c.reachable = sy::is_usable(n.status);
      c.best_cost = n.cost;
      c.relative_improvement = relative_gain(c.stored_status, c.stored_cost, n.status, n.cost);
    }
    if (opt.log) {
      std::ostringstream os;
      os << "node " << r.id << ": stored " << c.stored_cost << ", best from a neighbour "
         << (c.reachable ? num(c.best_cost) : std::string("none usable"))
         << (c.error.empty() ? "" : " (" + c.error + ")");
      opt.log(os.str());
    }
    return false;
  };
  PoolOptions po;
  po.jobs = jobs;
  po.time_limit_s = limit;
  po.stop = opt.stop;
  run_pool(std::move(tasks), po, cb);
  std::vector<NeighbourCheck> out;
  for (auto& [i, c] : checks) out.push_back(std::move(c));
  return out;
}

}  // namespace tumblegrasp::generator
