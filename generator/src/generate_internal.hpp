#pragma once
// Helpers shared by the generator's pass (generate.cpp) and its neighbour sweep (sweep.cpp).

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "tumblegrasp/database/database.hpp"
#include "tumblegrasp/generator/generate.hpp"
#include "tumblegrasp/generator/process_pool.hpp"
#include "tumblegrasp/planner/plan.hpp"
#include "write_failure.hpp"

namespace tumblegrasp::generator::detail {

std::string num(double v);
/// `jobs` of the options struct `owner` ("GenerateOptions", "NeighbourOptions"), 0 resolved to
/// one per core. Throws Error(Usage) naming `owner`.jobs for a negative value.
int resolve_jobs(int jobs, const char* owner);
/// The summary a worker sends back, and its decoding in the parent.
std::string encode_summary(const synthesizer::Entry& e);
NodeRecord decode_summary(std::int64_t index, const std::string& s);
/// (old - new) / |old| if both are usable, +inf if only the new one is, 0 if the new one is not.
double relative_gain(synthesizer::EntryStatus old_status, double old_cost, synthesizer::EntryStatus new_status,
                     double new_cost);
database::ReadOptions fast_read();

struct Stored {
  synthesizer::EntryStatus status;
  double cost;
};
std::map<std::int64_t, Stored> stored_entries(const std::string& db);

planner::PlanResult plan_from_neighbours(const planner::Scenario& sc, const planner::ScenarioModels& models,
                                         const database::GridSpec& g, const database::Reader& snapshot,
                                         std::int64_t index, const std::vector<std::int64_t>& sources);
/// Removes a database file and its -wal, -shm and -journal files, ignoring errors.
void remove_quietly(const std::string& path);

/// What the sweep phase needs from generate().
struct SweepContext {
  const planner::Scenario& sc;
  const planner::ScenarioModels& models;
  const database::Metadata& meta;
  const std::vector<std::int64_t>& order;
  const GenerateOptions& opt;
  PoolOptions pool;
  WriteFailures& failures;
  std::function<void(const std::string&)> log;
  /// Shows the live status of the phase (started at the given time).
  std::function<void(RunStatus&, int running)> show;
  bool pass_planned_nodes = false;  ///< pass 1 of this run planned nodes: a stored sweep state is stale
};

/// The neighbour sweep after a complete pass (sweep.cpp): fills rep.sweeps, first_sweep,
/// sweep_converged, sweep_improved, sweep_note and stopped.
void run_sweeps(const SweepContext& ctx, GenerateReport& rep);

}  // namespace tumblegrasp::generator::detail
