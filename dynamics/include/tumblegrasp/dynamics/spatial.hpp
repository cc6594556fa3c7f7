#pragma once
/// \file
/// Spatial algebra used by the free-floating algorithms.
///
/// Conventions (also in docs/design.md, "Conventions"):
/// - A pose `SE3 H_ab` is the pose of frame b in frame a: `p_a = H_ab.R * p_b + H_ab.p`.
/// - Twists and spatial motion vectors are `[v; w]`, linear part first.
/// - Internally the algorithms work with *spatial* vectors expressed in the inertial frame I and
///   taken about I's origin O (Featherstone's spatial vectors in world coordinates): a body's
///   spatial velocity is `[v_O; w]`, where `v_O` is the velocity of the body-fixed point that is
///   instantaneously at O. Public APIs convert to the velocity of a named point (`[v_p; w]`,
///   `v_p = v_O + w x p`) and say so.
/// - Spatial forces are `[f; n_O]`, force first, moment about O.
///
/// All functions are templated on the scalar so the planner can run them with automatic
/// differentiation scalars.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>

namespace tumblegrasp::dynamics {

template <typename S>
using Vector3 = Eigen::Matrix<S, 3, 1>;
template <typename S>
using Vector6 = Eigen::Matrix<S, 6, 1>;
template <typename S>
using Matrix3 = Eigen::Matrix<S, 3, 3>;
template <typename S>
using Matrix6 = Eigen::Matrix<S, 6, 6>;
template <typename S>
using VectorX = Eigen::Matrix<S, Eigen::Dynamic, 1>;
template <typename S>
using MatrixX = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;
template <typename S>
using Matrix6X = Eigen::Matrix<S, 6, Eigen::Dynamic>;

/// Skew-symmetric matrix: `skew(a) * b == a.cross(b)`.
template <typename S>
inline Matrix3<S> skew(const Vector3<S>& a) {
  Matrix3<S> m;
  m << S(0), -a.z(), a.y(), a.z(), S(0), -a.x(), -a.y(), a.x(), S(0);
  return m;
}

/// Rotation by `angle` (rad) about the unit axis `axis` (Rodrigues' formula; AD friendly).
template <typename S>
inline Matrix3<S> axis_angle(const Vector3<S>& axis, const S& angle) {
  using std::cos;
  using std::sin;
  const Matrix3<S> K = skew<S>(axis);
  return Matrix3<S>::Identity() + sin(angle) * K + (S(1) - cos(angle)) * (K * K);
}

/// Rigid transform (pose). `H_ab` maps coordinates in b to coordinates in a.
template <typename S>
struct SE3Tpl {
  Matrix3<S> R = Matrix3<S>::Identity();  ///< rotation of b in a
  Vector3<S> p = Vector3<S>::Zero();      ///< position of b's origin in a (m)

  SE3Tpl() = default;
  SE3Tpl(const Matrix3<S>& rotation, const Vector3<S>& translation) : R(rotation), p(translation) {}

  static SE3Tpl Identity() { return SE3Tpl(); }

  /// Composition: `H_ac = H_ab * H_bc`.
  SE3Tpl operator*(const SE3Tpl& other) const { return SE3Tpl(R * other.R, R * other.p + p); }
  /// Point transform: coordinates in a of a point given in b.
  Vector3<S> act(const Vector3<S>& point_b) const { return R * point_b + p; }
  /// Inverse: `H_ba = H_ab.inverse()`.
  SE3Tpl inverse() const { return SE3Tpl(R.transpose(), -(R.transpose() * p)); }

  template <typename T>
  SE3Tpl<T> cast() const {
    return SE3Tpl<T>(R.template cast<T>(), p.template cast<T>());
  }
};

using SE3 = SE3Tpl<double>;

/// Pose from a position and a Hamilton quaternion given as `[w, x, y, z]` (normalized here).
inline SE3 se3_from_position_quaternion_wxyz(const Eigen::Vector3d& position, const Eigen::Vector4d& quaternion_wxyz) {
  Eigen::Quaterniond q(quaternion_wxyz[0], quaternion_wxyz[1], quaternion_wxyz[2], quaternion_wxyz[3]);
  q.normalize();
  return SE3(q.toRotationMatrix(), position);
}

/// Hamilton quaternion `[w, x, y, z]` of a rotation matrix, with w >= 0.
inline Eigen::Vector4d quaternion_wxyz(const Eigen::Matrix3d& R) {
  Eigen::Quaterniond q(R);
  q.normalize();
  if (q.w() < 0) q.coeffs() *= -1.0;
  return {q.w(), q.x(), q.y(), q.z()};
}

/// Spatial motion cross product `a x b` for motion vectors `[v; w]`.
template <typename S, typename A, typename B>
inline Vector6<S> cross_motion(const Eigen::MatrixBase<A>& a, const Eigen::MatrixBase<B>& b) {
  Vector6<S> r;
  const Vector3<S> va = a.template head<3>(), wa = a.template tail<3>();
  const Vector3<S> vb = b.template head<3>(), wb = b.template tail<3>();
  r.template head<3>() = wa.cross(vb) + va.cross(wb);
  r.template tail<3>() = wa.cross(wb);
  return r;
}

/// Spatial force cross product `a x* f` for a motion `a = [v; w]` and a force `f = [f; n]`.
template <typename S, typename A, typename F>
inline Vector6<S> cross_force(const Eigen::MatrixBase<A>& a, const Eigen::MatrixBase<F>& f) {
  Vector6<S> r;
  const Vector3<S> va = a.template head<3>(), wa = a.template tail<3>();
  const Vector3<S> ff = f.template head<3>(), nf = f.template tail<3>();
  r.template head<3>() = wa.cross(ff);
  r.template tail<3>() = wa.cross(nf) + va.cross(ff);
  return r;
}

/// Spatial inertia of a rigid body (or of a composite of bodies) about I's origin O, in I
/// coordinates, stored as its ten parameters: mass m, first moment h = m c (c = CoM in I), and the
/// rotational inertia I_O about O. As a 6x6 matrix acting on `[v_O; w]`:
/// `[[m 1, -[h]x], [[h]x, I_O]]`.
template <typename S>
struct SpatialInertiaTpl {
  S m = S(0);
  Vector3<S> h = Vector3<S>::Zero();
  Matrix3<S> I_O = Matrix3<S>::Zero();

  void set_zero() {
    m = S(0);
    h.setZero();
    I_O.setZero();
  }

  /// From mass, CoM `c` (in I) and the rotational inertia about the CoM `Ic` (in I axes).
  static SpatialInertiaTpl from_com(const S& mass, const Vector3<S>& c, const Matrix3<S>& Ic) {
    SpatialInertiaTpl si;
    si.m = mass;
    si.h = mass * c;
    si.I_O = Ic + mass * (c.dot(c) * Matrix3<S>::Identity() - c * c.transpose());
    return si;
  }

  SpatialInertiaTpl& operator+=(const SpatialInertiaTpl& o) {
    m += o.m;
    h += o.h;
    I_O += o.I_O;
    return *this;
  }

  /// Spatial momentum `[m v_O + w x h; h x v_O + I_O w]` of a motion `V = [v_O; w]`.
  template <typename D>
  Vector6<S> operator*(const Eigen::MatrixBase<D>& V) const {
    const Vector3<S> v = V.template head<3>(), w = V.template tail<3>();
    Vector6<S> f;
    f.template head<3>() = m * v + w.cross(h);
    f.template tail<3>() = h.cross(v) + I_O * w;
    return f;
  }

  Matrix6<S> matrix() const {
    Matrix6<S> M;
    M.template topLeftCorner<3, 3>() = m * Matrix3<S>::Identity();
    M.template topRightCorner<3, 3>() = -skew<S>(h);
    M.template bottomLeftCorner<3, 3>() = skew<S>(h);
    M.template bottomRightCorner<3, 3>() = I_O;
    return M;
  }
};

}  // namespace tumblegrasp::dynamics
