#pragma once
/// \file
/// The free-floating arm's joint-space dynamics as the controllers use them (Eq. 25 with the
/// momentum kept): given the measured base pose, joint state and total momentum L,
///   tau = M_hat(q) qdd + h_tilde(q, qd, L),
///   h_tilde = n_m - (M_b^-1 M_bm)^T n_b,   n = C(q, nu) nu,
///   nu = [M_b^-1 (L - M_bm qd); qd]        (Eq. 32),
/// which is the exact inverse dynamics of the joints when the base is free (base rows of Eq. 1 zero).
///
/// All of it comes from the evaluation core (dynamics/free_floating.hpp), which works in the base
/// frame B with the base at the identity: the momentum is rotated into B before, the base twist,
/// the frame's pose, twist and J_g are rotated back into I after (R_IB of the measured base pose).
/// M_hat and h_tilde are joint-space quantities and need no rotation; h_tilde is the core's joint
/// torque of the free-floating motion at qdd = 0 with the measured momentum.
#include <Eigen/Core>

#include "tumblegrasp/dynamics/free_floating.hpp"

namespace tumblegrasp::control {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

/// The measured state every controller reads. Sized with make_measured_state().
struct MeasuredState {
  dynamics::SE3 H_IB;                    ///< base pose in I (star tracker + navigation)
  Eigen::VectorXd q;                     ///< joint positions (rad), n
  Eigen::VectorXd qd;                    ///< joint velocities (rad/s), n
  Vector6d momentum = Vector6d::Zero();  ///< total momentum [p; L about B's origin] in I
                                         ///< (dynamics::momentum's convention); zero before the grasp
};
MeasuredState make_measured_state(int num_joints);

/// Workspace and results of free_floating_terms, sized from one Model (construction allocates,
/// nothing after it).
struct FreeFloatingTerms {
  explicit FreeFloatingTerms(const dynamics::Model& model);

  dynamics::FreeFloatingData core;    ///< the evaluation core (in B, base at the identity)
  dynamics::FrameMotion frame;        ///< the frame's motion in B (frame.twist_qd = J_g in B)
  Eigen::VectorXd nu;                 ///< [v_b; w_b; qd] (6+n): v_b of B's origin and w_b in I (Eq. 32)
  Eigen::VectorXd h;                  ///< h_tilde (n, N m)
  dynamics::Matrix6X<double> J_g;     ///< generalized Jacobian of the frame (6 x n, Eq. 26): its twist in I
                                      ///< per unit joint rate at zero momentum
  dynamics::SE3 H_IF;                 ///< the frame's pose in I
  Vector6d twist = Vector6d::Zero();  ///< the frame's twist [v of its origin; w] in I at the measured momentum
  Eigen::VectorXd zero;               ///< n zeros: the qdd of h_tilde

  /// Generalized inertia M_m - M_bm^T M_b^-1 M_bm (n x n, Eq. 25).
  const Eigen::MatrixXd& M_hat() const noexcept { return core.M_hat; }
};

/// Evaluates the core at `s` (kinematics, velocity with the momentum in B, torque at qdd = 0, and
/// frame `frame_id` with its J_g) and fills `t` in I. With frame_id < 0 only nu, h and M_hat (no
/// frame: t.frame, t.J_g, t.H_IF and t.twist are left as they were). Allocation-free.
void free_floating_terms(const dynamics::Model& model, int frame_id, const MeasuredState& s,
                         FreeFloatingTerms& t) noexcept;

bool all_finite(const MeasuredState& s, int num_joints) noexcept;

/// Clamps each joint torque to [-tau_max, tau_max] (N m); returns whether any was clamped.
bool saturate_torques(const Eigen::VectorXd& tau_max, Eigen::VectorXd& tau) noexcept;

}  // namespace tumblegrasp::control
