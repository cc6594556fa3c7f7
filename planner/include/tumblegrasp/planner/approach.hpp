#pragma once
/// \file
/// The approach problem (Eqs. 2-10) for one tumble state, as an NLP over the free B-spline
/// parameters of the 7 joints on [0, t_f1], solved by single shooting.
///
/// Structure exploited (see the README's planner section):
/// - Before the grasp the total momentum is zero, so the base twist expressed in B is an algebraic
///   function of (q, qd) alone, and the system CoM stays fixed in I. Only the base attitude R_IB is
///   integrated: R_{k+1} = R_k Exp(h w_B(t_{k+1/2})) (a geometric midpoint rule on SO(3)); the base
///   position follows as p_b = c_0 - R_IB c_B(q).
/// - Exact first derivatives of this discretization: the attitude sensitivity S_k (3 x n_var,
///   right-trivialized) is propagated alongside, S_{k+1} = E^T S_k + h J_r(h w) dw/dp, and every
///   output is differentiated in the local state (dtheta, q, qd[, qdd]) by the dynamics' analytic
///   derivatives (the pose outputs by forward-mode AD), then chained with the constant B-spline
///   basis weights. Finite differences are a test oracle only.
/// Cost (Eq. 7, J^2 s): the integral of (tau^T qd)^2 by Gauss-Legendre with
/// planner.approach.cost_points_per_span points on every knot span (docs/planner.md).
///
/// Variables x: joint-major, x[j * N_B + l] is free control point l of joint j (rad).
/// Constraints (in this order):
///   terminal: EE position - pre-grasp position (3, m, in I), orientation error
///             vee(R_P^T R_E - R_E^T R_P)/2 (3), EE twist - pre-grasp frame twist (6, [v; w] in I);
///   per via point i = 1..k (t_i = i t_f1 / k): qd (n, rad/s, linear), tau (n, N m);
///   start: tau at t = 0 (n, N m; q and qd are fixed there, qdd is not);
///   control points (n N_B, linear): every free parameter x[j N_B + l] within joint j's position
///             limits, so that q(t) keeps them at every t (a cubic B-spline lies in the convex hull
///             of its active control points), not only at points;
///   per camera point c = 1..m (t_c = c t_f1 / m, m = planner.approach.camera_points, a multiple of
///             k, so the via points are among them): (phi_e - phi_mid)^2 (Eq. 8), depth of T's CoM
///             in E (m, > 0.05), pixel velocities v_x / z and v_y / z of T's CoM relative to E in E
///             (Eqs. 9-10, 1/s). The camera view changes faster than the joints (at 2 deg/s about
///             (1,1,1) the pitch left its band by 0.7 deg between 1 s via points), so it is held
///             more densely; points between via points skip the torque evaluation;
///   hand-over (n, linear): q(t_f1) + qd(t_f1) / k within the planner's position limits, k the
///             tracking law's limit gain (TrackingOptions::limit_gain, 10 1/s): the tracking law
///             bounds a joint's rate by k times its distance to a limit, so this keeps that bound
///             from binding at t_f1 and the joint rates continuous there;
///   collision (only if the scenario checks pairs), per via point i = 1..k and pair group present
///             (target, bus, self, in that order): a soft minimum over the group's pairs of signed
///             distance - margin (m, >= 0; see approach.cpp's collision_rows for the aggregate);
///   tracking (n, only with planner.approach.tracking_rows: always): per joint the soft maximum of
///             |qd_j| / qd_max_j over the tracking law's rates predicted from the state at t_f1,
///             within tracking_rate_fraction (docs/planner.md, "Tracking rows"). Their Jacobian is
///             central differences of the prediction, not analytic, and zero while every row is
///             below 0.6 of its bound; the structured Hessian leaves their curvature out.

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "tumblegrasp/dynamics/target.hpp"
#include "tumblegrasp/planner/nlp.hpp"
#include "tumblegrasp/planner/scenario.hpp"
#include "tumblegrasp/synthesizer/entry.hpp"

namespace tumblegrasp::planner {

/// Samples of a solved (or any) approach trajectory, for output and re-checking.
struct ApproachSample {
  double t = 0.0;
  Eigen::VectorXd q, qd, qdd, tau;
  dynamics::SE3 H_IB, H_IE, H_IG, H_IT;
  Eigen::Matrix<double, 6, 1> ee_twist, grasp_twist;  ///< [v; w] in I
  double pitch = 0.0;                                 ///< phi_e (rad)
  double depth = 0.0;                                 ///< z of T's CoM in E (m)
  double pixel_vx = 0.0, pixel_vy = 0.0;              ///< 1/s
};

class ApproachProblem;

/// The approach of one parameter vector x integrated once: the joint spline and the base attitude
/// at every integration node (the NLP's midpoint rule), so any number of sample() calls read from
/// it; a time between nodes takes a partial midpoint step from the node before it. Made by
/// ApproachProblem::trajectory; valid while that problem lives. sample() is const and keeps its
/// own scratch, so one trajectory may be sampled from several threads.
class ApproachTrajectory {
 public:
  /// The whole state at the given times in [0, t_f1] (any order; the Target is propagated from the
  /// previous time while they ascend, so a state agrees with the same time sampled alone to the
  /// propagation's rounding); throws Error for a time outside.
  std::vector<ApproachSample> sample(const std::vector<double>& times) const;
  const Eigen::VectorXd& parameters() const { return x_; }
  double duration() const;

 private:
  friend class ApproachProblem;
  ApproachTrajectory(const ApproachProblem& problem, const Eigen::VectorXd& x);
  const ApproachProblem* problem_;
  Eigen::VectorXd x_;
  Eigen::MatrixXd C_;                    // control points
  std::vector<Eigen::Matrix3d> R_node_;  // base attitude at t = k h, k = 0..steps
};

class ApproachProblem : public NlpProblem<ApproachProblem> {
 public:
  /// \param omega_T0 the Target's body angular velocity at t = 0 (rad/s, in T): the tumble key.
  ApproachProblem(const Scenario& scenario, const ScenarioModels& models, const Eigen::Vector3d& omega_T0);
  ~ApproachProblem();

  // The NLP interface (NlpProblem): the constraint rows are listed above; linear rows touch only
  // the basis functions active at their via point. num_cost_residuals: r_k = sqrt(w_k) P(t_k) at
  // the quadrature nodes (cost Eq. 7, J^2 s).

  /// Hessian of the Lagrangian obj_factor * cost + lambda^T g (dense, num_variables() square) for
  /// HessianMode::Structured: at every quadrature node, via point and camera point the exact second
  /// derivatives of the cost integrand and of the lambda-weighted rows in the local state (base
  /// attitude, q, qd, qdd; forward differences of their analytic gradients, the collision pairs
  /// frozen as in the differenced Hessian), chained through the spline basis and the attitude
  /// sensitivity, plus the attitude's second-order sensitivity times the rows' attitude gradients
  /// (an adjoint sweep of the attitude integration). False if a value is not finite; throws Error for wrong sizes.
  bool structured_hessian(const Eigen::VectorXd& x, double obj_factor, const Eigen::VectorXd& lambda,
                          Eigen::MatrixXd& H);

  /// Deterministic initial guess: damped least-squares IK of the pre-grasp pose at t_f1 (base held
  /// at its initial pose, joints clamped to their limits) from q_in and from 24 pseudo-random starts
  /// drawn from planner.seed, keeping the converged solution nearest q_in; then a smooth
  /// zero-start-velocity blend from q_in sampled at the control points' Greville abscissae.
  Eigen::VectorXd initial_guess() const;
  /// Up to `count` initial guesses, the first being initial_guess(): the same blend towards each
  /// distinct converged IK solution (more than 0.1 rad apart), nearest q_in first. Fewer when the
  /// IK finds fewer.
  std::vector<Eigen::VectorXd> initial_guesses(int count) const;
  /// The end points of initial_guesses(count): up to `count` distinct IK solutions of the pre-grasp
  /// pose at t_f1 (the IK branches), nearest q_in first.
  std::vector<Eigen::VectorXd> pregrasp_configurations(int count) const;
  /// Parameters of the smooth zero-start-velocity blend from q_in to `q_end` (at the control
  /// points' Greville abscissae u), plus bump * sin(pi u) if `bump` has one value per joint,
  /// clamped to the margin-tightened joint limits.
  Eigen::VectorXd blend_to(const Eigen::VectorXd& q_end, const Eigen::VectorXd& bump = {}) const;
  /// Parameters of a joint path from q_in along the polyline `waypoints` (the first one q_in, the
  /// last the end point; e.g. an OMPL seed): the point at arc length s = L smoothstep(u) (joint-space
  /// Euclidean length, L the total) at each control point's Greville abscissa u, so the start
  /// velocity is zero as in blend_to; clamped to the margin-tightened joint limits.
  Eigen::VectorXd follow_path(const std::vector<Eigen::VectorXd>& waypoints) const;
  /// A seeded random perturbation of the blend towards `q_end`: the end moved by N(0, (scale/2)^2)
  /// and a mid-course bump of N(0, scale^2) per joint (rad), drawn from the splitmix64 stream
  /// `rng` (advanced).
  Eigen::VectorXd perturbed_guess(const Eigen::VectorXd& q_end, double scale, std::uint64_t& rng) const;

  /// The parameters x whose joint trajectory best fits samples q (n x K) at times t (K, in
  /// [0, t_f1]), in least squares; exact for samples of this problem's own spline.
  Eigen::VectorXd fit_parameters(const Eigen::VectorXd& t, const Eigen::MatrixXd& q) const;

  /// Control points (n x N) of the approach spline for x (c_0 = c_1 = q_in).
  Eigen::MatrixXd control_points(const Eigen::VectorXd& x) const;

  /// x integrated once (base attitude by the same integration as evaluate, so samples are
  /// consistent with the constraints), to be sampled at any times.
  ApproachTrajectory trajectory(const Eigen::VectorXd& x) const&;
  ApproachTrajectory trajectory(const Eigen::VectorXd& x) const&& = delete;  // it would outlive the problem
  /// trajectory(x).sample(times): the whole state at the given times in [0, t_f1].
  std::vector<ApproachSample> sample(const Eigen::VectorXd& x, const std::vector<double>& times) const;

  double duration() const;
  /// Pre-grasp frame P at time t: H_IG(t) offset by the standoff along -z_G.
  dynamics::SE3 pregrasp_pose(double t) const;

 private:
  friend class ApproachTrajectory;
};

}  // namespace tumblegrasp::planner
