#include "tumblegrasp/generator/generate.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <thread>

#include "tumblegrasp/core/error.hpp"
#include "tumblegrasp/database/database.hpp"
#include "tumblegrasp/generator/process_pool.hpp"
#include "tumblegrasp/planner/plan.hpp"
#include "tumblegrasp/database/write_target.hpp"
#include "generate_internal.hpp"

namespace tumblegrasp::generator {

namespace detail {

namespace sy = synthesizer;
using Clock = std::chrono::steady_clock;

int resolve_jobs(int jobs) {
  if (jobs < 0) throw Error("--jobs: " + std::to_string(jobs) + ", expected >= 1 (or 0: one per core)", ErrorKind::Usage);
  if (jobs > 0) return jobs;
  const unsigned n = std::thread::hardware_concurrency();
  return n > 0 ? static_cast<int>(n) : 1;
}

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

// The described failure record for the summary: at most 300 characters, and without the text that
// starts the free-text field (a worker's reason is free text too).
std::string summary_record(const sy::FailureRecord& r) {
  std::string s = sy::describe(r).substr(0, 300);
  for (std::string::size_type p; (p = s.find(" failure=")) != std::string::npos;) s[p + 8] = ':';
  return s;
}

// The summary a worker sends back: "key=value" tokens, then " record=" and the described failure
// record, then " failure=" and the rest of the text.
std::string encode_summary(const sy::Entry& e) {
  std::ostringstream os;
  os << "status=" << static_cast<int>(e.status) << " cost=" << num(e.cost) << " iterations=" << e.solver_iterations
     << " kind=" << static_cast<int>(e.multistart.best_kind) << " starts=" << e.multistart.starts
     << " usable=" << e.multistart.feasible_starts << " minima=" << e.multistart.distinct_minima
     << " record=" << summary_record(e.failure_record) << " failure=" << e.failure;
  return os.str();
}

NodeRecord decode_summary(std::int64_t index, const std::string& s) {
  NodeRecord r;
  r.grid_index = index;
  const auto rec = s.find(" record=");
  const auto f = s.find(" failure=", rec == std::string::npos ? 0 : rec);
  if (rec != std::string::npos && f != std::string::npos) r.failure_record = s.substr(rec + 8, f - rec - 8);
  std::istringstream is(s.substr(0, std::min(rec, f)));
  std::string tok;
  std::map<std::string, std::string> kv;
  while (is >> tok) {
    const auto eq = tok.find('=');
    if (eq != std::string::npos) kv[tok.substr(0, eq)] = tok.substr(eq + 1);
  }
  auto get = [&](const char* k) { return kv.count(k) ? kv[k] : std::string("0"); };
  r.status = static_cast<sy::EntryStatus>(std::atoi(get("status").c_str()));
  r.cost = std::strtod(get("cost").c_str(), nullptr);
  r.iterations = std::atoi(get("iterations").c_str());
  r.best_kind = static_cast<sy::StartKind>(std::atoi(get("kind").c_str()));
  r.starts = std::atoi(get("starts").c_str());
  r.usable_starts = std::atoi(get("usable").c_str());
  r.distinct_minima = std::atoi(get("minima").c_str());
  if (f != std::string::npos) r.failure = s.substr(f + 9);
  return r;
}

// Test hooks (tests/cli/generate_test.sh): make the worker of one node abort or hang, to prove that
// it costs only that node. Read in the worker only; unset in every product run.
void test_hooks(std::int64_t index) {
  auto node_is = [index](const char* var) {
    const char* v = std::getenv(var);
    return v != nullptr && *v != '\0' && std::strtoll(v, nullptr, 10) == index;
  };
  if (node_is("TUMBLEGRASP_TEST_ABORT_NODE")) {
    const char* once = std::getenv("TUMBLEGRASP_TEST_ABORT_ONCE");
    if (once == nullptr || *once == '\0') std::abort();
    if (!std::filesystem::exists(once)) {
      std::FILE* f = std::fopen(once, "w");
      if (f) std::fclose(f);
      std::abort();
    }
  }
  if (node_is("TUMBLEGRASP_TEST_HANG_NODE"))
    while (true) ::pause();
}

planner::Scenario node_scenario(const planner::Scenario& sc, std::int64_t index) {
  planner::Scenario node = sc;
  node.planner.seed = planner::node_seed(sc.planner.seed, index);
  return node;
}

Eigen::Vector3d key3(const database::GridSpec& g, std::int64_t index) {
  const Eigen::VectorXd k = g.key(index);
  return Eigen::Vector3d(k[0], k[1], k[2]);
}

// The entry the parent records for a node whose worker failed twice.
sy::Entry failed_entry(const planner::Scenario& sc, const planner::ScenarioModels& models, const database::GridSpec& g,
                       std::int64_t index, const std::string& why, const std::string& host,
                       sy::FailureKind kind = sy::FailureKind::Process) {
  sy::Entry e;
  e.grid_index = index;
  e.key = g.key(index);
  e.status = sy::EntryStatus::SolverFailed;
  e.seed = planner::node_seed(sc.planner.seed, index);
  e.phases = {sc.t_approach, sc.t_approach + sc.t_tracking, sc.t_rigidization};
  e.target.mass = models.target.mass;
  e.target.principal_inertia = models.target.principal_inertia;
  e.failure = why;
  e.failure_record.phase = sy::FailurePhase::Worker;
  e.failure_record.kind = kind;
  e.failure_record.constraint = why;
  e.host = host;
  return e;
}

double relative_gain(sy::EntryStatus old_status, double old_cost, sy::EntryStatus new_status, double new_cost) {
  if (!sy::is_usable(new_status)) return 0.0;
  if (!sy::is_usable(old_status)) return INFINITY;
  return (old_cost - new_cost) / std::max(std::abs(old_cost), 1e-300);
}

database::ReadOptions fast_read() {
  database::ReadOptions r;
  r.quick_check = false;  // the parent reads often; validate() and the final Reader check fully
  return r;
}

std::map<std::int64_t, Stored> stored_entries(const std::string& db) {
  std::map<std::int64_t, Stored> out;
  for (const sy::Entry& e : database::Reader(db, fast_read()).read_entries()) out[e.grid_index] = {e.status, e.cost};
  return out;
}

// Plans node `index` from its neighbours' entries in `snapshot`; returns the best result (without
// comparing it with the stored entry). Runs in a worker.
planner::PlanResult plan_from_neighbours(const planner::Scenario& sc, const planner::ScenarioModels& models,
                                         const database::GridSpec& g, const database::Reader& snapshot,
                                         std::int64_t index, const std::vector<std::int64_t>& sources) {
  const planner::Scenario node = node_scenario(sc, index);
  std::vector<planner::SearchStart> starts;
  for (std::int64_t j : sources) {
    const std::optional<sy::Entry> e = snapshot.read_entry(j);
    if (!e || !sy::is_usable(e->status)) continue;
    starts.push_back({sy::StartKind::Neighbour, planner::warm_start_from_entry(node, models, *e), j});
  }
  if (starts.empty()) throw Error("node " + std::to_string(index) + ": no usable neighbour in the snapshot");
  return planner::plan_global(node, models, key3(g, index), index, starts);
}

void remove_quietly(const std::string& path) {
  std::error_code ec;
  for (const char* suffix : {"", "-wal", "-shm", "-journal"}) std::filesystem::remove(path + suffix, ec);
}

}  // namespace detail

using namespace detail;

GenerateReport generate(const planner::Scenario& sc, const GenerateOptions& opt) {
  const auto t0 = Clock::now();
  const int jobs = resolve_jobs(opt.jobs);
  if (opt.db.empty()) throw Error("--db: no output database given", ErrorKind::Usage);
  if (opt.max_nodes < -1) throw Error("--max-nodes: " + std::to_string(opt.max_nodes) + ", expected >= 0", ErrorKind::Usage);
  if (!(opt.node_time_limit_s >= 0.0))
    throw Error("--node-time-limit: expected >= 0 s (0: the default)", ErrorKind::Usage);
  if (!(opt.sweep_frontier_tolerance >= 0.0) || !std::isfinite(opt.sweep_frontier_tolerance))
    throw Error("--sweep-frontier-tolerance: " + num(opt.sweep_frontier_tolerance) + ", expected a finite number >= 0",
                ErrorKind::Usage);
  const planner::ScenarioModels models = planner::load_models(sc);
  const database::Metadata meta = grid_metadata(sc);
  const database::GridSpec& grid = meta.grid;
  // A read-only target is refused before anything is planned; one writer per database (released
  // by the kernel when this process ends, however it ends).
  database::check_writable(opt.db);
  const database::WriterLock lock(opt.db, "generate");
  const planner::GlobalSearchSettings& gs = sc.planner.global_search;
  const double node_limit = opt.node_time_limit_s > 0.0
                                ? opt.node_time_limit_s
                                : (2.0 * gs.starts + 1.0) * sc.planner.max_wall_time;
  auto log = [&](const std::string& line) {
    if (opt.log) opt.log(line);
  };

  GenerateReport rep;
  rep.grid_size = grid.size();
  const std::vector<std::int64_t> order = solve_order(grid);
  rep.in_range = static_cast<std::int64_t>(order.size());
  rep.out_of_range = rep.grid_size - rep.in_range;

  // Open (or create) the database first: another scenario's or grid's file, or an unwritable path,
  // fails here before anything is planned. Closed again before the pool forks.
  std::vector<std::int64_t> todo;
  {
    database::Writer writer(opt.db, meta);
    const database::Progress p = writer.progress();
    const std::set<std::int64_t> done(p.done.begin(), p.done.end()), failed(p.failed.begin(), p.failed.end());
    for (std::int64_t i : order) {
      if (!opt.shard.contains(i)) continue;
      ++rep.in_shard;
      if (done.count(i) || (failed.count(i) && !opt.retry_failed)) {
        ++rep.skipped;
        continue;
      }
      todo.push_back(i);
    }
  }
  if (opt.max_nodes >= 0 && static_cast<std::int64_t>(todo.size()) > opt.max_nodes) {
    rep.not_started = static_cast<std::int64_t>(todo.size()) - opt.max_nodes;
    todo.resize(static_cast<std::size_t>(opt.max_nodes));
  }
  {
    std::ostringstream os;
    os << "grid: " << rep.grid_size << " nodes, " << rep.in_range << " within the tumble-rate limit, "
       << rep.out_of_range << " out of range";
    if (opt.shard.count > 1) os << "; shard " << opt.shard.index << "/" << opt.shard.count << ": " << rep.in_shard << " nodes";
    os << "; " << rep.skipped << " already in " << opt.db << ", " << todo.size() << " to plan with " << gs.starts
       << " starts each, " << jobs << " worker" << (jobs == 1 ? "" : "s");
    log(os.str());
  }

  // The status display of one phase.
  RunStatus st;
  st.skipped = rep.skipped;
  st.out_of_range = rep.out_of_range;
  auto t_phase = Clock::now();
  auto show = [&](int running) {
    if (!opt.status) return;
    st.running = running;
    st.elapsed_s = std::chrono::duration<double>(Clock::now() - t_phase).count();
    st.nodes_per_hour = st.finished > 0 && st.elapsed_s > 0.0 ? 3600.0 * static_cast<double>(st.finished) / st.elapsed_s : 0.0;
    st.eta_s = st.nodes_per_hour > 0.0 ? 3600.0 * static_cast<double>(st.total - st.finished) / st.nodes_per_hour : -1.0;
    opt.status(st);
  };

  // Pass 1: the global search of every node to plan.
  st.phase = "pass";
  st.total = static_cast<std::int64_t>(todo.size());
  std::map<std::int64_t, double> first_attempt_time;
  PoolCallbacks cb;
  cb.work = [&](const PoolTask& task) {
    test_hooks(task.id);
    const planner::Scenario node = node_scenario(sc, task.id);
    const Eigen::Vector3d key = key3(grid, task.id);
    sy::Entry e;
    try {
      const std::vector<planner::SearchStart> starts = planner::search_starts(node, models, key);
      e = planner::plan_global(node, models, key, task.id, starts).entry;
    } catch (const Error& err) {  // an unusable input for this node: recorded, not fatal
      e = failed_entry(sc, models, grid, task.id, std::string("planning threw: ") + err.what(), "",
                       sy::FailureKind::Exception);
    }
    e.host = opt.host;
    return write_entry_or_report(opt.db, meta, e, encode_summary(e));
  };
  WriteFailures failures;
  cb.done = [&](const TaskResult& r) {
    if (r.end == TaskEnd::Ok && is_write_failure(r.output)) {  // not retried: a fresh process cannot help
      failures.record(r.id, write_failure_message(r.output));
      return false;
    }
    if (r.end == TaskEnd::Ok) {
      NodeRecord n = decode_summary(r.id, r.output);
      n.wall_time_s = r.wall_time_s + first_attempt_time[r.id];
      n.attempts = r.attempt;
      ++st.finished;
      ++(sy::is_usable(n.status) ? st.usable : st.failed);
      std::ostringstream os;
      os << "node " << r.id << " [" << (grid.key(r.id).transpose() * (180.0 / M_PI)) << "] deg/s: " << sy::to_string(n.status);
      if (sy::is_usable(n.status))
        os << ", cost " << n.cost << ", " << n.usable_starts << "/" << n.starts << " starts usable, "
           << n.distinct_minima << " minima, best: " << sy::to_string(n.best_kind);
      else
        os << ": " << n.failure_record << "; " << n.failure.substr(0, 300);
      os << ", " << n.iterations << " iterations, " << std::lround(n.wall_time_s * 10) / 10.0 << " s";
      log(os.str());
      rep.nodes.push_back(std::move(n));
      return false;
    }
    if (r.end == TaskEnd::Abandoned) {
      ++rep.abandoned;
      log("node " + std::to_string(r.id) + ": abandoned (the run was stopped); a rerun plans it");
      return false;
    }
    const std::string what = r.end == TaskEnd::TimedOut ? r.reason : "worker " + r.reason +
                                                                     (r.output.empty() ? "" : ": " + r.output);
    if (r.attempt == 1) {
      first_attempt_time[r.id] = r.wall_time_s;
      log("node " + std::to_string(r.id) + ": " + what + "; retrying in a fresh process");
      return true;
    }
    const std::string why = what + " (twice: first attempt and retry)";
    const sy::Entry failed = failed_entry(sc, models, grid, r.id, why, opt.host);
    failures.attempt(r.id, [&] { database::Writer(opt.db, meta).write(failed); });
    if (failures.failed()) return false;
    NodeRecord n;
    n.grid_index = r.id;
    n.status = sy::EntryStatus::SolverFailed;
    n.failure = why;
    n.failure_record = sy::describe(failed.failure_record);
    n.attempts = r.attempt;
    n.wall_time_s = r.wall_time_s + first_attempt_time[r.id];
    ++st.finished;
    ++st.failed;
    log("node " + std::to_string(r.id) + ": SolverFailed: " + why);
    rep.nodes.push_back(std::move(n));
    return false;
  };
  cb.tick = [&](int running, std::size_t) { show(running); };
  PoolOptions po;
  po.jobs = jobs;
  po.time_limit_s = node_limit;
  po.stop = opt.stop;
  po.halt = failures.halt();
  std::deque<PoolTask> tasks;
  for (std::int64_t i : todo) tasks.push_back({i, 1});
  const PoolSummary ps = run_pool(std::move(tasks), po, cb);
  show(0);
  if (failures.failed()) failures.raise(opt.db);
  rep.stopped = ps.stopped;
  rep.not_started += static_cast<std::int64_t>(ps.not_started.size());

  // Is the shard complete?
  {
    const database::Progress p = database::Reader(opt.db, fast_read()).progress();
    std::int64_t missing = 0;
    for (std::int64_t i : p.missing)
      if (opt.shard.contains(i)) ++missing;
    rep.complete = missing == 0;
  }

  // The neighbour-consistency sweep.
  const bool can_sweep = opt.sweep && gs.max_sweeps > 0 && opt.shard.count == 1 && rep.complete && !rep.stopped;
  if (!can_sweep) {
    rep.sweep_note = !opt.sweep || gs.max_sweeps == 0 ? "sweep disabled"
                     : opt.shard.count > 1            ? "shards do not sweep: run generate on the merged database"
                     : rep.stopped                    ? "stopped before the sweep"
                                                      : "nodes are missing: rerun to complete the grid, then the sweep runs";
  } else {
    SweepContext ctx{sc, models, meta, order, opt, po, failures, log,
                     [&](RunStatus& s, int running) {
                       s.out_of_range = rep.out_of_range;
                       st = s;
                       show(running);
                     },
                     !rep.nodes.empty()};
    t_phase = Clock::now();
    run_sweeps(ctx, rep);
    if (failures.failed()) failures.raise(opt.db);
  }
  rep.progress = database::Reader(opt.db).progress();
  rep.wall_time_s = std::chrono::duration<double>(Clock::now() - t0).count();
  return rep;
}

std::vector<NeighbourCheck> check_neighbours(const std::string& db, const NeighbourOptions& opt) {
  const int jobs = resolve_jobs(opt.jobs);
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
  const double limit = opt.node_time_limit_s > 0.0 ? opt.node_time_limit_s
                                                   : (2.0 * neighbour_starts + 1.0) * sc.planner.max_wall_time;
  std::deque<PoolTask> tasks;
  for (const auto& [i, from] : sources)
    if (!from.empty()) tasks.push_back({i, 1});
  PoolCallbacks cb;
  cb.work = [&](const PoolTask& t) {
    const database::Reader snapshot(db, fast_read());
    const planner::PlanResult r = plan_from_neighbours(sc, models, grid, snapshot, t.id, sources.at(t.id));
    const std::int64_t from =
        r.entry.multistart.best_start >= 0 ? sources.at(t.id)[static_cast<std::size_t>(r.entry.multistart.best_start)] : -1;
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
         << (c.reachable ? num(c.best_cost) : std::string("none usable")) << (c.error.empty() ? "" : " (" + c.error + ")");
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
