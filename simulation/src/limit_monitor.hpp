#pragma once
// Internal to the closed loop: the plant's torque and joint limits, watched at every step.
#include <Eigen/Core>

#include "run_log.hpp"
#include "tumblegrasp/dynamics/dynamics.hpp"

namespace tumblegrasp::simulation::detail {

/// Watches the plant's chaser against its URDF limits: the largest |tau_i| / tau_max_i, the
/// steps whose torques a controller clipped, the closest approach to the joint limits per phase,
/// the first step at which a joint left them (failure `joint_limit`) and the first at which a
/// joint ran faster than its velocity limit (failure `joint_rate`).
class LimitMonitor {
 public:
  explicit LimitMonitor(const dynamics::Model& chaser) : chaser_(chaser) {}
  /// The step's torques `tau` (N m, n values) and whether `controller` clipped them.
  void torques(double t, const Eigen::VectorXd& tau, bool saturated, const char* controller, RunLog& log);
  /// The plant's joint positions `q` (rad) at t in `phase` (as RecordRow::phase), `q_ref` the
  /// phase's reference (rad). Returns false, after the failure, when a joint is beyond a limit.
  bool joints(double t, int phase, const Eigen::VectorXd& q, const Eigen::VectorXd& q_ref, RunLog& log);
  /// The plant's joint rates `qd` (rad/s) at t in `phase`: the largest |qd_i| / qd_max_i, and
  /// false, after the failure `joint_rate`, when a joint is beyond its URDF velocity limit.
  bool rates(double t, int phase, const Eigen::VectorXd& qd, RunLog& log);

 private:
  // Fills the outcome's breach of joint `over` (0-based) and fails with its description.
  void breach(double t, int phase, int over, const Eigen::VectorXd& q, const Eigen::VectorXd& q_ref, RunLog& log);

  const dynamics::Model& chaser_;
};

}  // namespace tumblegrasp::simulation::detail
