#pragma once
// The planner's parts of plan.hpp shared between its sources (private): the re-checks
// (recheck.cpp), one start of a search (plan.cpp) and the searches over starts (global_search.cpp).

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "tumblegrasp/planner/approach.hpp"
#include "tumblegrasp/planner/plan.hpp"
#include "tumblegrasp/planner/rigidization.hpp"
#include "tumblegrasp/planner/solve.hpp"

namespace tumblegrasp::planner::detail {

/// intervals + 1 equally spaced times from 0 to T (s), both ends included.
std::vector<double> dense_times(double T, int intervals);

/// Re-checks a rigidization solution x at `density` times its `vias` via points: the joints against
/// the URDF's nominal limits and (with a collision model) every checked pair but the
/// allowed_near_grasp ones against half its margin; times in the record are absolute (s).
Recheck recheck_rigidization(const RigidizationProblem& p, const Eigen::VectorXd& x, const ScenarioModels& models,
                             int vias, int density);

/// What the global search tells one start (plan_from): a cap on its approach's iterations, and when
/// to stop once the approach has converged (it repeats an earlier start's, or cannot win).
struct StartControl {
  int max_iter = 0;                                        // 0: the scenario's planner.solver.max_iter
  double cost_bound = INFINITY;                            // the best usable entry's cost so far
  std::vector<std::pair<int, Eigen::VectorXd>> converged;  // (start number, approach x) so far
  double duplicate_tolerance = 0.0;                        // rad, max norm (global_search.duplicate_tolerance)
  bool prune = false;                                      // global_search.prune
  SolveWatch watch;                                        // the stall rule (global_search.stall_iterations)

  // The number of the earlier start whose converged approach x repeats, or -1.
  int repeated_start(const Eigen::VectorXd& x) const {
    for (const auto& [start, xi] : converged)
      if ((x - xi).lpNorm<Eigen::Infinity>() < duplicate_tolerance) return start;
    return -1;
  }
};

/// One start: the approach from x0, then tracking and rigidization. Fills everything of the entry
/// except its multi-start record and wall time; `failure` is empty when the entry is usable.
/// `log_prefix` empty: no Ipopt logs; `warm` may be null (no multipliers, the rigidization's own
/// guess); `ctl` null: no cap and no pruning (plan_entry's starts).
PlanResult plan_from(const Scenario& sc, const ScenarioModels& models, const Eigen::Vector3d& omega_T0,
                     std::int64_t grid_index, const PlanOptions& opt, ApproachProblem& approach,
                     const Eigen::VectorXd& x0, const std::string& log_prefix, const WarmStart* warm,
                     const StartControl* ctl);

/// Passes `line` to opt.progress if it is set.
void say(const PlanOptions& opt, const std::string& line);

}  // namespace tumblegrasp::planner::detail
