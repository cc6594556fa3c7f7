#pragma once
/// \file
/// The project's one SO(3) module: hat, Exp and Log (rotation matrices and unit quaternions), and the
/// left and right Jacobians with their inverses. Header-only, fixed-size Eigen, allocation-free and
/// noexcept, so the real-time synthesizer uses it as the planner does.
///
/// Conventions: Exp(phi) is the rotation by |phi| rad about phi / |phi|. The right Jacobian J_r
/// satisfies Exp(phi + d) ~ Exp(phi) Exp(J_r(phi) d), the left one Exp(phi + d) ~ Exp(J_l(phi) d)
/// Exp(phi); J_l(phi) = J_r(-phi) = J_r(phi)^T. Small angles use series that keep full precision.

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cmath>

namespace tumblegrasp::so3 {

/// Skew-symmetric matrix: hat(a) * b == a.cross(b).
inline Eigen::Matrix3d hat(const Eigen::Vector3d& v) noexcept {
  Eigen::Matrix3d m;
  m << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return m;
}

/// Exp as a rotation matrix (Rodrigues).
inline Eigen::Matrix3d exp(const Eigen::Vector3d& phi) noexcept {
  const double a2 = phi.squaredNorm();
  const double a = std::sqrt(a2);
  double s, c;  // sin(a)/a, (1 - cos a)/a^2
  if (a < 1e-4) {
    s = 1.0 - a2 / 6.0;
    c = 0.5 - a2 / 24.0;
  } else {
    s = std::sin(a) / a;
    c = (1.0 - std::cos(a)) / a2;
  }
  const Eigen::Matrix3d P = hat(phi);
  return Eigen::Matrix3d::Identity() + s * P + c * P * P;
}

/// Exp as a unit quaternion.
inline Eigen::Quaterniond exp_quaternion(const Eigen::Vector3d& phi) noexcept {
  const double a = phi.norm();
  const double half = 0.5 * a;
  const double k = (a < 1e-8) ? 0.5 - a * a / 48.0 : std::sin(half) / a;
  Eigen::Quaterniond q;
  q.w() = std::cos(half);
  q.vec() = k * phi;
  return q;
}

/// Log of a unit quaternion: the rotation vector, angle in [0, pi] (the sign of q is irrelevant).
inline Eigen::Vector3d log(const Eigen::Quaterniond& q_in) noexcept {
  Eigen::Quaterniond q = q_in;
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();
  const double s = q.vec().norm();
  const double angle = 2.0 * std::atan2(s, q.w());
  // angle / sin(angle/2) -> 2 for small angles; the series keeps full precision there.
  const double k = (s < 1e-8) ? 2.0 / q.w() * (1.0 + s * s / (3.0 * q.w() * q.w())) : angle / s;
  return k * q.vec();
}

/// Log of a rotation matrix (through its quaternion, accurate for small angles).
inline Eigen::Vector3d log(const Eigen::Matrix3d& R) noexcept {
  Eigen::Quaterniond q(R);
  q.normalize();
  return log(q);
}

/// Right Jacobian J_r(phi).
inline Eigen::Matrix3d right_jacobian(const Eigen::Vector3d& phi) noexcept {
  const double a2 = phi.squaredNorm();
  const double a = std::sqrt(a2);
  double c1, c2;  // (1 - cos a)/a^2, (a - sin a)/a^3
  if (a < 1e-4) {
    c1 = 0.5 - a2 / 24.0;
    c2 = 1.0 / 6.0 - a2 / 120.0;
  } else {
    c1 = (1.0 - std::cos(a)) / a2;
    c2 = (a - std::sin(a)) / (a2 * a);
  }
  const Eigen::Matrix3d P = hat(phi);
  return Eigen::Matrix3d::Identity() - c1 * P + c2 * P * P;
}

/// Inverse of the right Jacobian: d/dt Exp(theta) = Exp(theta) [J_r(theta) dtheta/dt]x, so
/// dtheta/dt = J_r(theta)^-1 w for a body rate w.
inline Eigen::Matrix3d right_jacobian_inverse(const Eigen::Vector3d& phi) noexcept {
  const double a2 = phi.squaredNorm();
  const double a = std::sqrt(a2);
  // 1/a^2 - (1 + cos a) / (2 a sin a)
  const double c = (a < 1e-4) ? 1.0 / 12.0 + a2 / 720.0 : 1.0 / a2 - (1.0 + std::cos(a)) / (2.0 * a * std::sin(a));
  const Eigen::Matrix3d P = hat(phi);
  return Eigen::Matrix3d::Identity() + 0.5 * P + c * P * P;
}

/// Left Jacobian J_l(phi) = J_r(-phi).
inline Eigen::Matrix3d left_jacobian(const Eigen::Vector3d& phi) noexcept {
  return right_jacobian(-phi);
}

/// Inverse of the left Jacobian.
inline Eigen::Matrix3d left_jacobian_inverse(const Eigen::Vector3d& phi) noexcept {
  return right_jacobian_inverse(-phi);
}

}  // namespace tumblegrasp::so3
