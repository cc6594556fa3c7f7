#pragma once
/// \file
/// The grid generator: plans every in-range node of a scenario's grid with the global search
/// (planner::plan_global over planner::search_starts) in a crash-isolated process pool, writes each
/// entry as it finishes (so any crash loses at most the nodes being planned), resumes from what the
/// database holds, and then runs the neighbour-consistency sweep. docs/generator.md has the whole
/// story; the choices in short:
///
/// - Determinism: node i is planned with planner.seed = planner::node_seed(global seed, i) from
///   starts that depend on nothing but the scenario and i, so its entry is bit-identical whatever the
///   job count, the shard or the order it is planned in, and a sharded run merged equals an
///   unsharded one before the sweep. Continuation from neighbours (whose solutions depend on what has
///   finished when) is therefore left to the sweep, which is deterministic: sweep k re-solves nodes
///   from a snapshot of the database taken when it starts (Jacobi, not Gauss-Seidel).
/// - Sweep: sweep 1 re-solves every node with an entry from each usable grid neighbour's solution
///   (planner::warm_start_from_entry, kind Neighbour) and stores the result where it is better
///   (planner::improved_entry); sweep k > 1 only from the neighbours that changed in sweep k - 1
///   (the others would give the same candidates again). It stops when no node improved by more than
///   planner.global_search.sweep_tolerance (relative) or after max_sweeps. A converged sweep is
///   recorded in the database (run_state 'sweep.converged' = the entries' content fingerprint), so
///   a rerun over unchanged entries does not sweep again. Shards never sweep: run generate on the
///   merged database to sweep it. Only an improvement beyond sweep_frontier_tolerance puts a
///   node's neighbours on the next frontier; an interrupted sweep resumes where it was
///   (sweep_state.hpp).
/// - One writer: generate holds the database's writer lock (database::WriterLock) for the whole
///   run and refuses a read-only target before planning (database::check_writable); a failed
///   write ends the run (write_failure.hpp) instead of being retried.
/// - Crashes: a worker killed by a signal, ending with an error, or overrunning the node time limit
///   is retried once in a fresh process; a second failure is recorded as SolverFailed with the
///   reason. The node time limit defaults to (2 S + 1) planner.solver.max_wall_time_s: S starts of
///   two NLPs each bounded by max_wall_time_s, plus one for the rest.
/// - Stop: the stop flag (1: start no new node, let the running ones finish; 2: kill them too, their
///   nodes stay unplanned) leaves a valid database that a rerun completes.

#include <csignal>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "tumblegrasp/database/metadata.hpp"
#include "tumblegrasp/generator/grid.hpp"
#include "tumblegrasp/planner/scenario.hpp"
#include "tumblegrasp/synthesizer/entry.hpp"

namespace tumblegrasp::generator {

/// Live state of a run, for a progress display.
struct RunStatus {
  std::string phase;          ///< "pass" or "sweep 2"
  std::int64_t total = 0;     ///< nodes this phase has to plan
  std::int64_t finished = 0;  ///< of them, ended (usable or not)
  std::int64_t usable = 0, failed = 0;
  std::int64_t improved = 0;  ///< sweeps: of the finished, entries replaced by a better one
  int running = 0;
  std::int64_t skipped = 0;       ///< nodes already usable in the database (or failed, without --retry-failed)
  std::int64_t out_of_range = 0;  ///< grid nodes beyond the tumble-rate limit
  double elapsed_s = 0.0;
  double nodes_per_hour = 0.0;  ///< finished / elapsed (0 before the first)
  double eta_s = -1.0;          ///< remaining / rate, -1 if unknown
};

struct GenerateOptions {
  std::string db;                  ///< output database, created if missing
  int jobs = 0;                    ///< worker processes; 0: the number of cores
  Shard shard;                     ///< plan only this shard's nodes
  bool retry_failed = false;       ///< plan again nodes stored Infeasible or SolverFailed
  std::int64_t max_nodes = -1;     ///< plan at most this many nodes in this run (-1: all)
  double node_time_limit_s = 0.0;  ///< 0: (2 S + 1) planner.solver.max_wall_time_s
  bool sweep = true;               ///< run the neighbour sweep after a complete pass (never for shards)
  /// Only a sweep re-solve that improves a node's cost by more than this (relative) puts its
  /// neighbours on the next sweep's frontier (moves_frontier, sweep_state.hpp); >= 0.
  double sweep_frontier_tolerance = 1e-6;
  std::string host;                                  ///< recorded in each entry (run statistic)
  const volatile std::sig_atomic_t* stop = nullptr;  ///< see the file comment; may be null
  std::function<void(const std::string&)> log;       ///< one line per event; may be empty
  std::function<void(const RunStatus&)> status;      ///< live status, several times a second; may be empty
};

/// One node planned (or retried, or given up) in this run.
struct NodeRecord {
  std::int64_t grid_index = -1;
  synthesizer::EntryStatus status = synthesizer::EntryStatus::NotSolved;
  double cost = 0.0;
  std::int32_t iterations = 0;
  double wall_time_s = 0.0;  ///< the worker's wall time (both attempts for a retried node)
  synthesizer::StartKind best_kind = synthesizer::StartKind::None;
  std::int32_t starts = 0, usable_starts = 0, distinct_minima = 0;
  int attempts = 1;
  std::string failure;
  std::string failure_record;  ///< synthesizer::describe of the entry's structured record ("none" if usable)
};

struct GenerateReport {
  std::int64_t grid_size = 0, in_range = 0, out_of_range = 0;
  std::int64_t in_shard = 0;      ///< in-range nodes of this shard
  std::int64_t skipped = 0;       ///< already in the database and not re-planned
  std::int64_t abandoned = 0;     ///< killed by a stop, left unplanned
  std::int64_t not_started = 0;   ///< left for a later run (stop, --max-nodes)
  std::vector<NodeRecord> nodes;  ///< the first pass's nodes of this run, in completion order
  int sweeps = 0;                 ///< sweeps run (or resumed) in this run
  int first_sweep = 0;  ///< the number of this run's first sweep (> 1: an interrupted sweep resumed), 0 if none ran
  bool sweep_converged = false;     ///< the sweep converged (now or in an earlier run)
  std::int64_t sweep_improved = 0;  ///< entries the sweeps replaced
  std::string sweep_note;           ///< why no sweep ran, if none did
  bool stopped = false;             ///< ended by the stop flag
  bool complete = false;            ///< every in-range node of the shard has an entry
  database::Progress progress;      ///< the database at the end
  double wall_time_s = 0.0;
};

/// Runs the generator for `scenario` into options.db. Throws Error for bad options (Usage), a
/// scenario without a grid (Config), an output of another scenario or grid (Data, before anything is
/// written), an output another process is writing (database::LockedError), an unwritable output (IO, before
/// anything is planned) or a write that failed during the run (IO, naming the file and the cause;
/// what was committed stays); every planning outcome is recorded in the database.
GenerateReport generate(const planner::Scenario& scenario, const GenerateOptions& options);

/// What the best of a node's neighbours' solutions gives it (db neighbours).
struct NeighbourCheck {
  std::int64_t grid_index = -1;
  synthesizer::EntryStatus stored_status = synthesizer::EntryStatus::NotSolved;
  double stored_cost = 0.0;
  std::int32_t neighbours = 0;  ///< usable neighbours tried
  bool reachable = false;       ///< some neighbour's solution gave a usable entry
  double best_cost = 0.0;       ///< the cheapest of them (if reachable)
  std::int64_t best_from = -1;  ///< from which neighbour
  double relative_improvement =
      0.0;  ///< (stored - best) / |stored|, > 0 if a neighbour does better; inf if the stored entry is not usable
  std::string error;  ///< the worker's failure, if it failed
};

struct NeighbourOptions {
  int jobs = 0;  ///< 0: the number of cores
  double node_time_limit_s = 0.0;
  const volatile std::sig_atomic_t* stop = nullptr;
  std::function<void(const std::string&)> log;
};

/// For every node of `db` with an entry and a usable neighbour: plans it from each usable
/// neighbour's solution (as sweep 1 does) and reports the best against the stored cost. Reads only;
/// the database is not changed. Ascending grid index.
std::vector<NeighbourCheck> check_neighbours(const std::string& db, const NeighbourOptions& options);

}  // namespace tumblegrasp::generator
