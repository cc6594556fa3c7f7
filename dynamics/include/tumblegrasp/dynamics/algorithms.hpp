#pragma once
/// \file
/// Free-floating kinematics and dynamics, zero gravity. Free functions `f(const Model&, Data&, ...)`
/// that write into Data and allocate nothing (see tests/dynamics/test_no_allocation.cpp).
///
/// Call order: `forward_kinematics` first (it fixes the configuration), then any of the others.
/// `generalized_jacobian` and `base_twist_from_momentum` also need `crba`.
///
/// Coordinates (see model.hpp): nu = [v_b; w_b; qd], v_b the velocity of B's origin in I, w_b the
/// base angular velocity in I. The mass matrix is therefore
///   M = [[M_b, M_bm], [M_bm^T, M_m]]   (Eq. 1)
/// with M_b the 6x6 locked inertia of the whole system about B's origin (axes of I).

#include <cassert>
#include <type_traits>

#include "tumblegrasp/dynamics/data.hpp"

namespace tumblegrasp::dynamics {

/// Vector argument of the algorithms; a non-deduced context, so the scalar comes from the Model.
template <typename S>
using ConstVectorRef = const std::type_identity_t<Eigen::Ref<const VectorX<S>>>&;

/// Poses of all bodies and frames, the joints' spatial axes, and the bodies' spatial inertias, for
/// the base pose `H_IB` and joint positions `q` (n, rad or m).
template <typename S>
void forward_kinematics(const ModelTpl<S>& model, DataTpl<S>& data, const SE3Tpl<S>& H_IB, ConstVectorRef<S> q) {
  assert(q.size() == model.n_joints);
  data.H_base = H_IB;
  data.body_pose[0] = H_IB;
  for (int i = 1; i < model.n_bodies; ++i) {
    const int j = i - 1;
    const SE3Tpl<S>& X = model.joint_placement[j];
    const Vector3<S>& axis = model.joint_axis[j];
    SE3Tpl<S> H_parent_i;
    if (model.joint_type[j] == JointType::Revolute) {
      H_parent_i = SE3Tpl<S>(X.R * axis_angle<S>(axis, q[j]), X.p);
    } else {
      H_parent_i = SE3Tpl<S>(X.R, X.p + X.R * (axis * q[j]));
    }
    data.body_pose[i] = data.body_pose[model.parent[i]] * H_parent_i;
    const Vector3<S> a = data.body_pose[i].R * axis;
    if (model.joint_type[j] == JointType::Revolute) {
      data.joint_motion.col(j).template head<3>() = data.body_pose[i].p.cross(a);
      data.joint_motion.col(j).template tail<3>() = a;
    } else {
      data.joint_motion.col(j).template head<3>() = a;
      data.joint_motion.col(j).template tail<3>().setZero();
    }
  }
  for (int i = 0; i < model.n_bodies; ++i) {
    const auto& b = model.bodies[i];
    const auto& H = data.body_pose[i];
    data.inertia[i] = SpatialInertiaTpl<S>::from_com(b.mass, H.act(b.com), H.R * b.inertia * H.R.transpose());
  }
  for (size_t k = 0; k < model.frames.size(); ++k)
    data.frame_pose[k] = data.body_pose[model.frames[k].body] * model.frames[k].placement;
}

namespace detail {
/// Base generalized force from a spatial force about O: [f; n_O - p_b x f].
template <typename S>
inline Vector6<S> base_force(const Vector3<S>& p_b, const Vector6<S>& F) {
  Vector6<S> r;
  r.template head<3>() = F.template head<3>();
  r.template tail<3>() = F.template tail<3>() - p_b.cross(F.template head<3>());
  return r;
}
/// Spatial motion of the base from its generalized velocity [v_b; w_b]: [v_b + p_b x w_b; w_b].
template <typename S, typename D>
inline Vector6<S> base_motion(const Vector3<S>& p_b, const Eigen::MatrixBase<D>& nu_b) {
  Vector6<S> r;
  r.template tail<3>() = nu_b.template tail<3>();
  r.template head<3>() = nu_b.template head<3>() + p_b.cross(Vector3<S>(nu_b.template tail<3>()));
  return r;
}
}  // namespace detail

/// Mass matrix by the composite-rigid-body algorithm into `data.M` ((6+n) x (6+n), symmetric,
/// both triangles filled). Needs `forward_kinematics`.
template <typename S>
void crba(const ModelTpl<S>& model, DataTpl<S>& data) {
  for (int i = 0; i < model.n_bodies; ++i) data.composite[i] = data.inertia[i];
  for (int i = model.n_bodies - 1; i >= 1; --i) data.composite[model.parent[i]] += data.composite[i];

  const Vector3<S>& p_b = data.H_base.p;
  for (int k = 0; k < 6; ++k) {
    Vector6<S> e = Vector6<S>::Zero();
    e[k] = S(1);
    const Vector6<S> col = detail::base_motion<S>(p_b, e);
    data.M.template block<6, 1>(0, k) = detail::base_force<S>(p_b, data.composite[0] * col);
  }
  for (int i = 1; i < model.n_bodies; ++i) {
    const int j = i - 1;
    const Vector6<S> F = data.composite[i] * data.joint_motion.col(j);
    data.M(6 + j, 6 + j) = data.joint_motion.col(j).dot(F);
    for (int k = model.parent[i]; k > 0; k = model.parent[k]) {
      const S m = data.joint_motion.col(k - 1).dot(F);
      data.M(6 + k - 1, 6 + j) = m;
      data.M(6 + j, 6 + k - 1) = m;
    }
    const Vector6<S> fb = detail::base_force<S>(p_b, F);
    data.M.template block<6, 1>(0, 6 + j) = fb;
    data.M.template block<1, 6>(6 + j, 0) = fb.transpose();
  }
}

/// Spatial velocities of all bodies for the generalized velocity `nu` into `data.velocity`.
template <typename S>
void body_velocities(const ModelTpl<S>& model, DataTpl<S>& data, ConstVectorRef<S> nu) {
  assert(nu.size() == model.nv());
  data.velocity[0] = detail::base_motion<S>(data.H_base.p, nu.template head<6>());
  for (int i = 1; i < model.n_bodies; ++i)
    data.velocity[i] = data.velocity[model.parent[i]] + data.joint_motion.col(i - 1) * nu[6 + i - 1];
}

/// Inverse dynamics (recursive Newton-Euler, zero gravity): the generalized forces
/// `data.tau` (6+n) = M(q) nudot + C(q, nu) nu for generalized velocity `nu` and acceleration
/// `nudot` (both 6+n; base part [dv_b/dt; dw_b/dt] in I). `tau`'s base part is the wrench that
/// would have to act on B ([f; moment about B's origin] in I); it is zero for free-floating motion.
template <typename S>
void rnea(const ModelTpl<S>& model, DataTpl<S>& data, ConstVectorRef<S> nu, ConstVectorRef<S> nudot) {
  assert(nudot.size() == model.nv());
  body_velocities(model, data, nu);
  const Vector3<S>& p_b = data.H_base.p;
  {
    Vector6<S> a0 = detail::base_motion<S>(p_b, nudot.template head<6>());
    a0.template head<3>() += Vector3<S>(nu.template head<3>()).cross(Vector3<S>(nu.template segment<3>(3)));
    data.acceleration[0] = a0;
  }
  for (int i = 1; i < model.n_bodies; ++i) {
    const int j = i - 1;
    const auto Sj = data.joint_motion.col(j);
    data.acceleration[i] =
        data.acceleration[model.parent[i]] + Sj * nudot[6 + j] + cross_motion<S>(data.velocity[i], Sj) * nu[6 + j];
  }
  for (int i = 0; i < model.n_bodies; ++i) {
    const Vector6<S> h = data.inertia[i] * data.velocity[i];
    data.force[i] = data.inertia[i] * data.acceleration[i] + cross_force<S>(data.velocity[i], h);
  }
  for (int i = model.n_bodies - 1; i >= 1; --i) {
    data.tau[6 + i - 1] = data.joint_motion.col(i - 1).dot(data.force[i]);
    data.force[model.parent[i]] += data.force[i];
  }
  data.tau.template head<6>() = detail::base_force<S>(p_b, data.force[0]);
}

/// Coriolis and centrifugal terms C(q, nu) nu (zero gravity) into `data.nle` (6+n).
template <typename S>
void nonlinear_effects(const ModelTpl<S>& model, DataTpl<S>& data, ConstVectorRef<S> nu) {
  data.ddq.setZero();  // used as the zero acceleration; overwritten by forward_dynamics
  rnea(model, data, nu, data.ddq);
  data.nle = data.tau;
}

/// Forward dynamics of the free-floating system: `data.ddq` = M^-1 (tau - C nu) for generalized
/// forces `tau` (6+n; base part is an external wrench on B, zero for free floating).
/// Runs crba and nonlinear_effects; needs `forward_kinematics`.
template <typename S>
void forward_dynamics(const ModelTpl<S>& model, DataTpl<S>& data, ConstVectorRef<S> nu, ConstVectorRef<S> tau) {
  crba(model, data);
  nonlinear_effects(model, data, nu);
  data.ddq = tau - data.nle;
  data.M_llt.compute(data.M);
  data.M_llt.solveInPlace(data.ddq);
}

/// Total momentum for the generalized velocity `nu` into `data.momentum` = [p; L_b]: linear
/// momentum and angular momentum about B's origin, in I. Equals the first 6 rows of M nu (Eq. 32),
/// computed here independently as the sum of the bodies' momenta.
template <typename S>
void momentum(const ModelTpl<S>& model, DataTpl<S>& data, ConstVectorRef<S> nu) {
  body_velocities(model, data, nu);
  Vector6<S> h = Vector6<S>::Zero();
  for (int i = 0; i < model.n_bodies; ++i) h += data.inertia[i] * data.velocity[i];
  data.momentum = detail::base_force<S>(data.H_base.p, h);
}

/// Total mass (`data.mass`, kg) and centre of mass (`data.com`, m in I). Needs forward_kinematics.
template <typename S>
void center_of_mass(const ModelTpl<S>& model, DataTpl<S>& data) {
  data.mass = S(0);
  Vector3<S> h = Vector3<S>::Zero();
  for (int i = 0; i < model.n_bodies; ++i) {
    data.mass += data.inertia[i].m;
    h += data.inertia[i].h;
  }
  data.com = h / data.mass;
}

/// Kinetic energy (J) as the sum over bodies of V^T I V / 2 (independent of crba).
template <typename S>
S kinetic_energy(const ModelTpl<S>& model, DataTpl<S>& data, ConstVectorRef<S> nu) {
  body_velocities(model, data, nu);
  S T(0);
  for (int i = 0; i < model.n_bodies; ++i) T += S(0.5) * data.velocity[i].dot(data.inertia[i] * data.velocity[i]);
  return T;
}

/// Geometric Jacobian of frame `frame_id` into `data.J` (6 x (6+n)): the frame's twist
/// [velocity of its origin; angular velocity], both in I, per unit generalized velocity.
/// The columns 6.. are the fixed-base (base at rest) Jacobian.
template <typename S>
void frame_jacobian(const ModelTpl<S>& model, DataTpl<S>& data, int frame_id) {
  const Vector3<S>& p_f = data.frame_pose[frame_id].p;
  data.J.setZero();
  data.J.template block<3, 3>(0, 0).setIdentity();
  data.J.template block<3, 3>(0, 3) = -skew<S>(Vector3<S>(p_f - data.H_base.p));
  data.J.template block<3, 3>(3, 3).setIdentity();
  for (int k = model.frames[frame_id].body; k > 0; k = model.parent[k]) {
    const auto Sk = data.joint_motion.col(k - 1);
    const Vector3<S> w = Sk.template tail<3>();
    data.J.template block<3, 1>(0, 6 + k - 1) = Sk.template head<3>() + w.cross(p_f);
    data.J.template block<3, 1>(3, 6 + k - 1) = w;
  }
}

/// Generalized inertia `data.M_hat` = M_m - M_bm^T M_b^-1 M_bm (n x n, Eq. 25) and generalized
/// Jacobian `data.J_g` (6 x n): the twist [v; w] in I of frame `frame_id` per unit joint rate when
/// the base moves so that the total momentum stays zero. Also fills `data.J` (frame_jacobian) and
/// `data.Mb_inv_Mbm`. Needs forward_kinematics and crba.
template <typename S>
void generalized_jacobian(const ModelTpl<S>& model, DataTpl<S>& data, int frame_id) {
  const int n = model.n_joints;
  frame_jacobian(model, data, frame_id);
  data.Mb_llt.compute(data.M.template topLeftCorner<6, 6>());
  for (int c = 0; c < n; ++c)
    data.Mb_inv_Mbm.col(c) = data.Mb_llt.solve(Vector6<S>(data.M.template block<6, 1>(0, 6 + c)));
  data.M_hat = data.M.bottomRightCorner(n, n);
  data.M_hat.noalias() -= data.M.block(0, 6, 6, n).transpose().lazyProduct(data.Mb_inv_Mbm);
  data.J_g = data.J.rightCols(n);
  data.J_g.noalias() -= data.J.template leftCols<6>().lazyProduct(data.Mb_inv_Mbm);
}

/// Dynamically consistent pseudo-inverse of J_g: `data.J_g_pinv` (n x 6)
/// = M_hat^-1 J_g^T (J_g M_hat^-1 J_g^T)^-1, and `data.Lambda` = (J_g M_hat^-1 J_g^T)^-1 (Eq. 26).
/// Needs generalized_jacobian. Assumes J_g has full row rank (away from singularities).
template <typename S>
void dynamically_consistent_pinv(const ModelTpl<S>& model, DataTpl<S>& data) {
  (void)model;
  data.M_hat_llt.compute(data.M_hat);
  data.J_g_pinv = data.J_g.transpose();
  for (int r = 0; r < 6; ++r) data.M_hat_llt.solveInPlace(data.J_g_pinv.col(r));
  const Matrix6<S> Lambda_inv = data.J_g.lazyProduct(data.J_g_pinv);
  Eigen::LLT<Matrix6<S>> llt(Lambda_inv);
  data.Lambda = llt.solve(Matrix6<S>::Identity());
  const Eigen::Matrix<S, Eigen::Dynamic, 6>& Y = data.J_g_pinv;
  for (int r = 0; r < model.n_joints; ++r) {
    const Eigen::Matrix<S, 1, 6> row = Y.row(r) * data.Lambda;
    data.J_g_pinv.row(r) = row;
  }
}

/// Base twist [v_b; w_b] in I from the total momentum `L` = [p; L_b] (as in data.momentum) and the
/// joint rates `qd` (Eq. 32): M_b^-1 (L - M_bm qd). Needs forward_kinematics and crba.
template <typename S>
void base_twist_from_momentum(const ModelTpl<S>& model, DataTpl<S>& data, const std::type_identity_t<Vector6<S>>& L,
                              ConstVectorRef<S> qd, Vector6<S>& base_twist) {
  data.Mb_llt.compute(data.M.template topLeftCorner<6, 6>());
  Vector6<S> rhs = L;
  rhs.noalias() -= data.M.block(0, 6, 6, model.n_joints).lazyProduct(qd);
  base_twist = data.Mb_llt.solve(rhs);
}

}  // namespace tumblegrasp::dynamics
