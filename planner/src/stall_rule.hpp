#pragma once
// The stall rule of the global search's approaches (GlobalSearchSettings::stall_iterations), kept
// apart from the Ipopt adapter (problem_tnlp.hpp) that applies it once per iteration so that it can
// be tested on its own.

#include <algorithm>
#include <cmath>
#include <vector>

#include "tumblegrasp/planner/scenario.hpp"

namespace tumblegrasp::planner::detail {

class StallRule {
 public:
  // window W: the iterations a stall must last (<= 0: the rule never fires).
  explicit StallRule(int window) : window_(std::max(0, window)) {}

  // Records one iteration's primal infeasibility (as Ipopt's intermediate callback reports it, from
  // iteration 0); true once the last W iterations' values all stayed above
  // GlobalSearchSettings::kStallInfeasibility and above half of the best value before them, and the
  // current value is not below half of the value W iterations ago. The start point (iteration 0) is
  // not a reference: a solve that climbs away from a nearly feasible start point and then falls
  // steadily is not stalled.
  bool stalled(double inf_pr) {
    if (window_ == 0 || calls_++ == 0) return false;
    inf_pr_.push_back(inf_pr);
    const auto k = static_cast<int>(inf_pr_.size());
    if (k <= window_) return false;
    const auto split = inf_pr_.begin() + (k - window_);
    before_ = std::min(before_, *(split - 1));  // the value that just left the window
    const double recent = *std::min_element(split, inf_pr_.end());
    const double then = *(split - 1), now = inf_pr_.back();
    return recent > GlobalSearchSettings::kStallInfeasibility && recent > 0.5 * before_ && now >= 0.5 * then;
  }

 private:
  int window_;
  int calls_ = 0;
  std::vector<double> inf_pr_;  // per iteration, from iteration 1
  double before_ = INFINITY;    // the least value before the window
};

}  // namespace tumblegrasp::planner::detail
