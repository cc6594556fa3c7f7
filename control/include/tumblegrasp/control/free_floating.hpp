#pragma once
/// \file
/// The free-floating arm's joint-space dynamics as the controllers use them (Eq. 25 with the
/// momentum kept): given the measured base pose, joint state and total momentum L,
///   tau = M_hat(q) qdd + h_tilde(q, qd, L),
///   h_tilde = n_m - (M_b^-1 M_bm)^T n_b,   n = C(q, nu) nu (dynamics::nonlinear_effects),
///   nu = [M_b^-1 (L - M_bm qd); qd]        (Eq. 32),
/// which is the exact inverse dynamics of the joints when the base is free (base rows of Eq. 1 zero).
#include <Eigen/Core>

#include "tumblegrasp/dynamics/algorithms.hpp"

namespace tumblegrasp::control {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

/// The measured state every controller reads. Sized with make_measured_state().
struct MeasuredState {
  dynamics::SE3 H_IB;                          ///< base pose in I (star tracker + navigation)
  Eigen::VectorXd q;                           ///< joint positions (rad), n
  Eigen::VectorXd qd;                          ///< joint velocities (rad/s), n
  Vector6d momentum = Vector6d::Zero();        ///< total momentum [p; L about B's origin] in I
                                               ///< (dynamics::momentum's convention); zero before the grasp
};
MeasuredState make_measured_state(int num_joints);

/// Runs forward_kinematics, crba and generalized_jacobian(frame_id) for `s`, then the base twist
/// from the momentum into `nu` (6+n) and the nonlinear terms h_tilde (n) into `h`. Afterwards
/// data.M_hat, data.J_g and data.Mb_inv_Mbm hold Eq. 25-26's matrices at `s`. Allocation-free.
void free_floating_terms(const dynamics::Model& model, dynamics::Data& data, int frame_id, const MeasuredState& s,
                         Eigen::VectorXd& nu, Eigen::VectorXd& h) noexcept;

bool all_finite(const MeasuredState& s, int num_joints) noexcept;

/// Clamps each joint torque to [-tau_max, tau_max] (N m); returns whether any was clamped.
bool saturate_torques(const Eigen::VectorXd& tau_max, Eigen::VectorXd& tau) noexcept;

}  // namespace tumblegrasp::control
