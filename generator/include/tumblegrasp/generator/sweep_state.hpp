#pragma once
/// \file
/// The neighbour sweep's state between runs and its frontier rule (docs/generator.md, "Order,
/// determinism and the neighbour sweep").
///
/// The state of the sweep in progress is kept in the database (run_state key kSweepStateKey) and
/// updated after every node the sweep finishes, so a run killed during sweep k resumes sweep k
/// with the nodes it has not finished, from the same snapshot (kept beside the database while the
/// sweep runs), and its result equals an uninterrupted run's.

#include <cstdint>
#include <optional>
#include <set>
#include <string>

#include "tumblegrasp/synthesizer/entry.hpp"

namespace tumblegrasp::generator {

struct RunStatus;

inline constexpr const char* kSweepStateKey = "sweep.state";

struct SweepState {
  int sweep = 1;                     ///< the sweep in progress, 1-based
  std::string snapshot_fingerprint;  ///< content fingerprint of the sweep's snapshot
  double worst_gain = 0.0;           ///< the largest relative improvement of this sweep so far
  std::set<std::int64_t> frontier;   ///< nodes whose solutions this sweep offers their neighbours
  std::set<std::int64_t> done;       ///< nodes this sweep has finished (kept or improved)
  std::set<std::int64_t> moved;      ///< of them, improved beyond the frontier tolerance: the next frontier

  bool operator==(const SweepState&) const = default;
};

/// One line of text: "sweep=K;snapshot=FP;worst=G;frontier=1,3;done=1;moved=".
std::string encode_sweep_state(const SweepState& state);
/// The state from its text; nullopt for "" (no sweep in progress). Throws Error(Data) naming
/// run_state key `sweep.state`, the field and what was expected, for any other malformed text.
std::optional<SweepState> decode_sweep_state(const std::string& text);

/// Whether an improvement by relative `gain` (planner::improved_entry's candidate against the
/// stored entry; +inf for an unusable entry made usable) puts a node's neighbours on the next
/// sweep's frontier: only a gain above `tolerance` does. A re-solve that moved the cost by 1e-11
/// relative is not progress, and re-solving its neighbours again would give the same candidates.
bool moves_frontier(double gain, double tolerance) noexcept;

/// Counts a finished sweep node into the live status: `usable` counts the nodes whose entry is
/// usable after the re-solve (kept or improved), `improved` those the sweep replaced.
void count_sweep_node(RunStatus& status, synthesizer::EntryStatus kept_or_new, bool improved, bool worker_failed);

}  // namespace tumblegrasp::generator
