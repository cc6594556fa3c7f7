#pragma once
// The constraint layout both NLPs build (approach_layout.cpp, rigidization.cpp): per row its name,
// its failure kind, index and time (ConstraintRow), its bounds and whether it is linear in x; and
// the joint-limit rows (via points, phase start, control points), which both problems hold alike.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "tumblegrasp/collision/collision.hpp"
#include "tumblegrasp/planner/nlp.hpp"
#include "tumblegrasp/planner/scenario.hpp"

namespace tumblegrasp::planner::detail {

struct RowLayout {
  std::vector<std::string> names;
  std::vector<ConstraintRow> row_info;  // parallel to names
  Eigen::VectorXd g_lo, g_hi;
  std::vector<bool> linear;
  JacobianStructure structure;  // nonzeros of the constraint Jacobian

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
  // The collision rows from r0: per via point v (at maneuver time t_via[v]) and pair group k, row
  // r0 + v G + k (G groups), "via[v+1].collision.<group>": the group's soft minimum of signed
  // distance - margin within [0, upper] (m; upper the solver's infinity).
  void add_collision_rows(int r0, const std::vector<double>& t_via, const std::vector<collision::PairGroup>& groups,
                          double upper) {
    const auto G = static_cast<int>(groups.size());
    for (int v = 0; v < static_cast<int>(t_via.size()); ++v)
      for (int k = 0; k < G; ++k) {
        add_row("via[" + std::to_string(v + 1) + "].collision." + collision::group_name(groups[static_cast<size_t>(k)]),
                synthesizer::FailureKind::Collision, -1, t_via[static_cast<size_t>(v)]);
        g_lo[r0 + v * G + k] = 0.0;
        g_hi[r0 + v * G + k] = upper;
      }
  }
  // Row r of the Jacobian structure touches every one of the nvar columns.
  void add_dense_structure_row(int r, int nvar) {
    for (int c = 0; c < nvar; ++c) {
      structure.rows.push_back(r);
      structure.cols.push_back(c);
    }
  }

  // The control-point rows' values from r0 (the parameters x themselves) into g and, with jac (the
  // dense ncon x nvar Jacobian), their unit derivatives.
  static void control_point_values(int r0, const Eigen::VectorXd& x, Eigen::VectorXd& g, Eigen::MatrixXd* jac) {
    g.segment(r0, x.size()) = x;
    if (jac)
      for (Eigen::Index i = 0; i < x.size(); ++i) (*jac)(r0 + i, i) = 1.0;
  }
  // The Jacobian values in structure order (jac_values, sized to the structure) from the dense
  // ncon x nvar Jacobian.
  void jacobian_values(const Eigen::MatrixXd& jac_dense, Eigen::VectorXd& jac_values) const {
    for (size_t k = 0; k < structure.rows.size(); ++k)
      jac_values[static_cast<Eigen::Index>(k)] = jac_dense(structure.rows[k], structure.cols[k]);
  }
};

}  // namespace tumblegrasp::planner::detail
