#include "tumblegrasp/control/impedance.hpp"

#include <algorithm>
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
bool finite(const dynamics::SE3& H) {
  return H.R.allFinite() && H.p.allFinite();
}

// Joint-limit repulsion (Khatib's potential field; header) added to the null-space torque `gamma`
// (N m, n values) for each side of a joint within limit_activation (rad) of its limit; returns the
// number of such sides. Allocation-free.
int add_limit_repulsion(const CartesianImpedanceConfig& c, const MeasuredState& s, int n,
                        Eigen::VectorXd& gamma) noexcept {
  if (!(c.limit_stiffness > 0.0 || c.limit_damping > 0.0)) return 0;
  // Only the self-motion is used, so the Cartesian task is not traded for the limits.
  int active = 0;
  const double a = c.limit_activation;
  for (int i = 0; i < n; ++i) {
    const double q = s.q[i], qd = s.qd[i];
    const double d_hi = c.q_max[i] - q, d_lo = q - c.q_min[i];
    if (d_hi < a) {
      const double u = (a - d_hi) / a;
      gamma[i] -= c.limit_stiffness * a * u * u + c.limit_damping * u * std::max(0.0, qd);
      ++active;
    }
    if (d_lo < a) {
      const double u = (a - d_lo) / a;
      gamma[i] += c.limit_stiffness * a * u * u + c.limit_damping * u * std::max(0.0, -qd);
      ++active;
    }
  }
  return active;
}

// The held set A of the limit priority: the joints within limit_priority_distance (rad, less the
// lookahead's travel) of their nearer limit, in `active` (indices), `weight` (smoothstep W),
// `accel` (the braking and holding acceleration a_A, rad/s^2) and the columns M_hat^-1 e_i of `X`
// (from `llt`, M_hat factored); returns |A|. Workspaces sized n; allocation-free.
int collect_held_joints(const CartesianImpedanceConfig& c, const MeasuredState& s, int n,
                        const Eigen::LLT<Eigen::MatrixXd>& llt, Eigen::VectorXi& active, Eigen::VectorXd& weight,
                        Eigen::VectorXd& accel, Eigen::MatrixXd& X) noexcept {
  const double d0 = c.limit_priority_distance, d1 = c.limit_hold_distance;
  const double wl = c.limit_priority_bandwidth;
  int k = 0;
  for (int i = 0; i < n; ++i) {
    const double q = s.q[i], qd = s.qd[i];
    const double d_hi = c.q_max[i] - q, d_lo = q - c.q_min[i];
    const bool upper = d_hi < d_lo;
    const double toward = upper ? qd : -qd;
    const double d = (upper ? d_hi : d_lo) - c.limit_priority_lookahead * std::max(0.0, toward);
    if (d >= d0) continue;
    const double u = std::min(1.0, (d0 - d) / (d0 - d1));
    const double q_hold = upper ? c.q_max[i] - d1 : c.q_min[i] + d1;
    // Brakes and holds, never pulls toward the limit (that part is left to the task's (1 - w)).
    const double a_hold = -wl * wl * (q - q_hold) - 2.0 * wl * qd;
    active[k] = i;
    weight[k] = u * u * (3.0 - 2.0 * u);  // smoothstep: C1 at both ends
    accel[k] = upper ? std::min(a_hold, 0.0) : std::max(a_hold, 0.0);
    X.col(k).setZero();
    X(i, k) = 1.0;
    llt.solveInPlace(X.col(k));  // M_hat^-1 e_i
    ++k;
  }
  return k;
}

// Adds to `tau` (N m) the correction of the k held joints: tau_A += B^-1 rhs with
// B = (M_hat^-1)_AA and rhs = W (a - (M_hat^-1 tau)_A), B factored by a hand-written Cholesky in
// the workspaces B and rhs (k <= n, no allocation). False when B is not positive definite.
bool hold_joints(int k, const Eigen::MatrixXd& X, const Eigen::VectorXi& active, const Eigen::VectorXd& weight,
                 const Eigen::VectorXd& accel, Eigen::MatrixXd& B, Eigen::VectorXd& rhs,
                 Eigen::VectorXd& tau) noexcept {
  for (int r = 0; r < k; ++r) {
    for (int c = 0; c < k; ++c) B(r, c) = X(active[r], c);
    rhs[r] = weight[r] * (accel[r] - X.col(r).dot(tau));
  }
  for (int j = 0; j < k; ++j) {
    double djj = B(j, j);
    for (int m = 0; m < j; ++m) djj -= B(j, m) * B(j, m);
    if (!(djj > 0.0)) return false;
    B(j, j) = std::sqrt(djj);
    for (int i = j + 1; i < k; ++i) {
      double v = B(i, j);
      for (int m = 0; m < j; ++m) v -= B(i, m) * B(j, m);
      B(i, j) = v / B(j, j);
    }
  }
  for (int i = 0; i < k; ++i) {  // L y = rhs
    for (int m = 0; m < i; ++m) rhs[i] -= B(i, m) * rhs[m];
    rhs[i] /= B(i, i);
  }
  for (int i = k - 1; i >= 0; --i) {  // L^T delta = y
    for (int m = i + 1; m < k; ++m) rhs[i] -= B(m, i) * rhs[m];
    rhs[i] /= B(i, i);
  }
  for (int r = 0; r < k; ++r) tau[active[r]] += rhs[r];
  return true;
}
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

CartesianImpedance::CartesianImpedance(const dynamics::Model& model, int ee_frame,
                                       const CartesianImpedanceConfig& config)
    : model_(model), ee_frame_(ee_frame), config_(config), terms_(model_), data_(model_) {
  const int n = model_.n_joints;
  if (ee_frame < 0 || ee_frame >= static_cast<int>(model_.frames.size()))
    throw Error("CartesianImpedance: ee_frame " + std::to_string(ee_frame) + " is not a frame of '" + model_.name +
                "'");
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
  if (!(config_.limit_activation > 0.0) || !std::isfinite(config_.limit_activation))
    throw Error("CartesianImpedanceConfig.limit_activation: expected a finite value > 0 (rad), got " +
                std::to_string(config_.limit_activation));
  if (!(config_.limit_stiffness >= 0.0) || !std::isfinite(config_.limit_stiffness) || !(config_.limit_damping >= 0.0) ||
      !std::isfinite(config_.limit_damping))
    throw Error("CartesianImpedanceConfig: limit_stiffness and limit_damping must be finite and >= 0 (got " +
                std::to_string(config_.limit_stiffness) + ", " + std::to_string(config_.limit_damping) + ")");
  if (!(config_.limit_priority_distance >= 0.0) || !std::isfinite(config_.limit_priority_distance) ||
      (config_.limit_priority_distance > 0.0 &&
       !(config_.limit_hold_distance >= 0.0 && config_.limit_hold_distance < config_.limit_priority_distance)) ||
      !(config_.limit_priority_bandwidth > 0.0) || !std::isfinite(config_.limit_priority_bandwidth))
    throw Error(
        "CartesianImpedanceConfig: expected limit_priority_distance >= 0, 0 <= limit_hold_distance < "
        "limit_priority_distance (rad) and limit_priority_bandwidth > 0 (rad/s), got " +
        std::to_string(config_.limit_priority_distance) + ", " + std::to_string(config_.limit_hold_distance) + ", " +
        std::to_string(config_.limit_priority_bandwidth));
  if (!(config_.limit_priority_lookahead >= 0.0) || !std::isfinite(config_.limit_priority_lookahead) ||
      !(config_.max_position_error > 0.0) || !(config_.max_angle_error > 0.0))
    throw Error(
        "CartesianImpedanceConfig: expected limit_priority_lookahead >= 0 (s), max_position_error > 0 (m) and "
        "max_angle_error > 0 (rad), got " +
        std::to_string(config_.limit_priority_lookahead) + ", " + std::to_string(config_.max_position_error) + ", " +
        std::to_string(config_.max_angle_error));
  if (config_.q_min.size() == 0) config_.q_min = model_.q_min;
  if (config_.q_max.size() == 0) config_.q_max = model_.q_max;
  if (config_.q_min.size() != n || config_.q_max.size() != n)
    throw Error("CartesianImpedanceConfig.q_min/q_max: expected " + std::to_string(n) + " values, got " +
                std::to_string(config_.q_min.size()) + " and " + std::to_string(config_.q_max.size()));
  if (config_.tau_max.size() == 0) config_.tau_max = model_.tau_max;
  if (config_.tau_max.size() != n)
    throw Error("CartesianImpedanceConfig.tau_max: expected " + std::to_string(n) + " values, got " +
                std::to_string(config_.tau_max.size()));
  gamma_ = Eigen::VectorXd::Zero(n);
  tmp_ = Eigen::VectorXd::Zero(n);
  X_ = Eigen::MatrixXd::Zero(n, n);
  B_ = Eigen::MatrixXd::Zero(n, n);
  rhs_ = Eigen::VectorXd::Zero(n);
  weight_ = Eigen::VectorXd::Zero(n);
  accel_ = Eigen::VectorXd::Zero(n);
  active_ = Eigen::VectorXi::Zero(n);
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
  free_floating_terms(model_, ee_frame_, in.state, terms_);  // M_hat, h_tilde, E's pose, twist and J_g
  out.H_IE = terms_.H_IF;
  out.ee_twist = terms_.twist;
  data_.M_hat = terms_.M_hat();
  data_.J_g = terms_.J_g;
  dynamics::dynamically_consistent_pinv(model_, data_);
  if (!data_.J_g_pinv.allFinite()) return Result::ErrorNumerical;
  out.pose_error = pose_error(in.H_desired, out.H_IE);
  Vector6d e = out.pose_error;
  const double ep = e.head<3>().norm(), ea = e.tail<3>().norm();
  if (ep > config_.max_position_error) e.head<3>() *= config_.max_position_error / ep;
  if (ea > config_.max_angle_error) e.tail<3>() *= config_.max_angle_error / ea;
  const Vector6d F = config_.stiffness.cwiseProduct(e) + config_.damping.cwiseProduct(in.twist_desired - out.ee_twist);
  out.tau.noalias() = terms_.J_g.transpose() * F;
  out.tau.noalias() += terms_.M_hat() * in.qdd_ff;
  // Null space: (1 - J_g^T J_g*^T) Gamma.
  gamma_ =
      -config_.nullspace_stiffness * (in.state.q - in.q_ref) - config_.nullspace_damping * (in.state.qd - in.qd_ref);
  out.limits_active = add_limit_repulsion(config_, in.state, n, gamma_);
  const Vector6d y = data_.J_g_pinv.transpose() * gamma_;
  tmp_.noalias() = terms_.J_g.transpose() * y;
  out.tau += gamma_ - tmp_;
  // Limit priority (header): near a limit the task's torque stops accelerating the joint there.
  // All joints in the zone at once (set A): tau_A += ((M_hat^-1)_AA)^-1 W (a_A - (M_hat^-1 tau)_A),
  // so that qdd_A = (1 - W) (M_hat^-1 tau)_A + W a_A exactly; one joint after the other would let
  // the second joint's correction push the first into its limit.
  out.limits_held = 0;
  if (config_.limit_priority_distance > 0.0) {
    const int k = collect_held_joints(config_, in.state, n, data_.M_hat_llt, active_, weight_, accel_, X_);
    out.limits_held = k;
    if (k > 0 && !hold_joints(k, X_, active_, weight_, accel_, B_, rhs_, out.tau)) return Result::ErrorNumerical;
  }
  out.tau += terms_.h;
  out.saturated = saturate_torques(config_.tau_max, out.tau);
  return Result::Ok;
}

}  // namespace tumblegrasp::control
