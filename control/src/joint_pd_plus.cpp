#include "tumblegrasp/control/joint_pd_plus.hpp"

#include <cmath>
#include <string>

#include "tumblegrasp/core/error.hpp"

namespace tumblegrasp::control {

JointReference make_joint_reference(int n) {
  return {Eigen::VectorXd::Zero(n), Eigen::VectorXd::Zero(n), Eigen::VectorXd::Zero(n)};
}

namespace {
void check_gains(const Eigen::VectorXd& g, int n, const char* name) {
  if (g.size() != n)
    throw Error(std::string("JointPdPlusConfig.") + name + ": expected " + std::to_string(n) + " values, got " +
                std::to_string(g.size()));
  for (int i = 0; i < n; ++i)
    if (!(g[i] > 0.0) || !std::isfinite(g[i]))
      throw Error(std::string("JointPdPlusConfig.") + name + "[" + std::to_string(i) +
                  "]: expected a finite value > 0, got " + std::to_string(g[i]));
}
}  // namespace

JointPdPlus::JointPdPlus(const dynamics::Model& model, int frame_id, const JointPdPlusConfig& config)
    : model_(model), config_(config), terms_(model_), M_hat_llt_(model_.n_joints) {
  const int n = model_.n_joints;
  if (frame_id < 0 || frame_id >= static_cast<int>(model_.frames.size()))
    throw Error("JointPdPlus: frame_id " + std::to_string(frame_id) + " is not a frame of '" + model_.name + "'");
  if (config_.shaping == GainShaping::Diagonal) {
    check_gains(config_.kp, n, "kp");
    check_gains(config_.kd, n, "kd");
  } else if (!(config_.bandwidth > 0.0) || !(config_.damping_ratio > 0.0) || !std::isfinite(config_.bandwidth) ||
             !std::isfinite(config_.damping_ratio)) {
    throw Error("JointPdPlusConfig: bandwidth and damping_ratio must be finite and > 0 (got " +
                std::to_string(config_.bandwidth) + " rad/s and " + std::to_string(config_.damping_ratio) + ")");
  }
  if (config_.tau_max.size() == 0) config_.tau_max = model_.tau_max;
  check_gains(config_.tau_max, n, "tau_max");
  tmp_ = Eigen::VectorXd::Zero(n);
  kp_ = Eigen::MatrixXd::Zero(n, n);
  kd_ = Eigen::MatrixXd::Zero(n, n);
}

Result JointPdPlus::set_gains(const MeasuredState& s) noexcept {
  const int n = model_.n_joints;
  if (config_.shaping == GainShaping::Diagonal) {
    kp_.setZero();
    kd_.setZero();
    kp_.diagonal() = config_.kp;
    kd_.diagonal() = config_.kd;
    gains_set_ = true;
    return Result::Ok;
  }
  if (!all_finite(s, n)) return Result::ErrorInvalidInput;
  if (config_.shaping == GainShaping::Continuous) {
    gains_set_ = true;
    return Result::Ok;
  }
  free_floating_terms(model_, -1, s, terms_);  // M_hat, h_tilde (no frame)
  M_hat_llt_.compute(terms_.M_hat());
  if (M_hat_llt_.info() != Eigen::Success) return Result::ErrorNumerical;
  const double w = config_.bandwidth;
  kp_ = (w * w) * terms_.M_hat();
  kd_ = (2.0 * config_.damping_ratio * w) * terms_.M_hat();
  gains_set_ = true;
  return Result::Ok;
}

JointPdPlusOutput JointPdPlus::make_output() const {
  const int n = model_.n_joints;
  return {Eigen::VectorXd::Zero(n), Eigen::VectorXd::Zero(n), false};
}

Result JointPdPlus::update(const MeasuredState& s, const JointReference& r, JointPdPlusOutput& out) noexcept {
  const int n = model_.n_joints;
  if (!all_finite(s, n) || r.q.size() != n || r.qd.size() != n || r.qdd.size() != n || !r.q.allFinite() ||
      !r.qd.allFinite() || !r.qdd.allFinite() || out.tau.size() != n || out.error.size() != n)
    return Result::ErrorInvalidInput;
  if (!gains_set_) return Result::ErrorNotInitialized;
  free_floating_terms(model_, -1, s, terms_);  // M_hat, h_tilde (no frame)
  const Eigen::MatrixXd& M_hat = terms_.M_hat();
  if (config_.shaping == GainShaping::Continuous) {
    const double w = config_.bandwidth;
    kp_ = (w * w) * M_hat;
    kd_ = (2.0 * config_.damping_ratio * w) * M_hat;
  }
  out.error = r.q - s.q;
  out.tau.noalias() = M_hat * r.qdd;
  out.tau += terms_.h;
  out.tau.noalias() += kp_ * out.error;
  tmp_ = r.qd - s.qd;
  out.tau.noalias() += kd_ * tmp_;
  out.saturated = saturate_torques(config_.tau_max, out.tau);
  return Result::Ok;
}

}  // namespace tumblegrasp::control
