#include "tumblegrasp/control/impedance.hpp"

#include <cmath>
#include <string>

#include <Eigen/Geometry>

#include "tumblegrasp/core/error.hpp"

namespace tumblegrasp::control {

namespace {
Eigen::Matrix3d exp_so3(const Eigen::Vector3d& phi) {
  const double a = phi.norm();
  if (a < 1e-12) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(a, phi / a).toRotationMatrix();
}
bool finite(const dynamics::SE3& H) { return H.R.allFinite() && H.p.allFinite(); }
}  // namespace

Vector6d pose_error(const dynamics::SE3& H_1, const dynamics::SE3& H_2) noexcept {
  Vector6d e;
  e.head<3>() = H_1.p - H_2.p;
  const Eigen::Matrix3d R = H_1.R * H_2.R.transpose();
  e.tail<3>() << 0.5 * (R(2, 1) - R(1, 2)), 0.5 * (R(0, 2) - R(2, 0)), 0.5 * (R(1, 0) - R(0, 1));
  return e;
}

VisualServo::VisualServo(const VisualServoConfig& config) : config_(config) {
  for (int i = 0; i < 6; ++i)
    if (!(config_.gain[i] > 0.0) || !std::isfinite(config_.gain[i]))
      throw Error("VisualServoConfig.gain[" + std::to_string(i) + "]: expected a finite value > 0 (1/s), got " +
                  std::to_string(config_.gain[i]));
}

void VisualServo::reset(const dynamics::SE3& H_IE) noexcept {
  H_ev_ = H_IE;
  started_ = true;
}

Result VisualServo::update(const VisualServoInput& in, VisualServoOutput& out) noexcept {
  if (!(in.dt > 0.0) || !std::isfinite(in.dt) || !finite(in.H_IG) || !finite(in.H_IE) || !in.twist_G.allFinite() ||
      !in.reference.position_ge.allFinite() || !in.reference.quaternion_ge_wxyz.allFinite() ||
      !in.reference.twist_ge.allFinite())
    return Result::ErrorInvalidInput;
  if (!started_ || (config_.reset_on_sample && in.new_sample)) reset(in.H_IE);
  const Eigen::Vector4d& qw = in.reference.quaternion_ge_wxyz;
  const dynamics::SE3 H_GE(Eigen::Quaterniond(qw[0], qw[1], qw[2], qw[3]).normalized().toRotationMatrix(),
                           in.reference.position_ge);
  out.H_desired = in.H_IG * H_GE;
  const Eigen::Vector3d w_G = in.twist_G.tail<3>();
  const Eigen::Vector3d r = in.H_IG.R * in.reference.position_ge;
  out.twist_feedforward.tail<3>() = w_G + in.H_IG.R * in.reference.twist_ge.tail<3>();
  out.twist_feedforward.head<3>() = in.twist_G.head<3>() + w_G.cross(r) + in.H_IG.R * in.reference.twist_ge.head<3>();
  out.twist_virtual = config_.gain.cwiseProduct(pose_error(out.H_desired, H_ev_)) + out.twist_feedforward;
  // Integrate the virtual frame over one period: p += v dt, R = Exp(w dt) R (w in I).
  H_ev_.p += in.dt * out.twist_virtual.head<3>();
  H_ev_.R = exp_so3(in.dt * out.twist_virtual.tail<3>()) * H_ev_.R;
  out.H_virtual = H_ev_;
  return Result::Ok;
}

CartesianImpedanceInput make_impedance_input(int n) {
  CartesianImpedanceInput in;
  in.state = make_measured_state(n);
  in.q_ref = Eigen::VectorXd::Zero(n);
  in.qd_ref = Eigen::VectorXd::Zero(n);
  in.qdd_ff = Eigen::VectorXd::Zero(n);
  return in;
}

CartesianImpedance::CartesianImpedance(const dynamics::Model& model, int ee_frame, const CartesianImpedanceConfig& config)
    : model_(model), ee_frame_(ee_frame), config_(config), data_(model_) {
  const int n = model_.n_joints;
  if (ee_frame < 0 || ee_frame >= static_cast<int>(model_.frames.size()))
    throw Error("CartesianImpedance: ee_frame " + std::to_string(ee_frame) + " is not a frame of '" + model_.name + "'");
  for (int i = 0; i < 6; ++i) {
    if (!(config_.stiffness[i] > 0.0) || !std::isfinite(config_.stiffness[i]))
      throw Error("CartesianImpedanceConfig.stiffness[" + std::to_string(i) + "]: expected a finite value > 0, got " +
                  std::to_string(config_.stiffness[i]));
    if (!(config_.damping[i] > 0.0) || !std::isfinite(config_.damping[i]))
      throw Error("CartesianImpedanceConfig.damping[" + std::to_string(i) + "]: expected a finite value > 0, got " +
                  std::to_string(config_.damping[i]));
  }
  if (!(config_.nullspace_stiffness >= 0.0) || !(config_.nullspace_damping >= 0.0))
    throw Error("CartesianImpedanceConfig: nullspace_stiffness and nullspace_damping must be >= 0");
  if (config_.tau_max.size() == 0) config_.tau_max = model_.tau_max;
  if (config_.tau_max.size() != n)
    throw Error("CartesianImpedanceConfig.tau_max: expected " + std::to_string(n) + " values, got " +
                std::to_string(config_.tau_max.size()));
  nu_ = Eigen::VectorXd::Zero(6 + n);
  h_ = Eigen::VectorXd::Zero(n);
  gamma_ = Eigen::VectorXd::Zero(n);
  tmp_ = Eigen::VectorXd::Zero(n);
}

CartesianImpedanceOutput CartesianImpedance::make_output() const {
  CartesianImpedanceOutput out;
  out.tau = Eigen::VectorXd::Zero(model_.n_joints);
  return out;
}

Result CartesianImpedance::update(const CartesianImpedanceInput& in, CartesianImpedanceOutput& out) noexcept {
  const int n = model_.n_joints;
  if (!all_finite(in.state, n) || !finite(in.H_desired) || !in.twist_desired.allFinite() || in.q_ref.size() != n ||
      in.qd_ref.size() != n || in.qdd_ff.size() != n || !in.q_ref.allFinite() || !in.qd_ref.allFinite() ||
      !in.qdd_ff.allFinite() || out.tau.size() != n)
    return Result::ErrorInvalidInput;
  free_floating_terms(model_, data_, ee_frame_, in.state, nu_, h_);  // also J (frame) and J_g, M_hat
  out.H_IE = data_.frame_pose[ee_frame_];
  out.ee_twist.noalias() = data_.J * nu_;
  dynamics::dynamically_consistent_pinv(model_, data_);
  if (!data_.J_g_pinv.allFinite()) return Result::ErrorNumerical;
  out.pose_error = pose_error(in.H_desired, out.H_IE);
  const Vector6d F = config_.stiffness.cwiseProduct(out.pose_error) +
                     config_.damping.cwiseProduct(in.twist_desired - out.ee_twist);
  out.tau.noalias() = data_.J_g.transpose() * F;
  out.tau.noalias() += data_.M_hat * in.qdd_ff;
  out.tau += h_;
  // Null space: (1 - J_g^T J_g*^T) Gamma.
  gamma_ = -config_.nullspace_stiffness * (in.state.q - in.q_ref) - config_.nullspace_damping * (in.state.qd - in.qd_ref);
  const Vector6d y = data_.J_g_pinv.transpose() * gamma_;
  tmp_.noalias() = data_.J_g.transpose() * y;
  out.tau += gamma_ - tmp_;
  out.saturated = saturate_torques(config_.tau_max, out.tau);
  return Result::Ok;
}

}  // namespace tumblegrasp::control
