#pragma once
/// \file
/// The one evaluation core of the free-floating system (compare pinocchio's computeAllTerms) with
/// its analytic first derivatives (in the style of Carpentier and Mansard, RSS 2018: forward and
/// backward passes in world-frame spatial algebra, no automatic-differentiation scalars).
///
/// Frame: everything is computed in the base frame B, i.e. with the base at the identity pose (the
/// physics is invariant under a rigid motion of the whole system); callers rotate the results by
/// their integrated base attitude R_IB. Spatial vectors are about B's origin, in B (spatial.hpp).
///
/// Stages, each needing the ones before (`FreeFloatingData::stage` says which have run):
///  1. kinematics(q): FK, CRBA (M, 13x13), M_b factored once, CoM c_B and its Jacobian.
///  2. velocity(qd, h): the base twist V_0 = [v_b; w_b] (in B) for total momentum h = [p; L_b] (about
///     B's origin, in B; zero before the grasp) from M_b V_0 + M_bm qd = h (Eq. 32), the bodies'
///     spatial velocities and momenta; with derivatives dV_0/dq, dV_0/dqd, dV_0/dh.
///  3. torque(qdd): the joint torques of the free-floating motion (no wrench on the base, so the base
///     acceleration is the one that keeps the momentum), the generalized inertia M^ (Eq. 25); with
///     derivatives dtau/dq, dtau/dqd, dtau/dqdd = M^, dtau/dh.
///  frame_motion(frame): pose, twist and (with derivatives) their Jacobians for one frame; the
///  generalized Jacobian J_g (Eq. 26) is its twist's derivative in qd.
/// Derivatives in q are total: they include the change of the base twist (and acceleration) that
/// the momentum condition implies. All calls allocate nothing after construction.

#include <Eigen/Cholesky>
#include <vector>

#include "tumblegrasp/dynamics/algorithms.hpp"

namespace tumblegrasp::dynamics {

/// Workspace of the evaluation core, sized from one Model (one per worker).
struct FreeFloatingData {
  enum Stage : int { kNone = 0, kKinematics = 1, kVelocity = 2, kTorque = 3 };

  explicit FreeFloatingData(const Model& model);

  Data data;                 ///< FK, CRBA and composite inertias (base at the identity)
  int stage = kNone;         ///< the last stage run (stages before it hold too)
  bool derivatives = false;  ///< whether the last velocity/torque stages computed derivatives

  // --- kinematics
  Eigen::LLT<Matrix6<double>> Mb_llt;              ///< factor of M_b (6x6 locked inertia about B's origin)
  Eigen::Vector3d com;                             ///< system CoM c_B (m, in B)
  Eigen::Matrix<double, 3, Eigen::Dynamic> com_q;  ///< dc_B/dq (3 x n)
  double mass = 0.0;                               ///< total mass (kg)

  // --- velocity
  Vector6<double> h;                 ///< total momentum used [p; L_b] (about B's origin, in B)
  Vector6<double> base_twist;        ///< V_0 = [v_b; w_b] in B
  std::vector<Vector6<double>> V;    ///< spatial velocity per body
  std::vector<Vector6<double>> hb;   ///< spatial momentum per body I_i V_i
  std::vector<Vector6<double>> H;    ///< subtree momentum sums
  Matrix6X<double> V0_q, V0_qd;      ///< dV_0/dq, dV_0/dqd (6 x n)
  Matrix6<double> V0_h;              ///< dV_0/dh = M_b^-1
  std::vector<Vector6<double>> psi;  ///< per joint: V_parent x S_j (dS_j/dt)

  // --- torque
  Vector6<double> base_acceleration;               ///< spatial acceleration A_0 of the base (in B, about its origin)
  std::vector<Vector6<double>> A;                  ///< spatial acceleration per body
  std::vector<Vector6<double>> F;                  ///< subtree force sums
  Eigen::VectorXd tau;                             ///< joint torques (n, N m)
  Eigen::MatrixXd M_hat;                           ///< generalized inertia M_m - M_bm^T M_b^-1 M_bm (n x n) = dtau/dqdd
  Eigen::MatrixXd tau_q, tau_qd;                   ///< dtau/dq, dtau/dqd (n x n)
  Eigen::Matrix<double, Eigen::Dynamic, 6> tau_h;  ///< dtau/dh (n x 6)

  // scratch of the derivative passes
  std::vector<Matrix6<double>> Ic, Bc;   ///< composite inertia and subtree "B" (V x* I - I V x) matrices
  std::vector<Matrix6<double>> DV;       ///< dF_c/dV_0 per body
  Matrix6X<double> Fq0, Fqd0;            ///< scratch: dF_0/dq, dF_0/dqd at fixed A_0 (base wrench)
  Matrix6X<double> A0_q, A0_qd, A0_qdd;  ///< dA_0/dq, dA_0/dqd, dA_0/dqdd
  Matrix6<double> A0_h;
  Matrix6X<double> Mbm;                   ///< M_bm (6 x n) copy for fixed-size access
  Eigen::MatrixXd partial_q, partial_qd;  ///< dtau/dq, dtau/dqd at fixed V_0, A_0
  Eigen::VectorXd qd;                     ///< the joint rates of the velocity stage
  std::vector<char> ancestor;             ///< [a * n_bodies + c]: body a is c or an ancestor of c
};

/// Stage 1 at joint positions q (n, rad).
void free_floating_kinematics(const Model& model, FreeFloatingData& d, ConstVectorRef<double> q);

/// Stage 2 at joint rates qd (n, rad/s) and total momentum h ([p; L_b] about B's origin in B).
void free_floating_velocity(const Model& model, FreeFloatingData& d, ConstVectorRef<double> qd,
                            const Vector6<double>& h, bool derivatives);

/// Stage 3 at joint accelerations qdd (n, rad/s^2). Derivatives need stage 2 with derivatives.
void free_floating_torque(const Model& model, FreeFloatingData& d, ConstVectorRef<double> qdd, bool derivatives);

/// Motion of one frame in B after stage 2 (the base at the identity).
struct FrameMotion {
  SE3 pose;                            ///< H_BF
  Vector6<double> twist;               ///< [v of F's origin; w] in B
  Matrix6X<double> pose_q;             ///< [dp/dq; dtheta/dq] (6 x n): position and world-side rotation
                                       ///< perturbation (R' = Exp(dtheta) R) per unit q, in B
  Matrix6X<double> twist_q, twist_qd;  ///< d twist / dq, d twist / dqd (6 x n); twist_qd = J_g at h = 0
  Matrix6<double> twist_h;             ///< d twist / dh
  explicit FrameMotion(int n = 0) : pose_q(6, n), twist_q(6, n), twist_qd(6, n) {}
};

void free_floating_frame(const Model& model, const FreeFloatingData& d, int frame_id, bool derivatives,
                         FrameMotion& out);

}  // namespace tumblegrasp::dynamics
