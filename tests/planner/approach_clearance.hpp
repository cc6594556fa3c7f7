#pragma once
// An independent pass over every checked pair along a planned approach (no soft minimum, no
// pruning): for the solve tests that hold the approach to its collision margins.
#include <Eigen/Core>
#include <cmath>
#include <vector>

#include "tumblegrasp/collision/collision.hpp"
#include "tumblegrasp/dynamics/algorithms.hpp"
#include "tumblegrasp/planner/approach.hpp"

namespace tumblegrasp::planner::test {

/// One pair's smallest signed distance (m) over the samples and the time (s) it was met.
struct PairClearance {
  double distance = INFINITY;
  double t = NAN;
};

/// Per pair of `cm` (its index): the smallest signed distance over the approach x of `p`, sampled at
/// `intervals` uniform intervals of [0, t_f1] (end points included), against the moving Target and
/// base as sample() gives them. `chaser` is the model `cm` was built for.
inline std::vector<PairClearance> closest_per_pair(const ApproachProblem& p, const Eigen::VectorXd& x,
                                                   const dynamics::Model& chaser, const collision::CollisionModel& cm,
                                                   int intervals) {
  collision::CollisionData cd(cm);
  dynamics::Data fk(chaser);
  std::vector<double> times;
  for (int i = 0; i <= intervals; ++i) times.push_back(p.duration() * i / intervals);
  std::vector<PairClearance> out(cm.pairs().size());
  for (const ApproachSample& s : p.sample(x, times)) {
    dynamics::forward_kinematics(chaser, fk, dynamics::SE3::Identity(), s.q);
    collision::compute_distances(cm, cd, fk, s.H_IB, s.H_IT, false);
    for (std::size_t k = 0; k < out.size(); ++k)
      if (cd.pairs[k].distance < out[k].distance) out[k] = {cd.pairs[k].distance, s.t};
  }
  return out;
}

}  // namespace tumblegrasp::planner::test
