#pragma once
// The stall rule of the global search's approaches (GlobalSearchSettings::stall_iterations), kept
// apart from the Ipopt adapter (problem_tnlp.hpp) that applies it once per iteration so that it can
// be tested on its own.

#include <algorithm>
#include <vector>

#include "tumblegrasp/planner/scenario.hpp"

namespace tumblegrasp::planner::detail {

class StallRule {
 public:
  // window W: the iterations a stall must last (<= 0: the rule never fires).
  explicit StallRule(int window) : window_(std::max(0, window)) {}

  // Records one iteration's primal infeasibility; true once the last W iterations' values all stayed
  // above GlobalSearchSettings::kStallInfeasibility and above half of the best value before them.
  bool stalled(double inf_pr) {
    if (window_ == 0) return false;
    inf_pr_.push_back(inf_pr);
    const auto k = static_cast<int>(inf_pr_.size());
    if (k <= window_) return false;
    const auto split = inf_pr_.begin() + (k - window_);
    const double before = *std::min_element(inf_pr_.begin(), split);
    const double recent = *std::min_element(split, inf_pr_.end());
    return recent > GlobalSearchSettings::kStallInfeasibility && recent > 0.5 * before;
  }

 private:
  int window_;
  std::vector<double> inf_pr_;  // per iteration, from iteration 0
};

}  // namespace tumblegrasp::planner::detail
