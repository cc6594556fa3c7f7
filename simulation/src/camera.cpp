#include "camera.hpp"

#include <algorithm>

namespace tumblegrasp::simulation::detail {

Camera::Camera(const CameraConfig& config, const dynamics::SE3& H_TG, double t0, int reinitialize_after)
    : cfg_(config), H_TG_(H_TG), t0_(t0), reinitialize_after_(reinitialize_after), rng_(config.seed) {}

void Camera::capture(double t, const dynamics::SE3& H_IE, const dynamics::SE3& H_IG, RunLog& log) {
  if (!(t >= t0_ + frame_index_ / cfg_.rate_hz - 1e-9)) return;
  ++frame_index_;
  ++log.outcome().frames;
  const dynamics::SE3 H_EG = H_IE.inverse() * H_IG;
  const double range = H_EG.p.norm();
  if (range < cfg_.dropout_range_m) {
    ++log.outcome().dropped;
    if (!in_dropout_) log.event(t, "dropout_start", "range " + fmt(range) + " m");
    in_dropout_ = true;
    return;
  }
  if (in_dropout_) log.event(t, "dropout_end", "range " + fmt(range) + " m");
  in_dropout_ = false;
  measure(t, H_IE, H_EG, range);
}

void Camera::draw_errors(double sp, double sa, Eigen::Vector3d& dp, Eigen::Vector3d& da) {
  dp.setZero();
  da.setZero();
  if (!cfg_.noise) return;
  for (int i = 0; i < 3; ++i) dp[i] = sp * nd_(rng_);
  for (int i = 0; i < 3; ++i) da[i] = sa * nd_(rng_);
  if (ud_(rng_) < cfg_.outlier_probability) {
    Eigen::Vector3d dir(nd_(rng_), nd_(rng_), nd_(rng_));
    dir.normalize();
    if (frame_index_ % 2)
      dp += cfg_.outlier_position_m * dir;
    else
      da += cfg_.outlier_angle_deg * kDeg * dir;
  }
}

void Camera::measure(double t, const dynamics::SE3& H_IE, const dynamics::SE3& H_EG, double range) {
  const double grow = 1.0 + std::pow(cfg_.near_range_m / range, 2);
  const double sp = cfg_.position_sigma_m * grow, sa = cfg_.angle_sigma_deg * kDeg * grow;
  Eigen::Vector3d dp, da;
  draw_errors(sp, sa, dp, da);
  const double ang = da.norm();
  const dynamics::SE3 H_EG_m(
      (ang > 0 ? Eigen::AngleAxisd(ang, da / ang).toRotationMatrix() : Eigen::Matrix3d::Identity()) * H_EG.R,
      H_EG.p + dp);
  const double sps = std::max(sp, cfg_.min_sigma_position_m);
  const double sas = std::max(sa, cfg_.min_sigma_angle_deg * kDeg);
  control::Matrix6d cov = control::Matrix6d::Zero();
  cov.diagonal() << Eigen::Vector3d::Constant(sps * sps), Eigen::Vector3d::Constant(sas * sas);
  Pending pm;
  pm.deliver = t + cfg_.latency_s;
  control::target_pose_from_camera(H_IE, H_EG_m, cov, H_TG_, t, pm.m);
  pm.position_error = dp.norm();
  pending_.push_back(pm);
}

bool Camera::deliver(double t, control::TargetEkf& ekf, RunLog& log) {
  bool new_sample = false;
  while (!pending_.empty() && pending_.front().deliver <= t + 1e-9) {
    const Pending pm = pending_.front();
    pending_.pop_front();
    last_vision_error_ = pm.position_error;
    if (!ekf.initialized()) {
      ekf.initialize_from(pm.m);  // starts at the capture time; predict() brings it to t
      log.event(t, "ekf_initialized", "from the first frame");
      continue;
    }
    control::EkfUpdateInfo info;
    const control::Result r = ekf.update(pm.m, &info);
    if (r == control::Result::Ok || r == control::Result::RejectedOutlier || r == control::Result::Reinitialized)
      last_chi2_ = info.mahalanobis2;
    if (r == control::Result::Ok || r == control::Result::Reinitialized) new_sample = true;
    if (r == control::Result::RejectedOutlier)
      log.event(t, "outlier_rejected", "d2 " + fmt(info.mahalanobis2));
    else if (r == control::Result::Reinitialized)
      log.event(t, "ekf_reinitialized",
                "after " + std::to_string(reinitialize_after_) + " rejected frames in a row (d2 " +
                    fmt(info.mahalanobis2) + ")");
  }
  return new_sample;
}

}  // namespace tumblegrasp::simulation::detail
