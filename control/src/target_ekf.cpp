#include "tumblegrasp/control/target_ekf.hpp"

#include <cmath>
#include <string>
#include <utility>

#include <Eigen/Cholesky>

#include "tumblegrasp/core/error.hpp"

namespace tumblegrasp::control {

namespace {

Eigen::Matrix3d skew(const Eigen::Vector3d& a) {
  Eigen::Matrix3d m;
  m << 0, -a.z(), a.y(), a.z(), 0, -a.x(), -a.y(), a.x(), 0;
  return m;
}

Eigen::Vector3d euler_rhs(const Eigen::Vector3d& I, const Eigen::Vector3d& w) {
  return (-(w.cross(I.cwiseProduct(w)))).cwiseQuotient(I);
}

// d/dw of I^-1 (-(w x I w)) = -I^-1 ([w]x I - [I w]x).
Eigen::Matrix3d euler_jacobian(const Eigen::Vector3d& I, const Eigen::Vector3d& w) {
  const Eigen::Matrix3d Id = I.asDiagonal();
  return -(I.cwiseInverse().asDiagonal() * (skew(w) * Id - skew(Id * w)));
}

// The paper's scaled MRP (Eq. 18) of a unit quaternion, short way round.
Eigen::Vector3d mrp4(Eigen::Quaterniond dq) {
  if (dq.w() < 0) dq.coeffs() = -dq.coeffs();
  return 4.0 * dq.vec() / (1.0 + dq.w());
}

// Its inverse: the unit quaternion of a scaled MRP a, [16 - a.a; 8 a] / (16 + a.a).
Eigen::Quaterniond quat_from_mrp4(const Eigen::Vector3d& a) {
  const double n2 = a.squaredNorm();
  const double s = 1.0 / (16.0 + n2);
  return Eigen::Quaterniond((16.0 - n2) * s, 8.0 * a.x() * s, 8.0 * a.y() * s, 8.0 * a.z() * s);
}

bool symmetric_positive_definite(const Matrix6d& S) {
  if (!S.allFinite() || (S - S.transpose()).cwiseAbs().maxCoeff() > 1e-9 * (1.0 + S.cwiseAbs().maxCoeff()))
    return false;
  Eigen::LLT<Matrix6d> llt(S);
  return llt.info() == Eigen::Success;
}

// A measurement the filter can use: finite, a non-zero quaternion, a positive definite covariance.
bool valid_measurement(const TargetPoseMeasurement& m) {
  return std::isfinite(m.t_capture) && m.position.allFinite() && m.quaternion_wxyz.allFinite() &&
         m.quaternion_wxyz.norm() >= 1e-9 && symmetric_positive_definite(m.covariance);
}

}  // namespace

double chi_square_6_quantile(double p) noexcept {
  if (!(p > 0.0 && p < 1.0)) return std::nan("");
  auto cdf = [](double x) { return 1.0 - std::exp(-0.5 * x) * (1.0 + 0.5 * x + 0.125 * x * x); };
  double lo = 0.0, hi = 1.0;
  while (cdf(hi) < p) hi *= 2.0;
  for (int k = 0; k < 200 && hi - lo > 1e-12 * hi; ++k) {
    const double mid = 0.5 * (lo + hi);
    (cdf(mid) < p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

TargetEkf::TargetEkf(const TargetEkfConfig& config) : config_(config) {
  for (int i = 0; i < 3; ++i)
    if (!(config_.principal_inertia[i] > 0.0) || !std::isfinite(config_.principal_inertia[i]))
      throw Error("TargetEkfConfig.principal_inertia[" + std::to_string(i) + "]: expected a finite value > 0, got " +
                  std::to_string(config_.principal_inertia[i]));
  if (!(config_.angular_acceleration_psd >= 0.0) || !std::isfinite(config_.angular_acceleration_psd))
    throw Error("TargetEkfConfig.angular_acceleration_psd: expected a finite value >= 0, got " +
                std::to_string(config_.angular_acceleration_psd));
  if (!(config_.linear_acceleration_psd >= 0.0) || !std::isfinite(config_.linear_acceleration_psd))
    throw Error("TargetEkfConfig.linear_acceleration_psd: expected a finite value >= 0, got " +
                std::to_string(config_.linear_acceleration_psd));
  if (!(config_.gate_probability > 0.0 && config_.gate_probability < 1.0))
    throw Error("TargetEkfConfig.gate_probability: expected a value in (0, 1), got " +
                std::to_string(config_.gate_probability));
  if (!(config_.max_step > 0.0) || !std::isfinite(config_.max_step))
    throw Error("TargetEkfConfig.max_step: expected a finite value > 0 s, got " + std::to_string(config_.max_step));
  if (config_.reinitialize_after < 0)
    throw Error("TargetEkfConfig.reinitialize_after: expected a count >= 0 (0 = never), got " +
                std::to_string(config_.reinitialize_after));
  const std::pair<const char*, double> sigmas[] = {{"initial_angle_sigma", config_.initial_angle_sigma},
                                                   {"initial_position_sigma", config_.initial_position_sigma},
                                                   {"initial_omega_sigma", config_.initial_omega_sigma},
                                                   {"initial_velocity_sigma", config_.initial_velocity_sigma}};
  for (const auto& [name, v] : sigmas)
    if (!(v > 0.0) || !std::isfinite(v))
      throw Error(std::string("TargetEkfConfig.") + name + ": expected a finite value > 0, got " + std::to_string(v));
  gate_ = chi_square_6_quantile(config_.gate_probability);
}

Result TargetEkf::initialize(const TargetEstimate& e) noexcept {
  if (!std::isfinite(e.t) || !e.position.allFinite() || !e.quaternion_wxyz.allFinite() || !e.omega_T.allFinite() ||
      !e.velocity.allFinite() || !e.covariance.allFinite() || e.quaternion_wxyz.norm() < 1e-9)
    return Result::ErrorInvalidInput;
  if ((e.covariance - e.covariance.transpose()).cwiseAbs().maxCoeff() >
      1e-9 * (1.0 + e.covariance.cwiseAbs().maxCoeff()))
    return Result::ErrorInvalidInput;
  Eigen::LLT<Matrix12d> llt(e.covariance);
  if (llt.info() != Eigen::Success) return Result::ErrorInvalidInput;
  State s;
  s.t = e.t;
  s.q = Eigen::Quaterniond(e.quaternion_wxyz[0], e.quaternion_wxyz[1], e.quaternion_wxyz[2], e.quaternion_wxyz[3])
            .normalized();
  s.r = e.position;
  s.w = e.omega_T;
  s.v = e.velocity;
  s.P = e.covariance;
  base_ = s;
  output_ = s;
  applied_ = rejected_outliers_ = rejected_stale_ = reinitializations_ = 0;
  consecutive_rejections_ = 0;
  initialized_ = true;
  return Result::Ok;
}

void TargetEkf::start_state(const TargetPoseMeasurement& m, const Eigen::Vector3d& w, const Eigen::Vector3d& v,
                            State& s) const noexcept {
  s.t = m.t_capture;
  s.q = Eigen::Quaterniond(m.quaternion_wxyz[0], m.quaternion_wxyz[1], m.quaternion_wxyz[2], m.quaternion_wxyz[3])
            .normalized();
  s.r = m.position;
  s.w = w;
  s.v = v;
  s.P.setZero();
  // Error-state order [a; dr; domega; dv]; the measurement's covariance is [dr; dtheta].
  s.P.block<3, 3>(0, 0) =
      m.covariance.block<3, 3>(3, 3) + Eigen::Matrix3d::Identity() * std::pow(config_.initial_angle_sigma, 2);
  s.P.block<3, 3>(3, 3) =
      m.covariance.block<3, 3>(0, 0) + Eigen::Matrix3d::Identity() * std::pow(config_.initial_position_sigma, 2);
  s.P.block<3, 3>(6, 6) = Eigen::Matrix3d::Identity() * std::pow(config_.initial_omega_sigma, 2);
  s.P.block<3, 3>(9, 9) = Eigen::Matrix3d::Identity() * std::pow(config_.initial_velocity_sigma, 2);
}

Result TargetEkf::initialize_from(const TargetPoseMeasurement& m, const Eigen::Vector3d& omega_T,
                                  const Eigen::Vector3d& velocity) noexcept {
  if (!valid_measurement(m) || !omega_T.allFinite() || !velocity.allFinite()) return Result::ErrorInvalidInput;
  State s;
  start_state(m, omega_T, velocity, s);
  TargetEstimate e;
  write(s, e);
  return initialize(e);
}

void TargetEkf::substep(State& s, double h) const noexcept {
  const Eigen::Vector3d& I = config_.principal_inertia;
  // Covariance first, with the Jacobian at the start of the substep.
  Matrix12d A = Matrix12d::Zero();
  A.block<3, 3>(0, 0) = -skew(s.w);
  A.block<3, 3>(0, 6).setIdentity();
  A.block<3, 3>(3, 9).setIdentity();
  A.block<3, 3>(6, 6) = euler_jacobian(I, s.w);
  const Matrix12d Ah = A * h;
  Matrix12d Phi = Matrix12d::Identity() + Ah;
  Phi.noalias() += 0.5 * Ah * Ah;
  Matrix12d P = Phi * s.P * Phi.transpose();
  // White acceleration noise on a double integrator per axis: [[h^3/3, h^2/2], [h^2/2, h]] q.
  const double qa = config_.angular_acceleration_psd, ql = config_.linear_acceleration_psd;
  const double h2 = h * h, h3 = h2 * h;
  for (int k = 0; k < 3; ++k) {
    P(0 + k, 0 + k) += qa * h3 / 3.0;
    P(0 + k, 6 + k) += qa * h2 / 2.0;
    P(6 + k, 0 + k) += qa * h2 / 2.0;
    P(6 + k, 6 + k) += qa * h;
    P(3 + k, 3 + k) += ql * h3 / 3.0;
    P(3 + k, 9 + k) += ql * h2 / 2.0;
    P(9 + k, 3 + k) += ql * h2 / 2.0;
    P(9 + k, 9 + k) += ql * h;
  }
  s.P = 0.5 * (P + P.transpose());
  // Mean: RK4 on (q, w) with dq/dt = q (x) [0; w] / 2 (body rate), renormalized.
  using V7 = Eigen::Matrix<double, 7, 1>;
  auto f = [&](const V7& y) {
    const Eigen::Quaterniond q(y[0], y[1], y[2], y[3]);
    const Eigen::Vector3d w = y.tail<3>();
    const Eigen::Quaterniond dq = q * Eigen::Quaterniond(0.0, w.x(), w.y(), w.z());
    V7 d;
    d << 0.5 * dq.w(), 0.5 * dq.x(), 0.5 * dq.y(), 0.5 * dq.z(), euler_rhs(I, w);
    return d;
  };
  V7 y;
  y << s.q.w(), s.q.x(), s.q.y(), s.q.z(), s.w;
  const V7 k1 = f(y), k2 = f(y + 0.5 * h * k1), k3 = f(y + 0.5 * h * k2), k4 = f(y + h * k3);
  y += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  s.q = Eigen::Quaterniond(y[0], y[1], y[2], y[3]).normalized();
  s.w = y.tail<3>();
  s.r += h * s.v;
  s.t += h;
}

void TargetEkf::propagate(State& s, double t) const noexcept {
  const double dt = t - s.t;
  if (dt <= 0.0) return;
  const int n = static_cast<int>(std::ceil(dt / config_.max_step - 1e-9));
  const double h = dt / std::max(n, 1);
  for (int k = 0; k < std::max(n, 1); ++k) substep(s, h);
  s.t = t;  // no drift of the clock from the substep sum
}

void TargetEkf::write(const State& s, TargetEstimate& out) noexcept {
  out.t = s.t;
  out.position = s.r;
  out.quaternion_wxyz << s.q.w(), s.q.x(), s.q.y(), s.q.z();
  out.omega_T = s.w;
  out.velocity = s.v;
  out.covariance = s.P;
}

Result TargetEkf::predict(double t, TargetEstimate& out) noexcept {
  if (!initialized_) return Result::ErrorNotInitialized;
  if (!std::isfinite(t) || t < output_.t - 1e-12) return Result::ErrorInvalidInput;
  propagate(output_, t);
  write(output_, out);
  return Result::Ok;
}

Result TargetEkf::update(const TargetPoseMeasurement& m, EkfUpdateInfo* info) noexcept {
  if (!initialized_) return Result::ErrorNotInitialized;
  if (!valid_measurement(m)) return Result::ErrorInvalidInput;
  if (m.t_capture > output_.t + 1e-9) return Result::ErrorInvalidInput;
  if (m.t_capture < base_.t - 1e-9) {
    ++rejected_stale_;
    return Result::RejectedStale;
  }
  work_ = base_;
  propagate(work_, m.t_capture);
  const Eigen::Quaterniond qm =
      Eigen::Quaterniond(m.quaternion_wxyz[0], m.quaternion_wxyz[1], m.quaternion_wxyz[2], m.quaternion_wxyz[3])
          .normalized();
  Vector6d nu;
  nu.head<3>() = m.position - work_.r;
  nu.tail<3>() = mrp4(work_.q.conjugate() * qm);
  // y = H x with H = [[0 I 0 0]; [I 0 0 0]]: pick the blocks instead of multiplying.
  Eigen::Matrix<double, 12, 6> PHt;
  PHt.leftCols<3>() = work_.P.middleCols<3>(3);
  PHt.rightCols<3>() = work_.P.leftCols<3>();
  Matrix6d S;
  S.topRows<3>() = PHt.middleRows<3>(3);
  S.bottomRows<3>() = PHt.topRows<3>();
  S += m.covariance;
  Eigen::LLT<Matrix6d> llt(S);
  if (llt.info() != Eigen::Success) return Result::ErrorNumerical;
  const Vector6d Sinv_nu = llt.solve(nu);
  const double d2 = nu.dot(Sinv_nu);
  if (info) {
    info->mahalanobis2 = d2;
    info->innovation = nu;
  }
  if (!(d2 <= gate_)) {
    if (config_.reinitialize_after > 0 && ++consecutive_rejections_ >= config_.reinitialize_after) {
      // Diverged (file comment): restart from this measurement, keeping the rates.
      const double t_out = output_.t;
      start_state(m, work_.w, work_.v, base_);
      output_ = base_;
      propagate(output_, t_out);
      consecutive_rejections_ = 0;
      ++reinitializations_;
      return Result::Reinitialized;
    }
    ++rejected_outliers_;
    return Result::RejectedOutlier;
  }
  consecutive_rejections_ = 0;
  // K = P H^T S^-1; Joseph form keeps P symmetric positive definite.
  const Eigen::Matrix<double, 12, 6> K = llt.solve(PHt.transpose()).transpose();
  const Vector12d dx = K * nu;
  Matrix12d IKH = Matrix12d::Identity();
  IKH.middleCols<3>(3) -= K.leftCols<3>();
  IKH.leftCols<3>() -= K.rightCols<3>();
  Matrix12d P = IKH * work_.P * IKH.transpose();
  P.noalias() += K * m.covariance * K.transpose();
  work_.P = 0.5 * (P + P.transpose());
  work_.q = (work_.q * quat_from_mrp4(dx.head<3>())).normalized();
  work_.r += dx.segment<3>(3);
  work_.w += dx.segment<3>(6);
  work_.v += dx.segment<3>(9);
  base_ = work_;
  ++applied_;
  // Re-predict the output from the new posterior to the control clock.
  const double t_out = output_.t;
  output_ = base_;
  propagate(output_, t_out);
  return Result::Ok;
}

void TargetEkf::estimate(TargetEstimate& out) const noexcept {
  write(output_, out);
}
void TargetEkf::posterior(TargetEstimate& out) const noexcept {
  write(base_, out);
}

Result target_pose_from_camera(const dynamics::SE3& H_IE, const dynamics::SE3& H_EG, const Matrix6d& cov_E,
                               const dynamics::SE3& H_TG, double t_capture, TargetPoseMeasurement& out) noexcept {
  if (!H_IE.R.allFinite() || !H_IE.p.allFinite() || !H_EG.R.allFinite() || !H_EG.p.allFinite() || !cov_E.allFinite() ||
      !std::isfinite(t_capture))
    return Result::ErrorInvalidInput;
  const dynamics::SE3 H_IG = H_IE * H_EG;
  const dynamics::SE3 H_GT = H_TG.inverse();
  const dynamics::SE3 H_IT = H_IG * H_GT;
  Matrix6d J = Matrix6d::Zero();
  J.block<3, 3>(0, 0) = H_IE.R;
  J.block<3, 3>(0, 3) = -skew(H_IG.R * H_GT.p) * H_IE.R;
  J.block<3, 3>(3, 3) = H_IT.R.transpose() * H_IE.R;
  out.t_capture = t_capture;
  out.position = H_IT.p;
  out.quaternion_wxyz = dynamics::quaternion_wxyz(H_IT.R);
  out.covariance = J * cov_E * J.transpose();
  out.covariance = 0.5 * (out.covariance + out.covariance.transpose()).eval();
  return Result::Ok;
}

void grasp_frame_from_estimate(const TargetEstimate& est, const dynamics::SE3& H_TG, dynamics::SE3& H_IG,
                               Vector6d& twist_I) noexcept {
  const Eigen::Quaterniond q(est.quaternion_wxyz[0], est.quaternion_wxyz[1], est.quaternion_wxyz[2],
                             est.quaternion_wxyz[3]);
  const dynamics::SE3 H_IT(q.normalized().toRotationMatrix(), est.position);
  H_IG = H_IT * H_TG;
  const Eigen::Vector3d w = H_IT.R * est.omega_T;
  twist_I.head<3>() = est.velocity + w.cross(Eigen::Vector3d(H_IG.p - H_IT.p));
  twist_I.tail<3>() = w;
}

}  // namespace tumblegrasp::control
