#include "tumblegrasp/planner/plan_one.hpp"

#include <utility>
#include <vector>

namespace tumblegrasp::planner {

PlanResult plan_one(const Scenario& sc, const ScenarioModels& models, const Eigen::Vector3d& key, bool global,
                    const PlanOptions& po) {
  if (!global) return plan_entry(sc, models, key, 0, po);
  Scenario node = sc;
  node.planner.seed = node_seed(sc.planner.seed, 0);
  std::vector<SearchStart> starts;
  if (po.warm_start) starts.push_back({synthesizer::StartKind::WarmStart, *po.warm_start, -1});
  for (SearchStart& s : search_starts(node, models, key)) starts.push_back(std::move(s));
  return plan_global(node, models, key, 0, starts, po);
}

}  // namespace tumblegrasp::planner
