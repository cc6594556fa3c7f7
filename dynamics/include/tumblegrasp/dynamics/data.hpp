#pragma once
/// \file
/// Workspace of the algorithms: every buffer, sized once from a Model. One Data per worker; the
/// algorithms allocate nothing after construction.

#include <Eigen/Cholesky>
#include <vector>

#include "tumblegrasp/dynamics/model.hpp"

namespace tumblegrasp::dynamics {

template <typename S>
struct DataTpl {
  using SE3 = SE3Tpl<S>;
  using SpatialInertia = SpatialInertiaTpl<S>;

  // --- forward_kinematics
  SE3 H_base;                           ///< H_IB used by the last forward_kinematics call
  std::vector<SE3> body_pose;           ///< H_I(body i), per body
  std::vector<SE3> frame_pose;          ///< H_I(frame k), per frame
  Matrix6X<S> joint_motion;             ///< 6 x n: joint j's spatial axis S_j in I (about O)
  std::vector<SpatialInertia> inertia;  ///< per body, spatial inertia in I about O

  // --- crba
  std::vector<SpatialInertia> composite;  ///< composite (subtree) inertias, in I about O
  MatrixX<S> M;                           ///< (6+n) x (6+n) mass matrix, both triangles filled

  // --- rnea / nonlinear_effects / forward_dynamics
  std::vector<Vector6<S>> velocity;      ///< spatial velocity per body, [v_O; w] in I
  std::vector<Vector6<S>> acceleration;  ///< spatial acceleration per body
  std::vector<Vector6<S>> force;         ///< spatial force per body / subtree, [f; n_O] in I
  VectorX<S> tau;                        ///< (6+n) generalized forces from rnea
  VectorX<S> nle;                        ///< (6+n) C(q, nu) nu from nonlinear_effects
  VectorX<S> ddq;                        ///< (6+n) generalized accelerations from forward_dynamics
  Eigen::LLT<MatrixX<S>> M_llt;

  // --- momentum / com
  Vector6<S> momentum = Vector6<S>::Zero();  ///< [p; L_b]: linear momentum and angular momentum
                                             ///< about B's origin, in I (Eq. 32's left side)
  Vector3<S> com = Vector3<S>::Zero();       ///< system CoM in I (m)
  S mass = S(0);                             ///< total mass (kg)

  // --- frame_jacobian / generalized_jacobian
  Matrix6X<S> J;                  ///< 6 x (6+n) frame Jacobian: [v_frame_origin; w] in I per unit nu
  Eigen::LLT<Matrix6<S>> Mb_llt;  ///< factor of M_b
  Matrix6X<S> Mb_inv_Mbm;         ///< 6 x n: M_b^-1 M_bm
  MatrixX<S> M_hat;               ///< n x n generalized inertia M_m - M_bm^T M_b^-1 M_bm (Eq. 25)
  Matrix6X<S> J_g;                ///< 6 x n generalized Jacobian (zero momentum), EE twist in I
  Eigen::LLT<MatrixX<S>> M_hat_llt;
  Matrix6<S> Lambda;                             ///< 6x6 operational-space inertia (J_g M_hat^-1 J_g^T)^-1 (Eq. 26)
  Matrix6X<S> M_hat_inv_JgT_T;                   ///< scratch: (M_hat^-1 J_g^T)^T, 6 x n
  Eigen::Matrix<S, Eigen::Dynamic, 6> J_g_pinv;  ///< n x 6 dynamically consistent pseudo-inverse

  explicit DataTpl(const ModelTpl<S>& model)
      : body_pose(model.n_bodies),
        frame_pose(model.frames.size()),
        joint_motion(6, model.n_joints),
        inertia(model.n_bodies),
        composite(model.n_bodies),
        M(model.nv(), model.nv()),
        velocity(model.n_bodies),
        acceleration(model.n_bodies),
        force(model.n_bodies),
        tau(model.nv()),
        nle(model.nv()),
        ddq(model.nv()),
        M_llt(model.nv()),
        J(6, model.nv()),
        Mb_inv_Mbm(6, model.n_joints),
        M_hat(model.n_joints, model.n_joints),
        J_g(6, model.n_joints),
        M_hat_llt(model.n_joints),
        M_hat_inv_JgT_T(6, model.n_joints),
        J_g_pinv(model.n_joints, 6) {
    M.setZero();
    J.setZero();
    joint_motion.setZero();
    tau.setZero();
    nle.setZero();
    ddq.setZero();
  }
};

using Data = DataTpl<double>;

}  // namespace tumblegrasp::dynamics
