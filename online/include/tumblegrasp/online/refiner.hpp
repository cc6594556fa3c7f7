#pragma once
/// \file
/// Online refinement of a looked-up entry (beyond the paper): after the lookup, the approach and
/// the rigidization are planned again for the estimated tumble state, warm-started from the
/// looked-up entry, under a deadline, off the real-time thread. A refined entry that is usable
/// (both NLPs converged, tracking within its limits, the planner's 10x re-checks passed) replaces
/// the looked-up one before the approach starts; otherwise the looked-up entry is flown and the
/// fallback is recorded with its reason.
///
/// Threads: `Refiner::request` and `Refiner::wait` belong to a non-real-time thread (they start and
/// join a worker thread, allocate and may throw). `Refiner::outcome`, `Refiner::refined` and
/// `Refiner::choose` are for the 1 kHz thread: wait-free (one atomic load), no allocation, no
/// throw. The refined entry is published by a release store after it is complete and is not
/// touched again until the next request(), so the real-time thread reads it without a lock.
///
/// This component links the planner (Ipopt); the synthesizer stays solver-free.
#include <Eigen/Core>
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>

#include "tumblegrasp/planner/scenario.hpp"
#include "tumblegrasp/synthesizer/entry.hpp"

namespace tumblegrasp::online {

struct RefineSettings {
  /// Wall time (s) from the request to a refined entry; a refinement that ends later is a
  /// fallback ("deadline missed"). The planner stops at it (planner::PlanOptions::deadline: no
  /// solve runs past it, checked between Ipopt iterations, and no start begins after it), so a
  /// refinement ends within about one solver iteration of it.
  double deadline_s = 2.0;
  /// Iteration cap of each NLP solve (Ipopt max_iter; 0: the scenario's planner.solver.max_iter).
  /// A deterministic bound where the deadline is not (a Monte Carlo run on a loaded machine).
  int max_iterations = 0;
  /// With the `difference` Hessian: how many Ipopt iterations a differenced Hessian serves,
  /// SR1-updated in between (0: the scenario's planner.solver.hessian_refresh). Started next to a
  /// solution, fewer differenced Hessians pay; 4 was the fastest of 1, 2, 4 and 8 (docs/online.md).
  int hessian_refresh = 4;
  /// After a warm start that gives no usable entry, the scenario's first deterministic start
  /// (planner.starts = 1) is tried within the same deadline.
  bool cold_start_after_warm = true;
};

/// Where a refinement stands. Values are stable (recorded in run files).
enum class RefineOutcome : std::uint8_t {
  Idle = 0,      ///< nothing requested
  Running = 1,   ///< the worker is planning
  Refined = 2,   ///< a usable entry for the estimate is ready (refined())
  Fallback = 3,  ///< the refinement ended without one: fly the looked-up entry (RefineReport::reason)
};
const char* to_string(RefineOutcome o) noexcept;

/// What one refinement did.
struct RefineReport {
  RefineOutcome outcome = RefineOutcome::Idle;
  /// Fallback: why, e.g. "deadline missed: 2.31 s > 2 s", "unusable: approach: Infeasible ...",
  /// "error: <message>"; empty when refined.
  std::string reason;
  double wall_time_s = 0.0;                                           ///< request to end (s)
  double cpu_time_s = 0.0;                                            ///< CPU time of the refining thread (s)
  std::int32_t approach_iterations = 0, rigidization_iterations = 0;  ///< of the refined entry's solves
  std::int32_t starts = 0;                                            ///< starts tried (the warm start first)
  Eigen::Vector3d key = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());  ///< rad/s
  double cost_looked_up = std::numeric_limits<double>::quiet_NaN();  ///< the looked-up entry's (W^2 s)
  double cost_refined = std::numeric_limits<double>::quiet_NaN();    ///< the refined entry's (NaN unless refined)
};

/// Refines `looked_up` for the Target body rate `omega_estimate` (in T, rad/s) synchronously in the
/// calling thread: planner::plan_entry from the entry's warm start (planner::warm_start_from_entry)
/// with the deadline and iteration cap of `settings`. On Refined, `out` holds the new entry (its key
/// the estimate, its grid index the looked-up one's); otherwise `out` is left as it was.
/// Throws Error(Usage) for a non-finite estimate or settings out of range (deadline_s > 0,
/// max_iterations >= 0); a looked-up entry without a trajectory or a planner error is a Fallback.
RefineReport refine(const planner::Scenario& scenario, const planner::ScenarioModels& models,
                    const RefineSettings& settings, const synthesizer::Entry& looked_up,
                    const Eigen::Vector3d& omega_estimate, synthesizer::Entry& out);

/// Runs refine() on a worker thread for a controller (see the file comment for which thread may
/// call what). `scenario` and `models` must outlive the Refiner.
class Refiner {
 public:
  Refiner(const planner::Scenario& scenario, const planner::ScenarioModels& models, RefineSettings settings = {});
  ~Refiner();  ///< joins a running worker (it ends within the deadline's solve limits)
  Refiner(const Refiner&) = delete;
  Refiner& operator=(const Refiner&) = delete;

  /// Non-real-time. Starts refining a copy of `looked_up` for `omega_estimate` and returns at once.
  /// The previous refined entry is released: call it only when the real-time thread no longer
  /// flies that one. Throws Error(Usage) while a refinement is running, for a non-finite estimate,
  /// or when `looked_up` is not usable (there is nothing to fall back to).
  void request(const synthesizer::Entry& looked_up, const Eigen::Vector3d& omega_estimate);
  /// Non-real-time. Blocks until the running refinement ends (at once if none) and returns its report.
  RefineReport wait();

  /// Real-time: where the refinement stands (one acquire load).
  RefineOutcome outcome() const noexcept { return outcome_.load(std::memory_order_acquire); }
  /// Real-time: the refined entry when outcome() is Refined, else nullptr (one acquire load).
  const synthesizer::Entry* refined() const noexcept { return published_.load(std::memory_order_acquire); }
  /// Real-time: the entry to fly now, the refined one if it is ready, else `looked_up`. Call it once
  /// when the approach starts: an entry that arrives later must not replace the one being flown.
  const synthesizer::Entry& choose(const synthesizer::Entry& looked_up) const noexcept {
    const synthesizer::Entry* r = refined();
    return r ? *r : looked_up;
  }

 private:
  void join();

  const planner::Scenario& scenario_;
  const planner::ScenarioModels& models_;
  RefineSettings settings_;
  std::unique_ptr<synthesizer::Entry> looked_up_;
  std::unique_ptr<synthesizer::Entry> result_;
  RefineReport report_;
  std::atomic<RefineOutcome> outcome_{RefineOutcome::Idle};
  std::atomic<const synthesizer::Entry*> published_{nullptr};  ///< result_ once it is complete
  std::thread worker_;
};

}  // namespace tumblegrasp::online
