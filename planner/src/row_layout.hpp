#pragma once
// The constraint layout both NLPs build (approach_layout.cpp, rigidization.cpp): per row its name,
// its failure kind, index and time (ConstraintRow), its bounds and whether it is linear in x; and
// the joint-limit rows of one via point, which both problems hold alike.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "tumblegrasp/planner/approach.hpp"
#include "tumblegrasp/planner/scenario.hpp"

namespace tumblegrasp::planner::detail {

struct RowLayout {
  std::vector<std::string> names;
  std::vector<ConstraintRow> row_info;  // parallel to names
  Eigen::VectorXd g_lo, g_hi;
  std::vector<bool> linear;

  // Empties the names and rows and sizes the bounds and linearity flags for ncon rows.
  void reset_rows(int ncon) {
    g_lo.setZero(ncon);
    g_hi.setZero(ncon);
    names.clear();
    row_info.clear();
    linear.assign(static_cast<size_t>(ncon), false);
  }
  // Appends the next row's name and record (t: time of the maneuver the row holds at).
  void add_row(std::string name, synthesizer::FailureKind kind, int index, double t) {
    names.push_back(std::move(name));
    row_info.push_back({kind, index, t});
  }
  // The 3n rows from r0 of the via point named `prefix` (e.g. "via[2].") at time t: q within
  // [q_lo, q_hi] and qd within +-qd_max (both linear in x), tau within +-tau_max.
  void add_joint_rows(int r0, const std::string& prefix, double t, const JointLimits& lim) {
    using FK = synthesizer::FailureKind;
    const auto n = static_cast<int>(lim.q_lo.size());
    for (int j = 0; j < n; ++j) {
      add_row(prefix + "q[" + std::to_string(j) + "]", FK::JointPosition, j, t);
      g_lo[r0 + j] = lim.q_lo[j];
      g_hi[r0 + j] = lim.q_hi[j];
      linear[static_cast<size_t>(r0 + j)] = true;
    }
    for (int j = 0; j < n; ++j) {
      add_row(prefix + "qd[" + std::to_string(j) + "]", FK::JointVelocity, j, t);
      g_lo[r0 + n + j] = -lim.qd_max[j];
      g_hi[r0 + n + j] = lim.qd_max[j];
      linear[static_cast<size_t>(r0 + n + j)] = true;
    }
    for (int j = 0; j < n; ++j) {
      add_row(prefix + "tau[" + std::to_string(j) + "]", FK::JointTorque, j, t);
      g_lo[r0 + 2 * n + j] = -lim.tau_max[j];
      g_hi[r0 + 2 * n + j] = lim.tau_max[j];
    }
  }
};

}  // namespace tumblegrasp::planner::detail
