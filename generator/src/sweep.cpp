// The neighbour-consistency sweep of generate() (docs/generator.md): Jacobi sweeps over a snapshot
// of the database, a frontier of the nodes that moved, and a state in run_state that lets a killed
// run resume the sweep it was in.
#include <chrono>
#include <cmath>
#include <deque>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "generate_internal.hpp"
#include "tumblegrasp/core/error.hpp"
#include "tumblegrasp/generator/sweep_state.hpp"

namespace tumblegrasp::generator::detail {

namespace {

namespace sy = synthesizer;

std::string snapshot_path(const std::string& db) {
  return db + ".sweep-snapshot";
}

void save_state(const SweepContext& ctx, std::int64_t node, const SweepState& s) {
  ctx.failures.attempt(
      node, [&] { database::Writer(ctx.opt.db, ctx.meta).set_run_state(kSweepStateKey, encode_sweep_state(s)); });
}

// The state a sweep resumes from, or nullopt to start at sweep 1.
std::optional<SweepState> stored_state(const SweepContext& ctx) {
  std::optional<std::string> text = database::Reader(ctx.opt.db, fast_read()).run_state(kSweepStateKey);
  std::optional<SweepState> s;
  try {
    s = decode_sweep_state(text.value_or(""));
  } catch (const Error& e) {
    ctx.log("sweep: " + ctx.opt.db + ": " + e.what() + "; sweeping from sweep 1");
    return std::nullopt;
  }
  if (s && ctx.pass_planned_nodes) {
    ctx.log("sweep: this run planned nodes after the interrupted sweep " + std::to_string(s->sweep) +
            ": sweeping from sweep 1");
    return std::nullopt;
  }
  return s;
}

// Makes (or, resuming, reuses) the sweep's snapshot; sweep 1 of a fresh start offers every usable
// solution. Returns the snapshot's entries.
std::map<std::int64_t, Stored> prepare_snapshot(const SweepContext& ctx, SweepState& s, bool resumed) {
  const std::string snap = snapshot_path(ctx.opt.db);
  if (resumed) {
    try {
      if (database::Reader(snap, fast_read()).content_fingerprint() == s.snapshot_fingerprint)
        return stored_entries(snap);
    } catch (const Error&) {  // missing or damaged: a fresh snapshot of the live file below
    }
    ctx.log("sweep " + std::to_string(s.sweep) + ": its snapshot is gone; continuing from a new snapshot of " +
            ctx.opt.db);
  }
  remove_quietly(snap);
  database::export_database(ctx.opt.db, snap);
  s.snapshot_fingerprint = database::Reader(snap, fast_read()).content_fingerprint();
  const auto stored = stored_entries(snap);
  if (s.sweep == 1 && !resumed)
    for (const auto& [i, e] : stored)
      if (sy::is_usable(e.status)) s.frontier.insert(i);
  return stored;
}

std::string improvement_line(int k, std::int64_t id, const Stored& old, const NodeRecord& n, double gain, bool moves) {
  std::ostringstream os;
  os << "sweep " << k << ": node " << id << " improved "
     << (sy::is_usable(old.status) ? num(old.cost) : sy::to_string(old.status)) << " -> " << n.cost << " (relative "
     << gain << ") from a neighbour's solution"
     << (moves ? "" : "; below the frontier tolerance: its neighbours are not re-solved for it");
  return os.str();
}

// Runs sweep s.sweep over the nodes it has not finished; returns whether the pool was stopped.
bool one_sweep(const SweepContext& ctx, SweepState& s, const std::map<std::int64_t, Stored>& stored,
               GenerateReport& rep) {
  const int k = s.sweep;
  const std::string snap = snapshot_path(ctx.opt.db);
  const database::GridSpec& grid = ctx.meta.grid;
  std::map<std::int64_t, std::vector<std::int64_t>> sources;
  std::deque<PoolTask> tasks;
  for (std::int64_t i : ctx.order) {
    if (!stored.count(i) || s.done.count(i)) continue;
    std::vector<std::int64_t> from;
    for (std::int64_t j : grid.neighbours(i))
      if (s.frontier.count(j) && stored.count(j) && sy::is_usable(stored.at(j).status)) from.push_back(j);
    if (from.empty()) continue;
    sources[i] = from;
    tasks.push_back({i, 1});
  }
  RunStatus st;
  st.phase = "sweep " + std::to_string(k);
  st.total = static_cast<std::int64_t>(tasks.size());
  ctx.log("sweep " + std::to_string(k) + ": " + std::to_string(tasks.size()) +
          " nodes to re-solve from their neighbours' solutions" +
          (s.done.empty() ? std::string() : " (resumed: " + std::to_string(s.done.size()) + " finished before)"));
  PoolCallbacks cb;
  cb.work = [&](const PoolTask& task) {
    const database::Reader snapshot(snap, fast_read());
    const std::optional<sy::Entry> held = snapshot.read_entry(task.id);
    if (!held) throw Error("node " + std::to_string(task.id) + " is not in the sweep's snapshot " + snap);
    const planner::PlanResult r =
        plan_from_neighbours(ctx.sc, ctx.models, grid, snapshot, task.id, sources.at(task.id));
    std::optional<sy::Entry> better =
        planner::improved_entry(*held, r.entry, ctx.sc.planner.global_search.minima_tolerance);
    if (!better) return std::string("kept");
    better->host = ctx.opt.host;
    return write_entry_or_report(ctx.opt.db, ctx.meta, *better, "improved " + encode_summary(*better));
  };
  cb.done = [&](const TaskResult& r) {
    if (r.end == TaskEnd::Abandoned) return false;  // unfinished: a resumed sweep re-solves it
    if (r.end == TaskEnd::Ok && is_write_failure(r.output)) {
      ctx.failures.record(r.id, write_failure_message(r.output));
      return false;
    }
    const bool improved = r.end == TaskEnd::Ok && r.output.rfind("improved ", 0) == 0;
    const Stored& old = stored.at(r.id);
    NodeRecord n;
    if (improved) n = decode_summary(r.id, r.output.substr(9));
    count_sweep_node(st, improved ? n.status : old.status, improved, r.end != TaskEnd::Ok);
    if (r.end != TaskEnd::Ok)
      ctx.log("sweep " + std::to_string(k) + ": node " + std::to_string(r.id) + ": worker " + r.reason +
              (r.output.empty() ? "" : ": " + r.output) + "; its entry is kept");
    if (improved) {
      const double gain = relative_gain(old.status, old.cost, n.status, n.cost);
      const bool moves = moves_frontier(gain, ctx.opt.sweep_frontier_tolerance);
      s.worst_gain = std::max(s.worst_gain, gain);
      if (moves) s.moved.insert(r.id);
      ++rep.sweep_improved;
      ctx.log(improvement_line(k, r.id, old, n, gain, moves));
    }
    s.done.insert(r.id);
    save_state(ctx, r.id, s);
    return false;
  };
  cb.tick = [&](int running, std::size_t) { ctx.show(st, running); };
  const PoolSummary ps = run_pool(std::move(tasks), ctx.pool, cb);
  ctx.show(st, 0);
  return ps.stopped;
}

}  // namespace

void run_sweeps(const SweepContext& ctx, GenerateReport& rep) {
  const planner::GlobalSearchSettings& gs = ctx.sc.planner.global_search;
  std::optional<SweepState> state = stored_state(ctx);
  const bool resuming = state.has_value();
  if (!resuming) {
    const database::Reader r(ctx.opt.db, fast_read());
    rep.sweep_converged = r.run_state("sweep.converged") == r.content_fingerprint();
    if (rep.sweep_converged) {
      rep.sweep_note = "the sweep converged earlier for these entries";
      ctx.log("sweep: " + rep.sweep_note);
      return;
    }
    state = SweepState{};
  } else {
    ctx.log("sweep: resuming the interrupted sweep " + std::to_string(state->sweep) + " (" +
            std::to_string(state->done.size()) + " nodes finished before)");
  }
  bool resumed = resuming;
  rep.first_sweep = state->sweep;
  while (state->sweep <= gs.max_sweeps) {
    const auto stored = prepare_snapshot(ctx, *state, resumed);
    resumed = false;
    save_state(ctx, -1, *state);
    if (ctx.failures.failed()) return;
    const bool stopped = one_sweep(ctx, *state, stored, rep);
    ++rep.sweeps;
    if (ctx.failures.failed()) return;
    if (stopped) {
      rep.stopped = true;
      rep.sweep_note = "stopped during sweep " + std::to_string(state->sweep) + "; a rerun resumes it";
      return;
    }
    std::ostringstream os;
    os << "sweep " << state->sweep << ": " << state->moved.size() << " nodes improved by more than "
       << ctx.opt.sweep_frontier_tolerance << " relative (the next frontier), largest relative improvement "
       << state->worst_gain;
    ctx.log(os.str());
    rep.sweep_converged = state->worst_gain <= gs.sweep_tolerance || state->moved.empty();
    remove_quietly(snapshot_path(ctx.opt.db));
    SweepState next;
    next.sweep = state->sweep + 1;
    next.frontier = state->moved;
    *state = next;
    if (rep.sweep_converged) break;
  }
  ctx.failures.attempt(-1, [&] {
    database::Writer w(ctx.opt.db, ctx.meta);
    w.set_run_state(kSweepStateKey, "");
    if (rep.sweep_converged)
      w.set_run_state("sweep.converged", database::Reader(ctx.opt.db, fast_read()).content_fingerprint());
  });
  if (!rep.sweep_converged) {
    rep.sweep_note = "not converged after " + std::to_string(gs.max_sweeps) + " sweeps; a rerun sweeps again";
    ctx.log("sweep: " + rep.sweep_note);
  }
}

}  // namespace tumblegrasp::generator::detail
