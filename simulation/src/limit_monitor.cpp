#include "limit_monitor.hpp"

#include <algorithm>
#include <cmath>

namespace tumblegrasp::simulation::detail {

namespace {
const char* phase_name(int phase) {
  static const char* const names[] = {"observation", "approach", "tracking", "rigidization"};
  return phase >= 0 && phase < 4 ? names[phase] : "unknown phase";
}
}  // namespace

void LimitMonitor::torques(double t, const Eigen::VectorXd& tau, bool saturated, const char* controller, RunLog& log) {
  RunOutcome& out = log.outcome();
  for (int i = 0; i < chaser_.n_joints; ++i)
    out.max_torque_ratio = std::max(out.max_torque_ratio, std::abs(tau[i]) / chaser_.tau_max[i]);
  // The controllers clip their torques to the effort limits; a clipped step is counted, the first
  // one is an event, and a run that then fails says so in its failure detail.
  if (saturated) log.count_saturated_step(t, controller);
}

bool LimitMonitor::joints(double t, int phase, const Eigen::VectorXd& q, const Eigen::VectorXd& q_ref, RunLog& log) {
  const int n = chaser_.n_joints;
  int over = -1;
  for (int i = 0; i < n; ++i)
    if (q[i] < chaser_.q_min[i] - 1e-9 || q[i] > chaser_.q_max[i] + 1e-9) over = i;
  if (phase > 0) {
    JointLimitMargin& lm = log.outcome().limit_margin[phase - 1];
    for (int i = 0; i < n; ++i) {
      const double m = std::min(q[i] - chaser_.q_min[i], chaser_.q_max[i] - q[i]);
      if (lm.joint == 0 || m < lm.margin) lm = {i + 1, m, t};
    }
  }
  if (over < 0) return true;
  breach(t, phase, over, q, q_ref, log);
  return false;
}

bool LimitMonitor::rates(double t, int phase, const Eigen::VectorXd& qd, RunLog& log) {
  RunOutcome& out = log.outcome();
  int over = -1;
  double worst = 0.0;
  for (int i = 0; i < chaser_.n_joints; ++i) {
    const double r = std::abs(qd[i]) / chaser_.qd_max[i];
    out.max_joint_rate_ratio = std::max(out.max_joint_rate_ratio, r);
    if (r > 1.0 + 1e-9 && r > worst) {
      worst = r;
      over = i;
    }
  }
  if (over < 0) return true;
  log.fail(t, "joint_rate",
           "joint " + std::to_string(over + 1) + " at " + fmt(qd[over]) + " rad/s in " + phase_name(phase) +
               ", beyond its velocity limit " + fmt(chaser_.qd_max[over]) + " rad/s");
  return false;
}

void LimitMonitor::breach(double t, int phase, int over, const Eigen::VectorXd& q, const Eigen::VectorXd& q_ref,
                          RunLog& log) {
  // Which joint, in which phase, how far past the limit and how far the phase's reference was
  // from it: tells a controller that left the plan from a plan that already touched the limit.
  JointLimitBreach& b = log.outcome().limit_breach;
  const double qi = q[over];
  const bool upper = qi > chaser_.q_max[over];
  b.joint = over + 1;
  b.phase = phase;
  b.t = t;
  b.q = qi;
  b.limit = upper ? chaser_.q_max[over] : chaser_.q_min[over];
  b.excess = std::abs(qi - b.limit);
  b.q_ref = q_ref[over];
  b.ref_margin = upper ? b.limit - b.q_ref : b.q_ref - b.limit;
  log.fail(t, "joint_limit",
           "joint " + std::to_string(over + 1) + " at " + fmt(qi) + " rad in " + phase_name(phase) + ", " +
               fmt(b.excess * 180.0 / M_PI) + " deg beyond its " + (upper ? "upper" : "lower") + " limit " +
               fmt(b.limit) + " rad; reference " + fmt(b.q_ref) + " rad (" + fmt(b.ref_margin * 180.0 / M_PI) +
               " deg inside the limit), the plant " + fmt((qi - b.q_ref) * 180.0 / M_PI) + " deg from it");
}

}  // namespace tumblegrasp::simulation::detail
