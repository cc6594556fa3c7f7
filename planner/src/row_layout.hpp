#pragma once
// The constraint layout both NLPs build (approach_layout.cpp, rigidization.cpp): per row its name,
// its failure kind, index and time (ConstraintRow), its bounds and whether it is linear in x; and
// the joint-limit rows (via points, phase start, control points), which both problems hold alike.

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
  // The 2n rows from r0 of the via point named `prefix` (e.g. "via[2].") at time t: qd within
  // +-qd_max (linear in x), tau within +-tau_max.
  void add_joint_rows(int r0, const std::string& prefix, double t, const JointLimits& lim) {
    const auto n = static_cast<int>(lim.q_lo.size());
    for (int j = 0; j < n; ++j) {
      add_row(prefix + "qd[" + std::to_string(j) + "]", synthesizer::FailureKind::JointVelocity, j, t);
      g_lo[r0 + j] = -lim.qd_max[j];
      g_hi[r0 + j] = lim.qd_max[j];
      linear[static_cast<size_t>(r0 + j)] = true;
    }
    add_torque_rows(r0 + n, prefix, t, lim);
  }
  // The n rows from r0 holding tau within +-tau_max at time t (the via points', and the phase
  // start's, "start.", where q and qd are fixed but qdd is free).
  void add_torque_rows(int r0, const std::string& prefix, double t, const JointLimits& lim) {
    const auto n = static_cast<int>(lim.q_lo.size());
    for (int j = 0; j < n; ++j) {
      add_row(prefix + "tau[" + std::to_string(j) + "]", synthesizer::FailureKind::JointTorque, j, t);
      g_lo[r0 + j] = -lim.tau_max[j];
      g_hi[r0 + j] = lim.tau_max[j];
    }
  }
  // The n nb rows from r0 holding every free control point within [q_lo, q_hi]: row r0 + j nb + l
  // is parameter x[j nb + l] itself ("ctrl[l].q[j]", at time t_ctrl[l], the point's Greville time).
  // A cubic B-spline lies in the convex hull of its four active control points, so with c_0 and
  // c_1 (the start state) inside, q(t) keeps the bounds at every t, not only at points.
  void add_control_point_rows(int r0, int nb, const std::vector<double>& t_ctrl, const JointLimits& lim) {
    const auto n = static_cast<int>(lim.q_lo.size());
    for (int j = 0; j < n; ++j)
      for (int l = 0; l < nb; ++l) {
        const int r = r0 + j * nb + l;
        add_row("ctrl[" + std::to_string(l) + "].q[" + std::to_string(j) + "]", synthesizer::FailureKind::JointPosition,
                j, t_ctrl[static_cast<size_t>(l)]);
        g_lo[r] = lim.q_lo[j];
        g_hi[r] = lim.q_hi[j];
        linear[static_cast<size_t>(r)] = true;
      }
  }
};

}  // namespace tumblegrasp::planner::detail
