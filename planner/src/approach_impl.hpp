#pragma once
// The approach problem's private state (ApproachProblem::Impl), shared by the files of its jobs:
// approach.cpp (the public interface, fitting, sampling), approach_layout.cpp (constraint rows,
// bounds, names, Jacobian structure), approach_evaluate.cpp (the attitude integration, cost,
// constraints and their derivatives) and approach_guesses.cpp (IK initial guesses).
#include "tumblegrasp/planner/approach.hpp"

#include <unsupported/Eigen/AutoDiff>

#include <Eigen/QR>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>

#include "collision_rows.hpp"
#include "free_floating_eval.hpp"
#include "nlp_problem.hpp"
#include "phase_spline.hpp"
#include "row_layout.hpp"
#include "splitmix.hpp"
#include "tracking_law.hpp"
#include "tumblegrasp/core/so3_integrate.hpp"
#include "tumblegrasp/planner/tracking.hpp"
#include "tumblegrasp/synthesizer/bspline.hpp"

namespace tumblegrasp::planner {

using dynamics::SE3;
using dynamics::TargetState;

using detail::kCollisionSharpness;

template <>
struct NlpProblem<ApproachProblem>::Impl : detail::PhaseSpline, detail::RowLayout {
  using Work = ApproachProblem::Workspace::Data;
  Scenario scenario;
  ScenarioModels models;
  Eigen::Vector3d omega_T0;
  int nvar = 0, steps = 0, vias = 0, cams = 0, ncon = 0;
  double h = 0.0;
  Eigen::Vector3d c0;                      // system CoM in I (fixed before the grasp)
  std::vector<TargetState> target_at_cam;  // at t_c = c T / cams, c = 1..cams (the vias are among them)
  std::vector<double> gauss_t, gauss_w;    // cost quadrature
  JointLimits limits;                      // planner.limits
  // Layout.
  int row_terminal = 0, row_via = 12, rows_per_via = 0, row_start = 0, row_ctrl = 0, row_camera = 0, row_lookahead = 0;
  std::array<double, 2> pixel_bound{0.0, 0.0};  // 1/s, the via-margin-tightened bounds of Eqs. 9-10
  double lookahead = 0.0;                       // s: 1 / the tracking law's limit gain
  // Collision rows: one per via point and pair group (soft minimum of distance - margin over the
  // group's pairs, >= 0); absent when the scenario checks no pair.
  std::vector<collision::PairGroup> collision_groups;
  int row_collision = 0;
  // Per group, the pairs its row counts: [0] at the via points before t_f1, [1] at t_f1 (without
  // the pairs allowed near the grasp).
  std::vector<std::vector<char>> collision_counted[2];
  // Tracking rows (PhaseSettings::tracking_rows == Always): one per joint from row_tracking, the
  // soft maximum (sharpness detail::kTrackingRowSharpness) over the predicted tracking nodes of
  // |qd_j| / qd_max_j, qd_max the URDF's velocity limits (rad/s).
  int row_tracking = 0, tracking_count = 0;
  Eigen::VectorXd nominal_rate;
  // Their derivatives (central differences of the prediction in the end state) are computed only
  // while some row is above this fraction of its bound; below it they are far from binding and
  // their Jacobian rows are left zero (docs/planner.md, "Tracking rows"). The structured Hessian
  // leaves their curvature out.
  static constexpr double kTrackingGate = 0.6;

  Impl(const Scenario& sc, const ScenarioModels& m, const Eigen::Vector3d& w0) : scenario(sc), models(m), omega_T0(w0) {
    const PlannerSettings& ps = sc.planner;
    n = m.chaser.n_joints;
    nb = ps.approach.free_parameters;
    nvar = n * nb;
    steps = ps.approach.integration_steps;
    vias = ps.approach.via_points;
    cams = ps.approach.camera_points > 0 ? ps.approach.camera_points : vias;
    T = sc.t_approach;
    h = T / steps;
    init_spline(synthesizer::EndCondition::Free);
    if (!omega_T0.allFinite()) throw Error("approach problem: tumble key must be finite", ErrorKind::Usage);
    if (n != detail::kJoints) {
      throw Error("approach problem: model '" + m.chaser.name + "' has " + std::to_string(n) +
                  " joints; the planner's derivative evaluators are sized for " + std::to_string(detail::kJoints));
    }
    if (steps <= 0 || vias <= 0 || steps % vias != 0) {
      throw Error("approach problem: planner.approach.integration_steps (" + std::to_string(steps) +
                  ") must be a positive multiple of via_points (" + std::to_string(vias) + ")");
    }
    if (cams % vias != 0 || steps % cams != 0) {
      throw Error("approach problem: planner.approach.camera_points (" + std::to_string(cams) +
                  ") must be a multiple of via_points (" + std::to_string(vias) + ") and divide integration_steps (" +
                  std::to_string(steps) + ")");
    }

    dynamics::Data d(m.chaser);
    dynamics::forward_kinematics(m.chaser, d, sc.H_IB0, sc.q_init);
    dynamics::center_of_mass(m.chaser, d);
    c0 = d.com;

    TargetState s = target_initial_state(sc, omega_T0);
    double t_prev = 0.0;
    for (int i = 1; i <= cams; ++i) {
      const double t = i * T / cams;
      s = dynamics::propagate_target(m.target, s, t - t_prev);
      t_prev = t;
      target_at_cam.push_back(s);
    }

    gauss_legendre(ps.approach.cost_points_per_span, gauss_t, gauss_w);  // cost quadrature

    if (m.collision) {
      const collision::CollisionModel& cm = *m.collision;
      collision_groups = detail::present_groups(cm, [](const collision::CollisionPair&) { return true; });
      for (collision::PairGroup grp : collision_groups) {
        collision_counted[0].push_back(
            detail::group_mask(cm, grp, [](const collision::CollisionPair&) { return true; }));
        collision_counted[1].push_back(
            detail::group_mask(cm, grp, [](const collision::CollisionPair& p) { return !p.near_grasp_allowed; }));
      }
    }
    limits = planner_joint_limits(m.chaser, ps);
    build_layout();
  }

  // The constraint rows in the order approach.hpp lists them (names, kinds, times, bounds,
  // linearity), then the Jacobian structure.
  void build_layout();
  // The four rows of camera point c (0-based): FOV pitch band, depth, pixel velocities x, y.
  void add_camera_layout_rows(int c);
  // The hand-over rows q(t_f1) + qd(t_f1) / k within the position limits (linear); sets lookahead.
  void add_lookahead_rows();
  // The tracking rows (tracking_count of them, from row_tracking): names, bounds f.
  void add_tracking_rows();
  // The nonzeros of the constraint Jacobian from the rows' linearity and kinds.
  void build_structure();

  Eigen::MatrixXd control_points(const Eigen::VectorXd& x) const {
    return spline_points(x, scenario.q_init, Eigen::VectorXd::Zero(n));
  }

  // One midpoint step of the attitude integration (zero momentum): the basis and joint state at the
  // step's midpoint, the body rate w there, its Jacobians in q and qd (3 x n) and dw/dx (3 x nvar).
  struct BaseStep {
    Basis b;
    Eigen::VectorXd q, qd;
    Eigen::Vector3d w;
    Eigen::MatrixXd Aq, Aqd, dw;
  };
  // Integrates the base attitude over [0, T]; stores R and the sensitivity S at every camera node,
  // and with derivatives and `base_steps` every step's rate and its derivatives.
  void integrate_base(Work& w, const Eigen::MatrixXd& C, bool derivatives, std::vector<Eigen::Matrix3d>& R_via,
                      std::vector<Eigen::MatrixXd>& S_via, std::vector<BaseStep>* base_steps = nullptr) const;

  // Per pair group: the soft minimum (collision::group_soft_minimum, k = kCollisionSharpness) of
  // distance - margin over the group's pairs. One smooth row per group keeps the NLP small (every
  // pair is checked; most are far from their bound); s >= 0 implies every pair keeps its margin, at
  // a cost of at most log(pairs) / k when pairs tie (3.5 mm for two). With derivatives, ds/dtheta
  // (body-side base attitude perturbation) and ds/dq, the base position following the CoM condition
  // p_b = c0 - R c_B(q). `via`: the via point's index, where w.collision_reuse keeps its frozen
  // pairs (detail::CollisionReuse; derivative evaluations only).
  void collision_rows(Work& w, int via, const Eigen::Matrix3d& R, const Eigen::VectorXd& q, const TargetState& tgt,
                      bool terminal, bool derivatives, Eigen::Ref<Eigen::VectorXd> rows, Eigen::MatrixXd& d_theta,
                      Eigen::MatrixXd& d_q) const;

  dynamics::SE3 pregrasp(const TargetState& st) const {
    SE3 H_IG;
    Eigen::Matrix<double, 6, 1> tw;
    dynamics::target_frame_motion(models.target, st, models.grasp_frame, H_IG, tw);
    return pregrasp_frame(scenario.planner, H_IG);
  }

  int num_cost_residuals() const { return static_cast<int>(gauss_t.size()); }

  // Throws the approach's Error for an x of the wrong size, a workspace of another problem or
  // missing derivative outputs (NlpProblem::evaluate's checks).
  void check_evaluation(const Eigen::VectorXd& x, bool own_workspace, bool outputs_missing) const {
    if (x.size() != nvar) throw Error("approach problem: wrong number of variables");
    if (!own_workspace) throw Error("approach problem: the workspace was made from another problem", ErrorKind::Usage);
    if (outputs_missing) throw Error("approach problem: derivative outputs missing");
  }

  // The cost (Eq. 7, J^2 s): the Gauss-Legendre sum of w_k P_k^2, P = tau^T qd. With derivatives,
  // its gradient added into grad (nvar, zeroed) and, if residual_jacobian (num_cost_residuals() x
  // nvar, zeroed) is given, the rows sqrt(w_k) dP_k/dx.
  double cost_integral(detail::Evaluators& ev, const Eigen::MatrixXd& C, bool derivatives, Eigen::VectorXd* grad,
                       Eigen::MatrixXd* residual_jacobian) const;
  // The joint torques at t = 0 (q and qd are the start state; qdd(0) is free) and the free control
  // points themselves (the convex hull keeps q(t) inside their bounds): values into g, derivatives
  // into w.jac_dense.
  void start_rows(Work& w, const Eigen::MatrixXd& C, const Eigen::VectorXd& x, bool derivatives,
                  Eigen::VectorXd& g) const;
  // The four camera rows from rc (Eqs. 8-10): (phi_e - phi_mid)^2, depth (m), and the pixel bounds
  // as rel_v^2 - (k z)^2 (m^2/s^2). With J, its camera rows 2, 3 become those squares' derivatives.
  void camera_rows(const detail::PointOutputs& out, int rc, Eigen::VectorXd& g, detail::PointJacobian* J) const;
  // The terminal rows at t_f1 (pose and twist errors to the pre-grasp frame) and the hand-over rows
  // q + qd / k; with derivatives, the hand-over rows' Jacobian (the terminal rows' comes from the
  // point Jacobian).
  void terminal_rows(const detail::PointOutputs& out, const Basis& b, const Eigen::VectorXd& q,
                     const Eigen::VectorXd& qd, bool derivatives, Eigen::VectorXd& g, Eigen::MatrixXd& jac_dense) const;
  // The tracking rows' values at the end state (R, q, qd) into g from row_tracking (false if the
  // prediction failed: the rows are NaN).
  bool tracking_values(Work& w, const Eigen::Matrix3d& R, const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                       Eigen::Ref<Eigen::VectorXd> rows) const;
  // The tracking rows and, with S (the attitude sensitivity at t_f1) and past the gate, their
  // derivatives chained through the basis b into w.jac_dense.
  void tracking_rows(Work& w, const Basis& b, const Eigen::Matrix3d& R, const Eigen::VectorXd& q,
                     const Eigen::VectorXd& qd, const Eigen::MatrixXd* S, Eigen::VectorXd& g) const;
  // Adds the Jacobian rows from `row` of outputs whose local derivatives are d_theta (k x 3, base
  // attitude), d_q, d_qd (and d_qdd if given) (k x n), chained through the attitude sensitivity S
  // and the basis b.
  void add_point_rows(Eigen::MatrixXd& jac_dense, int row, const Basis& b, const Eigen::MatrixXd& S,
                      const Eigen::MatrixXd& d_theta, const Eigen::MatrixXd& d_q, const Eigen::MatrixXd& d_qd,
                      const Eigen::MatrixXd* d_qdd) const;
  // Every row of camera point c (0-based, t = (c + 1) T / cams) at base attitude R: the camera
  // rows; at a via point the joint rates, torques and collision rows; at t_f1 the terminal and
  // hand-over rows. With S (the attitude sensitivity, 3 x nvar) also their derivatives into
  // w.jac_dense.
  void camera_point_rows(Work& w, const Eigen::MatrixXd& C, const Eigen::Matrix3d& R, const Eigen::MatrixXd* S, int c,
                         Eigen::VectorXd& g) const;

  void evaluate(Work& w, const Eigen::VectorXd& x, bool derivatives, double& cost, Eigen::VectorXd& g,
                Eigen::VectorXd* grad, Eigen::VectorXd* jac_values, Eigen::MatrixXd* residual_jacobian) const;

  // ---- The structured Hessian (HessianMode::Structured, approach_hessian.cpp) ----
  // Every row and the cost integrand are functions of one instant's local state z = (dtheta, q,
  // qd, qdd) (right-trivialized base attitude, joint state), and z depends on x through the spline
  // basis (linear) and the attitude sensitivity S. H = sum G^T (d2f/dz2) G over the instants (G =
  // dz/dx, d2f/dz2 by forward differences of the analytic local gradients) + the attitude's own
  // curvature, sum_c mu_c^T d2theta_c/dx2 (mu_c: the rows' attitude gradient at camera point c).
  void structured_hessian(Work& w, const Eigen::VectorXd& x, double obj_factor, const Eigen::VectorXd& lambda,
                          Eigen::MatrixXd& H) const;
  // obj_factor times the cost's Hessian (w_k P_k^2 at the quadrature nodes), added into H.
  void cost_hessian(Work& w, const Eigen::MatrixXd& C, double obj_factor, Eigen::MatrixXd& H) const;
  // The via points' lambda^T tau curvature, added into H.
  void via_torque_hessian(Work& w, const Eigen::MatrixXd& C, const Eigen::VectorXd& lambda, Eigen::MatrixXd& H) const;
  // Camera point c's camera, terminal and collision rows, lambda-weighted, chained through its
  // basis and the sensitivity S into H; returns their attitude gradient mu_c.
  Eigen::Vector3d camera_point_hessian(Work& w, const Eigen::MatrixXd& C, const Eigen::Matrix3d& R,
                                       const Eigen::MatrixXd& S, int c, const Eigen::VectorXd& lambda,
                                       Eigen::MatrixXd& H) const;
  // sum_c mu_c^T d2theta_c/dx2 (an adjoint sweep of the attitude integration over the steps
  // integrate_base recorded at the control points), added into H.
  void attitude_curvature(Work& w, const std::vector<BaseStep>& base_steps, const std::vector<Eigen::Vector3d>& mu,
                          Eigen::MatrixXd& H) const;
};

// The scratch of one evaluating thread (ApproachProblem::Workspace).
template <>
struct NlpProblem<ApproachProblem>::Workspace::Data
    : detail::EvaluationScratch<Impl, detail::Evaluators, dynamics::FreeFloatingData> {
  explicit Data(const Impl& m) : EvaluationScratch(m, m.models.chaser, m.models.end_effector_frame) {}
  std::unique_ptr<detail::TrackingPredictor> tracking;  // made at the first tracking rows' evaluation
  Eigen::MatrixXd tracking_qd;                          // its rates, n x nodes
};

}  // namespace tumblegrasp::planner
