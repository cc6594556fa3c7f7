#pragma once
/// \file
/// The rigidization problem (Eqs. 11-15) for one grasp: an NLP over the free B-spline parameters of
/// the 7 joints on [0, t_f3] (phase time, 0 = the grasp at maneuver time t_f2), solved by single
/// shooting, that brings the joint rates to zero (Eq. 14) from the state at the grasp (Eq. 13)
/// while the compound tumbles freely (Eq. 12).
///
/// Model (Eq. 12's "mod" matrices): the chaser with the Target's inertia rigidly attached to the
/// end-effector frame E at the pose it has relative to E at the grasp, H_ET = H_IE^-1 H_IT (taken
/// from the start state, so it is exact whatever the E-G residual of the tracking phase).
///
/// Momentum (Eq. 12 through Eq. 32): before the grasp the chaser's momentum is zero; the grasp
/// forces are internal, so the compound keeps the Target's momentum: linear P = m_T v_T and
/// angular L_O = L_T + p_T x P about I's origin (both in I). The joint rates are continuous through
/// the grasp (no impact model). The compound's CoM moves with P / m, so the angular momentum about
/// it, L_c, is constant too; in the base frame the momentum about B's origin reads
/// P_B = R_IB^T P, L_B = R_IB^T L_c + c_B(q) x P_B, and the base twist is
/// M_b^-1 ([P_B; L_B] - M_bm qd): unlike the approach (zero momentum) it depends on the base
/// attitude as well as on (q, qd). The base attitude is integrated with a second-order explicit
/// Lie-group midpoint rule (joint state at the step midpoint, attitude predicted there by a half
/// Euler step); the base position follows as p_b = c_0 + (P / m) t - R_IB c_B(q).
///
/// Exact first derivatives of this discretization: the attitude sensitivity S (3 x n_var,
/// right-trivialized) is propagated through both stages, each with the extra term
/// (d w_B / d theta) S from the attitude dependence of the momentum in B. Torques, which depend on
/// the attitude through the momentum too, are differentiated by forward-mode AD in
/// (dtheta, q, qd) and chained with S and the constant B-spline basis weights.
///
/// Variables x: joint-major, x[j * N_B + l] is free control point l of joint j (rad), with
/// synthesizer::EndCondition::Rest (c_0, c_1 from the start state; the last parameter is the final
/// configuration, reached with zero velocity).
/// Cost (Eq. 11 with Gamma_3 as Eq. 7): integral of (tau^T qd)^2 (W^2 s), Gauss-Legendre with
/// planner.rigidization.cost_points_per_span points per knot span, plus planner.rigidization.acceleration_weight times
/// the integral of |qdd|^2 as a tie-breaker: the energy cost alone is minimal for every constant-power profile that
/// absorbs the same kinetic energy (Cauchy-Schwarz), a flat valley in which Ipopt creeps until max_iter. Constraints
/// (Eq. 15), per via point i = 1..k (t_i = i t_f3 / k, k = planner.rigidization.via_points):
///   qd (n, rad/s, linear), tau (n, N m), within the planner limits (velocity and torque fractions
///   of the URDF limits); then tau at t = 0 (n: the grasp state fixes q and qd there, not qdd);
///   then every free parameter x[j N_B + l] within joint j's position limits less the margin (n N_B,
///   linear: the curve lies in the convex hull of its control points, so q(t) keeps them at every t);
///   then q (n, linear) at the via points of the first two knot spans, where the fixed c_1 = q0 +
///   qd0 h / 3 is active and may lie outside the bounds.
///   collision (only if the scenario checks pairs), per via point and pair group present (target,
///   bus, self): the soft minimum of signed distance - margin over the group's pairs, >= 0 (m; as
///   the approach's rows). The Target moves with E's body after the grasp, so every distance
///   depends on q alone (collision::compute_distances_attached); the pairs allowed near the grasp
///   and those between a Target shape and a shape on E's body (fixed by the grasp) are not counted.
/// The paper imposes nothing else in this phase: the final zero velocity is built into the spline
/// and "these loads are very low and do not require relative motion constraints".

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "tumblegrasp/dynamics/model.hpp"
#include "tumblegrasp/dynamics/target.hpp"
#include "tumblegrasp/planner/nlp.hpp"
#include "tumblegrasp/planner/scenario.hpp"
#include "tumblegrasp/synthesizer/entry.hpp"

namespace tumblegrasp::planner {

/// The chaser and the Target at the moment of the grasp (the end of tracking, maneuver time t_f2).
struct RigidizationStart {
  double t = 0;                  ///< maneuver time of the grasp (s); carried only, the phase runs on [0, t_f3]
  dynamics::SE3 H_IB;            ///< chaser base pose in I
  Eigen::VectorXd q, qd;         ///< joint positions (rad) and rates (rad/s), n each
  dynamics::TargetState target;  ///< the Target's pose, body rate (in T) and CoM velocity (in I)
};

/// One instant of a rigidization trajectory (phase time t in [0, t_f3]).
struct RigidizationSample {
  double t = 0.0;                          ///< s from the grasp
  Eigen::VectorXd q, qd, qdd, tau;         ///< rad, rad/s, rad/s^2, N m (compound inverse dynamics)
  dynamics::SE3 H_IB, H_IE, H_IT;          ///< base, end-effector and Target poses in I
  Eigen::Matrix<double, 6, 1> base_twist;  ///< [v_b; w_b] in I: B origin's velocity, base angular velocity
};

class RigidizationProblem : public NlpProblem<RigidizationProblem> {
 public:
  /// Throws tumblegrasp::Error (naming the field and the expected vs actual value) for a start state
  /// with non-finite values, wrong sizes, a non-orthonormal rotation, or joint positions / rates
  /// outside the URDF limits, and for unusable planner.rigidization settings.
  RigidizationProblem(const Scenario& scenario, const ScenarioModels& models, const RigidizationStart& start);
  ~RigidizationProblem();

  // The NLP interface (NlpProblem): the constraint rows are listed above, their times maneuver
  // times (start().t + the via point's time); the joint position and rate rows are linear and
  // touch only the parameters active at their via point. Cost in W^2 s; num_cost_residuals:
  // sqrt(w_k) P(t_k) at the quadrature nodes, then sqrt(w_k a) qdd_j(t_k) for the tie-breaker
  // (a = acceleration_weight).

  /// Hessian of the Lagrangian obj_factor * cost + lambda^T g (dense, num_variables() square) for
  /// HessianMode::Structured: at every quadrature node and via point the exact second derivatives
  /// of the power and of lambda^T tau in the local state (base attitude, q, qd, qdd; the attitude
  /// and q columns by forward differences of their analytic gradients, the qd-qd block in closed
  /// form from M_hat's Christoffel symbols, the qdd block exact zero), chained through the spline
  /// basis and the attitude sensitivity; the collision rows' d2/dq2 likewise. Left out: the
  /// attitude's own second-order sensitivity to x, times d(power)/d(attitude). False if a value is
  /// not finite; throws Error for wrong sizes.
  bool structured_hessian(const Eigen::VectorXd& x, double obj_factor, const Eigen::VectorXd& lambda,
                          Eigen::MatrixXd& H);

  /// Deterministic initial guess: each joint decelerates uniformly from its start rate to rest over
  /// the phase (q_start + qd_start t_f3 / 2 (1 - (1 - u)^2), u = t / t_f3), sampled at the control
  /// points' Greville abscissae and clamped inside the planner's position limits.
  Eigen::VectorXd initial_guess() const;

  /// Control points (n x (N_B + 3)) of the rigidization spline for x.
  Eigen::MatrixXd control_points(const Eigen::VectorXd& x) const;

  /// The plan to store (synthesizer::RigidizationPlan: duration t_f3, start state, parameters n x N_B).
  synthesizer::RigidizationPlan plan(const Eigen::VectorXd& x) const;

  /// Reconstructs the whole state at phase times in [0, t_f3] (base attitude by the same integration
  /// as evaluate(), so results are consistent with the cost and constraints). Throws Error for a
  /// time outside the phase.
  std::vector<RigidizationSample> sample(const Eigen::VectorXd& x, const std::vector<double>& times) const;

  double duration() const;
  const RigidizationStart& start() const;
  /// The compound ("mod") model: the chaser with the Target merged into the body carrying E; the
  /// Target's frames are added with the prefix "target/".
  const dynamics::Model& compound_model() const;
  /// Index of E in compound_model().frames.
  int end_effector_frame() const;
  /// H_ET: pose of the Target frame T in E (constant after the grasp).
  const dynamics::SE3& target_in_end_effector() const;
  /// Conserved total momentum [P; L_O] in I: linear momentum (kg m/s) and angular momentum about
  /// I's origin (kg m^2/s).
  Eigen::Matrix<double, 6, 1> total_momentum() const;
};

}  // namespace tumblegrasp::planner
