#pragma once
// Internal to the closed loop: the time-series record (RecordRow every 1 / record_rate_hz).
#include <vector>

#include "phases.hpp"
#include "tumblegrasp/control/target_ekf.hpp"
#include "tumblegrasp/simulation/closed_loop.hpp"

namespace tumblegrasp::simulation::detail {

/// What one row is made of at step t (see RecordRow for units and frames).
struct RowSources {
  const ManeuverPhases& phases;        ///< phase, joint reference, torques, tracking errors
  const StepTruth& truth;              ///< true E and G
  const Eigen::VectorXd& q;            ///< the plant's joint positions (rad)
  Eigen::VectorXd qd;                  ///< and rates (rad/s)
  Eigen::Vector3d omega_true;          ///< the plant's Target body rate (rad/s, in T)
  const control::TargetEstimate& est;  ///< the EKF's estimate (default-constructed before it starts)
  bool ekf_ready;                      ///< the EKF has an estimate
  const dynamics::SE3& H_TG;           ///< G in T of the controller's Target model
  double vision_error, chi2;           ///< of the latest delivered frame (m, d^2)
};

/// Appends rows to the record every 1 / rate_hz s of maneuver time from t0.
class Recorder {
 public:
  Recorder(double t0, double rate_hz, std::vector<RecordRow>& rows) : next_(t0), every_(1.0 / rate_hz), rows_(rows) {}
  /// Whether a row is due at t (maneuver time, s); schedules the next one when it is.
  bool due(double t) {
    if (!(t >= next_ - 1e-9)) return false;
    next_ += every_;
    return true;
  }
  /// Appends the row of step t.
  void append(double t, const RowSources& s);

 private:
  double next_, every_;
  std::vector<RecordRow>& rows_;
};

}  // namespace tumblegrasp::simulation::detail
