#pragma once
// SO(3) helpers for the quaternion Hermite interpolation. Private; allocation-free (fixed-size Eigen).

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cmath>

namespace tumblegrasp::synthesizer::so3 {

inline Eigen::Matrix3d hat(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return m;
}

// Rotation vector of a unit quaternion, angle in [0, pi] (the sign of q is irrelevant).
inline Eigen::Vector3d log(const Eigen::Quaterniond& q_in) {
  Eigen::Quaterniond q = q_in;
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();
  const double s = q.vec().norm();
  const double angle = 2.0 * std::atan2(s, q.w());
  // angle / sin(angle/2) -> 2 for small angles; the series keeps full precision there.
  const double k = (s < 1e-8) ? 2.0 / q.w() * (1.0 + s * s / (3.0 * q.w() * q.w())) : angle / s;
  return k * q.vec();
}

inline Eigen::Quaterniond exp(const Eigen::Vector3d& phi) {
  const double a = phi.norm();
  const double half = 0.5 * a;
  const double k = (a < 1e-8) ? 0.5 - a * a / 48.0 : std::sin(half) / a;
  Eigen::Quaterniond q;
  q.w() = std::cos(half);
  q.vec() = k * phi;
  return q;
}

// Left Jacobian: d Exp(phi) = [J_l(phi) dphi]x Exp(phi).
inline Eigen::Matrix3d left_jacobian(const Eigen::Vector3d& phi) {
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
  return Eigen::Matrix3d::Identity() + c1 * P + c2 * P * P;
}

inline Eigen::Matrix3d left_jacobian_inverse(const Eigen::Vector3d& phi) {
  const double a2 = phi.squaredNorm();
  const double a = std::sqrt(a2);
  double c;  // 1/a^2 - (1 + cos a) / (2 a sin a)
  if (a < 1e-4) {
    c = 1.0 / 12.0 + a2 / 720.0;
  } else {
    c = 1.0 / a2 - (1.0 + std::cos(a)) / (2.0 * a * std::sin(a));
  }
  const Eigen::Matrix3d P = hat(phi);
  return Eigen::Matrix3d::Identity() - 0.5 * P + c * P * P;
}

}  // namespace tumblegrasp::synthesizer::so3
