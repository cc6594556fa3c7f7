#pragma once
// Internal to the closed loop (closed_loop.cpp and its parts): number text, and the run's log of
// events and failure.
#include <cmath>
#include <string>

#include <Eigen/Geometry>

#include "tumblegrasp/simulation/closed_loop.hpp"

namespace tumblegrasp::simulation::detail {

constexpr double kDeg = M_PI / 180.0;

/// `v` as number_text(v, kDigitsRecord), "%.9g" (the figures of events, failure details and the record).
std::string fmt(double v);

/// Rotation angle of R (rad, in [0, pi]).
inline double angle_of(const Eigen::Matrix3d& R) {
  return Eigen::AngleAxisd(R).angle();
}

/// The events and the failure of one run, written into its RunRecord; remembers when the
/// controllers first clipped their torques, for the failure detail.
class RunLog {
 public:
  explicit RunLog(RunRecord& record) : rec_(record) {}
  RunOutcome& outcome() noexcept { return rec_.outcome; }
  /// Appends the event (t: maneuver time, s).
  void event(double t, const std::string& kind, const std::string& detail);
  /// Sets the outcome's failure `why` and its detail "why: detail" (with the torque-clipping note
  /// when steps were clipped), and appends the failure event.
  void fail(double t, const std::string& why, const std::string& detail);
  /// Counts a control step whose torques `controller` ("impedance" or "PD+") clipped to the
  /// effort limits; the first one is an event.
  void count_saturated_step(double t, const char* controller);

 private:
  RunRecord& rec_;
  double first_saturation_ = 0.0;  // maneuver time of the first clipped step (s)
};

}  // namespace tumblegrasp::simulation::detail
