#include "tumblegrasp/generator/generate.hpp"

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

#include "generate_internal.hpp"
#include "test_hooks.hpp"
#include "tumblegrasp/core/error.hpp"
#include "tumblegrasp/core/number_text.hpp"
#include "tumblegrasp/database/database.hpp"
#include "tumblegrasp/database/write_target.hpp"
#include "tumblegrasp/generator/process_pool.hpp"
#include "tumblegrasp/planner/plan.hpp"

namespace tumblegrasp::generator {

namespace detail {

namespace sy = synthesizer;
using Clock = std::chrono::steady_clock;

int resolve_jobs(int jobs, const char* owner) {
  if (jobs < 0)
    throw Error(std::string(owner) + ".jobs: " + std::to_string(jobs) + ", expected >= 1 (or 0: one per core)",
                ErrorKind::Usage);
  if (jobs > 0) return jobs;
  const unsigned n = std::thread::hardware_concurrency();
  return n > 0 ? static_cast<int>(n) : 1;
}

std::string num(double v) {
  return number_text(v, kDigitsExact);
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

namespace detail {
namespace {

// The options generate() refuses (Error(Usage) naming the GenerateOptions field; the CLI maps the
// field to its flag).
void check_options(const GenerateOptions& opt) {
  if (opt.db.empty()) throw Error("GenerateOptions.db: no output database given", ErrorKind::Usage);
  if (opt.max_nodes < -1)
    throw Error("GenerateOptions.max_nodes: " + std::to_string(opt.max_nodes) + ", expected >= 0", ErrorKind::Usage);
  if (!(opt.node_time_limit_s >= 0.0))
    throw Error("GenerateOptions.node_time_limit_s: expected >= 0 s (0: the default)", ErrorKind::Usage);
  if (!(opt.sweep_frontier_tolerance >= 0.0) || !std::isfinite(opt.sweep_frontier_tolerance))
    throw Error("GenerateOptions.sweep_frontier_tolerance: " + num(opt.sweep_frontier_tolerance) +
                    ", expected a finite number >= 0",
                ErrorKind::Usage);
}

// Opens (or creates) the database and returns the nodes of `order` this run plans: in the shard,
// not already done (nor failed, without retry_failed), at most max_nodes; fills in_shard, skipped
// and not_started. Another scenario's or grid's file, or an unwritable path, fails here before
// anything is planned; the writer is closed again before the pool forks.
std::vector<std::int64_t> nodes_to_plan(const GenerateOptions& opt, const database::Metadata& meta,
                                        const std::vector<std::int64_t>& order, GenerateReport& rep) {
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
  return todo;
}

// The run's first log line: the grid, the shard, what is skipped and what is planned how.
std::string plan_line(const GenerateOptions& opt, const GenerateReport& rep, std::size_t todo, int starts, int jobs) {
  std::ostringstream os;
  os << "grid: " << rep.grid_size << " nodes, " << rep.in_range << " within the tumble-rate limit, " << rep.out_of_range
     << " out of range";
  if (opt.shard.count > 1)
    os << "; shard " << opt.shard.index << "/" << opt.shard.count << ": " << rep.in_shard << " nodes";
  os << "; " << rep.skipped << " already in " << opt.db << ", " << todo << " to plan with " << starts
     << " starts each, " << jobs << " worker" << (jobs == 1 ? "" : "s");
  return os.str();
}

// The log line of a node whose worker returned its summary `n`.
std::string node_line(const database::GridSpec& grid, std::int64_t id, const NodeRecord& n) {
  std::ostringstream os;
  os << "node " << id << " [" << (grid.key(id).transpose() * (180.0 / M_PI)) << "] deg/s: " << sy::to_string(n.status);
  if (sy::is_usable(n.status))
    os << ", cost " << n.cost << ", " << n.usable_starts << "/" << n.starts << " starts usable, " << n.distinct_minima
       << " minima, best: " << sy::to_string(n.best_kind);
  else
    os << ": " << n.failure_record << "; " << n.failure.substr(0, 300);
  os << ", " << n.iterations << " iterations, " << std::lround(n.wall_time_s * 10) / 10.0 << " s";
  return os.str();
}

// One generate() run: its inputs, report and live status, and the pass's pool callbacks.
class Run {
 public:
  Run(const planner::Scenario& sc, const GenerateOptions& opt)
      : sc_(sc), opt_(opt), models_(planner::load_models(sc)), meta_(grid_metadata(sc)), grid_(meta_.grid) {}

  // Pass 1: the global search of every node this run plans (nodes_to_plan); fills rep.nodes,
  // abandoned, stopped and not_started. Throws the first failed write (WriteFailures::raise).
  void pass(std::vector<std::int64_t> todo, int jobs, double node_limit) {
    st_.phase = "pass";
    st_.total = static_cast<std::int64_t>(todo.size());
    PoolCallbacks cb;
    cb.work = [this](const PoolTask& task) { return plan_node(task.id); };
    cb.done = [this](const TaskResult& r) { return node_done(r); };
    cb.tick = [this](int running, std::size_t) { show(running); };
    pool_.jobs = jobs;
    pool_.time_limit_s = node_limit;
    pool_.stop = opt_.stop;
    pool_.halt = failures_.halt();
    std::deque<PoolTask> tasks;
    for (std::int64_t i : todo) tasks.push_back({i, 1});
    const PoolSummary ps = run_pool(std::move(tasks), pool_, cb);
    show(0);
    if (failures_.failed()) failures_.raise(opt_.db);
    rep_.stopped = ps.stopped;
    rep_.not_started += static_cast<std::int64_t>(ps.not_started.size());
  }

  // Whether every in-range node of the shard has an entry now.
  bool shard_complete() const {
    const database::Progress p = database::Reader(opt_.db, fast_read()).progress();
    std::int64_t missing = 0;
    for (std::int64_t i : p.missing)
      if (opt_.shard.contains(i)) ++missing;
    return missing == 0;
  }

  // The neighbour-consistency sweep after a complete pass, or the note why none runs.
  void sweep(const std::vector<std::int64_t>& order) {
    const int max_sweeps = sc_.planner.global_search.max_sweeps;
    const bool can_sweep = opt_.sweep && max_sweeps > 0 && opt_.shard.count == 1 && rep_.complete && !rep_.stopped;
    if (!can_sweep) {
      rep_.sweep_note = !opt_.sweep || max_sweeps == 0 ? "sweep disabled"
                        : opt_.shard.count > 1         ? "shards do not sweep: run generate on the merged database"
                        : rep_.stopped                 ? "stopped before the sweep"
                                       : "nodes are missing: rerun to complete the grid, then the sweep runs";
      return;
    }
    SweepContext ctx{sc_,
                     models_,
                     meta_,
                     order,
                     opt_,
                     pool_,
                     failures_,
                     [this](const std::string& line) { log(line); },
                     [this](RunStatus& s, int running) {
                       s.out_of_range = rep_.out_of_range;
                       st_ = s;
                       show(running);
                     },
                     !rep_.nodes.empty()};
    t_phase_ = Clock::now();
    run_sweeps(ctx, rep_);
    if (failures_.failed()) failures_.raise(opt_.db);
  }

  void log(const std::string& line) const {
    if (opt_.log) opt_.log(line);
  }
  // The status display starts counting skipped and out-of-range nodes from the report.
  void start_status() {
    st_.skipped = rep_.skipped;
    st_.out_of_range = rep_.out_of_range;
    t_phase_ = Clock::now();
  }

  const database::Metadata& meta() const { return meta_; }
  GenerateReport& report() { return rep_; }

 private:
  // In a worker: plans node `id` (an Error is recorded as an Exception failure) and writes it.
  std::string plan_node(std::int64_t id) const {
    test_hooks::apply_worker_faults(id);
    const planner::Scenario node = node_scenario(sc_, id);
    const Eigen::Vector3d key = key3(grid_, id);
    sy::Entry e;
    try {
      const std::vector<planner::SearchStart> starts = planner::search_starts(node, models_, key);
      e = planner::plan_global(node, models_, key, id, starts).entry;
    } catch (const Error& err) {  // an unusable input for this node: recorded, not fatal
      e = failed_entry(sc_, models_, grid_, id, std::string("planning threw: ") + err.what(), "",
                       sy::FailureKind::Exception);
    }
    e.host = opt_.host;
    return write_entry_or_report(opt_.db, meta_, e, encode_summary(e));
  }

  // In the parent: a worker ended. Returns whether to retry the node in a fresh process.
  bool node_done(const TaskResult& r) {
    if (r.end == TaskEnd::Ok && is_write_failure(r.output)) {  // not retried: a fresh process cannot help
      failures_.record(r.id, write_failure_message(r.output));
      return false;
    }
    if (r.end == TaskEnd::Ok) {
      NodeRecord n = decode_summary(r.id, r.output);
      n.wall_time_s = r.wall_time_s + first_attempt_time_[r.id];
      n.attempts = r.attempt;
      ++st_.finished;
      ++(sy::is_usable(n.status) ? st_.usable : st_.failed);
      log(node_line(grid_, r.id, n));
      rep_.nodes.push_back(std::move(n));
      return false;
    }
    if (r.end == TaskEnd::Abandoned) {
      ++rep_.abandoned;
      log("node " + std::to_string(r.id) + ": abandoned (the run was stopped); a rerun plans it");
      return false;
    }
    const std::string what =
        r.end == TaskEnd::TimedOut ? r.reason : "worker " + r.reason + (r.output.empty() ? "" : ": " + r.output);
    if (r.attempt == 1) {
      first_attempt_time_[r.id] = r.wall_time_s;
      log("node " + std::to_string(r.id) + ": " + what + "; retrying in a fresh process");
      return true;
    }
    record_failed_twice(r, what + " (twice: first attempt and retry)");
    return false;
  }

  // A node whose worker failed on its retry too: stored SolverFailed with `why` (by the parent).
  void record_failed_twice(const TaskResult& r, const std::string& why) {
    const sy::Entry failed = failed_entry(sc_, models_, grid_, r.id, why, opt_.host);
    failures_.attempt(r.id, [&] { database::Writer(opt_.db, meta_).write(failed); });
    if (failures_.failed()) return;
    NodeRecord n;
    n.grid_index = r.id;
    n.status = sy::EntryStatus::SolverFailed;
    n.failure = why;
    n.failure_record = sy::describe(failed.failure_record);
    n.attempts = r.attempt;
    n.wall_time_s = r.wall_time_s + first_attempt_time_[r.id];
    ++st_.finished;
    ++st_.failed;
    log("node " + std::to_string(r.id) + ": SolverFailed: " + why);
    rep_.nodes.push_back(std::move(n));
  }

  // The live status of the phase, with `running` workers.
  void show(int running) {
    if (!opt_.status) return;
    st_.running = running;
    st_.elapsed_s = std::chrono::duration<double>(Clock::now() - t_phase_).count();
    st_.nodes_per_hour =
        st_.finished > 0 && st_.elapsed_s > 0.0 ? 3600.0 * static_cast<double>(st_.finished) / st_.elapsed_s : 0.0;
    st_.eta_s =
        st_.nodes_per_hour > 0.0 ? 3600.0 * static_cast<double>(st_.total - st_.finished) / st_.nodes_per_hour : -1.0;
    opt_.status(st_);
  }

  const planner::Scenario& sc_;
  const GenerateOptions& opt_;
  const planner::ScenarioModels models_;
  const database::Metadata meta_;
  const database::GridSpec& grid_;
  GenerateReport rep_;
  RunStatus st_;
  Clock::time_point t_phase_ = Clock::now();
  std::map<std::int64_t, double> first_attempt_time_;
  WriteFailures failures_;
  PoolOptions pool_;
};

}  // namespace

}  // namespace detail

using namespace detail;

GenerateReport generate(const planner::Scenario& sc, const GenerateOptions& opt) {
  const auto t0 = Clock::now();
  const int jobs = resolve_jobs(opt.jobs, "GenerateOptions");
  check_options(opt);
  Run run(sc, opt);
  const database::GridSpec& grid = run.meta().grid;
  // A read-only target is refused before anything is planned; one writer per database (released
  // by the kernel when this process ends, however it ends).
  database::check_writable(opt.db);
  const database::WriterLock lock(opt.db, "generate");
  const planner::GlobalSearchSettings& gs = sc.planner.global_search;
  const double node_limit =
      opt.node_time_limit_s > 0.0 ? opt.node_time_limit_s : (2.0 * gs.starts + 1.0) * sc.planner.max_wall_time;

  GenerateReport& rep = run.report();
  rep.grid_size = grid.size();
  const std::vector<std::int64_t> order = solve_order(grid);
  rep.in_range = static_cast<std::int64_t>(order.size());
  rep.out_of_range = rep.grid_size - rep.in_range;
  std::vector<std::int64_t> todo = nodes_to_plan(opt, run.meta(), order, rep);
  run.log(plan_line(opt, rep, todo.size(), gs.starts, jobs));
  run.start_status();
  run.pass(std::move(todo), jobs, node_limit);
  rep.complete = run.shard_complete();
  run.sweep(order);
  rep.progress = database::Reader(opt.db).progress();
  rep.wall_time_s = std::chrono::duration<double>(Clock::now() - t0).count();
  return rep;
}

}  // namespace tumblegrasp::generator
