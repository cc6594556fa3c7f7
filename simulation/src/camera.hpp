#pragma once
// Internal to the closed loop: the camera on E and the delivery of its frames to the Target EKF.
#include <deque>
#include <random>

#include "run_log.hpp"
#include "tumblegrasp/control/target_ekf.hpp"
#include "tumblegrasp/simulation/closed_loop.hpp"

namespace tumblegrasp::simulation::detail {

/// The camera of CameraConfig: a frame every 1 / rate_hz s from the plant's start, none while
/// |r_EG| < dropout_range_m (events dropout_start / dropout_end), noise growing near G and
/// outliers drawn from the config's seed; each frame reaches the EKF latency_s after its capture,
/// and the EKF's gate rejects outliers (events outlier_rejected, ekf_reinitialized).
class Camera {
 public:
  /// H_TG: G in T of the controller's Target model; t0: the plant's start (maneuver time, s);
  /// reinitialize_after: the EKF's setting, for the event text.
  Camera(const CameraConfig& config, const dynamics::SE3& H_TG, double t0, int reinitialize_after);

  /// Captures a frame when one is due at t (maneuver time, s) from the true poses H_IE, H_IG (in I).
  void capture(double t, const dynamics::SE3& H_IE, const dynamics::SE3& H_IG, RunLog& log);
  /// Hands the frames due by t to `ekf` (the first one initializes it); returns whether one of
  /// them updated the estimate (a new sample for the servo).
  bool deliver(double t, control::TargetEkf& ekf, RunLog& log);

  double last_chi2() const noexcept { return last_chi2_; }  ///< d^2 of the latest delivered frame
  /// |p_meas - p_true| of G of the latest delivered frame (m).
  double last_vision_error() const noexcept { return last_vision_error_; }

 private:
  struct Pending {
    double deliver = 0.0;  // maneuver time of delivery (s)
    control::TargetPoseMeasurement m;
    double position_error = 0.0;  // |p_meas - p_true| of G (m)
  };
  // Draws the frame's position and angle errors (m, rad, in E) for the noise sigmas sp, sa.
  void draw_errors(double sp, double sa, Eigen::Vector3d& dp, Eigen::Vector3d& da);
  // Queues the measurement of H_EG (true pose of G in E, at range |p|) captured at t.
  void measure(double t, const dynamics::SE3& H_IE, const dynamics::SE3& H_EG, double range);

  const CameraConfig& cfg_;
  dynamics::SE3 H_TG_;
  double t0_;
  int reinitialize_after_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> nd_{0.0, 1.0};
  std::uniform_real_distribution<double> ud_{0.0, 1.0};
  std::deque<Pending> pending_;
  long frame_index_ = 0;
  bool in_dropout_ = false;
  double last_chi2_ = std::nan(""), last_vision_error_ = std::nan("");
};

}  // namespace tumblegrasp::simulation::detail
