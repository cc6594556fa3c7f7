#pragma once
// An independent second computation of the NLP costs for the solve tests: joint torques of the
// free-floating motion from the dynamics (CRBA + RNEA with the base acceleration for which no
// wrench acts on the base) at the sampled (q, qd, qdd), and the integral of the squared power
// by composite Simpson on a fine uniform grid (the NLPs use Gauss-Legendre per knot span and their
// own evaluators).
#include <algorithm>
#include <vector>

#include "tumblegrasp/dynamics/algorithms.hpp"
#include "tumblegrasp/planner/approach.hpp"
#include "tumblegrasp/planner/rigidization.hpp"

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

/// A phase's cost computed apart from the NLP, and the largest difference of its torques from the
/// NLP's samples (N m).
struct IndependentCost {
  double cost = 0.0;
  double torque_difference = 0.0;
};

/// The approach cost at x: the integral of (tau^T qd)^2 with torques from the dynamics at zero
/// momentum (CRBA + RNEA, not the NLP's evaluator), by Simpson on `intervals` uniform intervals
/// (not Gauss-Legendre per span); `intervals` a multiple of twice the knot spans keeps every knot,
/// where the integrand is only C0, on a panel boundary.
inline IndependentCost approach_cost(const ApproachProblem& p, const Eigen::VectorXd& x, const dynamics::Model& chaser,
                                     int intervals = 3000) {
  dynamics::Data d(chaser);
  std::vector<double> power2;
  IndependentCost c;
  for (const ApproachSample& a : p.sample(x, uniform_times(p.duration(), intervals))) {
    dynamics::forward_kinematics(chaser, d, a.H_IB, a.q);
    dynamics::crba(chaser, d);
    Vec6 tw;
    dynamics::base_twist_from_momentum(chaser, d, Vec6::Zero(), a.qd, tw);
    const Eigen::VectorXd tau = free_floating_torque(chaser, d, a.H_IB, tw, a.q, a.qd, a.qdd);
    c.torque_difference = std::max(c.torque_difference, (tau - a.tau).cwiseAbs().maxCoeff());
    power2.push_back(tau.dot(a.qd) * tau.dot(a.qd));
  }
  c.cost = simpson(power2, p.duration());
  return c;
}

/// The rigidization cost at x: the integral of (tau^T qd)^2 + acceleration_weight |qdd|^2 with
/// torques from the compound's dynamics at the sampled base motion, by Simpson as above.
inline IndependentCost rigidization_cost(const RigidizationProblem& p, const Eigen::VectorXd& x,
                                         double acceleration_weight, int intervals = 2000) {
  const dynamics::Model& m = p.compound_model();
  dynamics::Data d(m);
  std::vector<double> integrand;
  IndependentCost c;
  for (const RigidizationSample& a : p.sample(x, uniform_times(p.duration(), intervals))) {
    const Eigen::VectorXd tau = free_floating_torque(m, d, a.H_IB, a.base_twist, a.q, a.qd, a.qdd);
    c.torque_difference = std::max(c.torque_difference, (tau - a.tau).cwiseAbs().maxCoeff());
    integrand.push_back(tau.dot(a.qd) * tau.dot(a.qd) + acceleration_weight * a.qdd.squaredNorm());
  }
  c.cost = simpson(integrand, p.duration());
  return c;
}

}  // namespace tumblegrasp::planner::test
