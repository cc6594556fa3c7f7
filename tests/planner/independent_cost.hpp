#pragma once
// An independent second computation of the NLP costs for the solve tests: joint torques of the
// free-floating motion from the dynamics (CRBA + RNEA with the base acceleration for which no
// wrench acts on the base) at the sampled (q, qd, qdd), and the integral of the squared power
// by composite Simpson on a fine uniform grid (the NLPs use 4-point Gauss-Legendre per knot span
// and their own AD evaluators).
#include <vector>

#include "tumblegrasp/dynamics/algorithms.hpp"

namespace tumblegrasp::planner::test {

using Vec6 = Eigen::Matrix<double, 6, 1>;

/// Joint torques (n) for base pose H_IB and base twist tw (in I), no wrench on the base.
inline Eigen::VectorXd free_floating_torque(const dynamics::Model& m, dynamics::Data& d, const dynamics::SE3& H_IB,
                                            const Vec6& tw, const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                                            const Eigen::VectorXd& qdd) {
  const int n = m.n_joints;
  dynamics::forward_kinematics(m, d, H_IB, q);
  dynamics::crba(m, d);
  const Eigen::MatrixXd M = d.M;
  Eigen::VectorXd nu(6 + n);
  nu << tw, qd;
  dynamics::nonlinear_effects(m, d, nu);
  const Vec6 a_b = -M.topLeftCorner<6, 6>().ldlt().solve(d.nle.head<6>() + M.block(0, 6, 6, n) * qdd);
  return M.block(0, 6, 6, n).transpose() * a_b + M.bottomRightCorner(n, n) * qdd + d.nle.tail(n);
}

/// Composite Simpson over values f at 2 m + 1 uniform points spanning `duration`.
inline double simpson(const std::vector<double>& f, double duration) {
  const size_t m2 = f.size() - 1;
  double s = f.front() + f.back();
  for (size_t i = 1; i < m2; ++i) s += (i % 2 ? 4.0 : 2.0) * f[i];
  return s * duration / (3.0 * static_cast<double>(m2));
}

inline std::vector<double> uniform_times(double duration, int intervals) {
  std::vector<double> t;
  for (int i = 0; i <= intervals; ++i) t.push_back(duration * i / intervals);
  return t;
}

}  // namespace tumblegrasp::planner::test
