#pragma once
/// \file
/// Planning one tumble state the way `tumblegrasp plan-one` does (also the Python module's
/// plan_one): either the generator's global search or the first usable of planner.starts.

#include <Eigen/Core>

#include "tumblegrasp/planner/plan.hpp"
#include "tumblegrasp/planner/scenario.hpp"

namespace tumblegrasp::planner {

/// Plans key `omega_T0` (the Target's body rate at t = 0 in T, rad/s) as grid index 0 of a
/// one-node database.
///  - global = true: the generator's global search (plan_global) with node 0's seed
///    (node_seed(planner.seed, 0)) over options.warm_start (if set) followed by every start of
///    planner.global_search (search_starts); the cheapest usable start is kept.
///  - global = false: plan_entry (options.warm_start first if set, then planner.starts in order,
///    the first usable wins).
/// Deterministic: the same scenario, key and options give a bit-identical entry. Throws Error as
/// plan_entry / plan_global do (non-finite key, models that do not fit the planner).
PlanResult plan_one(const Scenario& scenario, const ScenarioModels& models, const Eigen::Vector3d& omega_T0,
                    bool global, const PlanOptions& options = {});

}  // namespace tumblegrasp::planner
