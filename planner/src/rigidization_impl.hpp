#pragma once
// The rigidization problem's private state (RigidizationProblem::Impl) and its workspace, shared by
// the files of its jobs: rigidization.cpp (the public interface, the plan, the initial guess,
// sampling), rigidization_layout.cpp (the start state's checks, the compound model, the
// constraint rows and Jacobian structure), rigidization_evaluate.cpp (the attitude integration,
// cost, constraints and their first derivatives) and rigidization_hessian.cpp (the structured
// Hessian).
#include "tumblegrasp/planner/rigidization.hpp"

#include <string>
#include <vector>

#include "collision_rows.hpp"
#include "free_floating_eval.hpp"
#include "nlp_problem.hpp"
#include "phase_spline.hpp"
#include "row_layout.hpp"

namespace tumblegrasp::planner {

using dynamics::SE3;
using dynamics::TargetState;

namespace detail {
// v with 6 significant digits, for the rigidization's error messages.
std::string num(double v);
}  // namespace detail

// The scratch of one evaluating thread (RigidizationProblem::Workspace): the problem (Impl) is not
// changed by an evaluation. The collision kinematics are the chaser's forward kinematics.
template <>
struct NlpProblem<RigidizationProblem>::Workspace::Data
    : detail::EvaluationScratch<Impl, detail::MomentumEvaluators, dynamics::Data> {
  explicit Data(const Impl& m);
};

template <>
struct NlpProblem<RigidizationProblem>::Impl : detail::PhaseSpline, detail::RowLayout {
  using Work = RigidizationProblem::Workspace::Data;
  Scenario scenario;
  ScenarioModels models;
  RigidizationStart start;
  dynamics::Model compound;
  int ee = -1;
  SE3 H_ET;
  detail::Momentum momentum;
  double mass = 0.0;
  Eigen::Vector3d c0, L_O;  // compound CoM at the grasp; angular momentum about I's origin
  int nvar = 0, steps = 0, vias = 0, ncon = 0, rows_per_via = 0, row_start = 0, row_ctrl = 0;
  int early_vias = 0,
      row_early = 0;  // the via points where c_1 (fixed by the grasp state) is active
  double h = 0.0;
  double accel_weight = 0.0;  // planner.rigidization.acceleration_weight
  std::vector<double> gauss_t, gauss_w;
  JointLimits limits;  // planner.limits
  // Collision rows (after the 3 n rows of every via point): one per via point and pair group, the
  // soft minimum of distance - margin over the group's pairs (collision_rows.hpp), >= 0. After the
  // grasp the Target moves with E's body, so every distance depends on q alone. Not counted: the
  // pairs allowed near the grasp (the gripper closes on the ring) and the pairs between a Target
  // shape and a shape on E's body (gripper, last link: their distance is fixed by the grasp).
  std::vector<collision::PairGroup> collision_groups;
  std::vector<std::vector<char>> collision_counted;  // per group
  int row_collision = 0;
  int target_body = -1;  // chaser body carrying E (and the Target after the grasp)
  SE3 H_body_T;          // Target frame T in that body

  // The integrated base attitude: R and S at the nodes t_k = k h, and each step's rate w_k (in B)
  // with its derivative, which also interpolate the attitude inside the step.
  struct Trajectory {
    std::vector<Eigen::Matrix3d> R;
    std::vector<Eigen::MatrixXd> S;
    std::vector<Eigen::Vector3d> w;
    std::vector<Eigen::MatrixXd> dw;
  };

  // Checks the start state and the settings (Error naming the field), builds the compound model,
  // its momentum and the constraint layout.
  Impl(const Scenario& sc, const ScenarioModels& m, const RigidizationStart& st);
  // Throws Error (ErrorKind::Usage) for a start state with non-finite values, wrong sizes, a
  // non-orthonormal rotation or joints outside the URDF limits.
  void validate_start() const;
  // The constraint rows (names, kinds, bounds, linearity) and the Jacobian structure.
  void build_layout();
  // The nonzeros of the constraint Jacobian, from the layout's rows.
  void build_structure();
  // Row r of the structure touches the parameters active in q^(deriv) at via point v of the joints
  // [j0, j1) (with EndCondition::Rest the last parameter is two control points: each column is
  // listed once).
  void add_active_structure(int r, int v, int deriv, int j0, int j1);

  double via_time(int v) const { return (v + 1) * T / vias; }

  Eigen::MatrixXd control_points(const Eigen::VectorXd& x) const { return spline_points(x, start.q, start.qd); }

  int num_cost_residuals() const { return static_cast<int>(gauss_t.size()) * (1 + n); }
  // Throws Error (ErrorKind::Usage) unless x has nvar entries.
  void check_x(const Eigen::VectorXd& x) const;
  // Throws the rigidization's Error for an x of the wrong size, a workspace of another problem or
  // missing derivative outputs (NlpProblem::evaluate's checks).
  void check_evaluation(const Eigen::VectorXd& x, bool own_workspace, bool outputs_missing) const;

  // d w / dx for the prepared joint state at attitude sensitivity S.
  Eigen::MatrixXd rate_derivative(const detail::RateJacobian& J, const Basis& b, const Eigen::MatrixXd& S) const;

  // The base attitude over the phase with the evaluators `e` (the problem's own or a caller's
  // scratch).
  void integrate(const Eigen::MatrixXd& C, bool derivatives, Trajectory& tr, detail::MomentumEvaluators& e) const;

  // Attitude (and sensitivity) at phase time t: node k plus a partial step at the step's rate.
  void attitude_at(const Trajectory& tr, double t, bool derivatives, Eigen::Matrix3d& R, Eigen::MatrixXd* S) const;

  // The collision rows of via point v at joint state q (basis b) and base attitude R: the
  // distances depend on q alone (the base pose moves every shape rigidly), so R only places them.
  void collision_rows(Work& ws, int v, const Basis& b, const Eigen::VectorXd& q, const Eigen::Matrix3d& R,
                      bool derivatives, Eigen::VectorXd& g) const;

  // The soft minimum of every pair group at joints q and base attitude R and, with s_q given, its
  // q-gradient (row k for group k): one forward kinematics serves all groups. With `frozen` (one per
  // group), Record also freezes each group's pairs into it and Replay evaluates those
  // (detail::CollisionReuse; the structured Hessian's steps).
  void group_minima(Work& ws, const Eigen::VectorXd& q, const Eigen::Matrix3d& R, Eigen::VectorXd& s,
                    Eigen::MatrixXd* s_q, detail::CollisionReuse reuse = detail::CollisionReuse::Exact,
                    std::vector<collision::FrozenGroup>* frozen = nullptr) const;

  // ---- The structured Hessian (HessianMode::Structured) ----
  // At one instant the cost integrand and the torque rows are functions of the local state
  // z = (dtheta, q, qd, qdd) (3 + 3n: right-trivialized base attitude, joint state), and z depends
  // on x through the spline basis (linear) and the attitude sensitivity S. The Hessian chains the
  // exact local second derivatives, d2f/dz2, through G = dz/dx; what it leaves out is the
  // attitude's own second-order sensitivity, (df/dtheta) d2theta/dx2.

  // G = dz/dx, chained block by block over the active control points (PhaseSpline::add_state_curvature).

  // Gradient over z of f = tau^T qd (the power; lam null) or of f = lam^T tau, at attitude R; with
  // M and Tqd also dtau/dqdd (M_hat) and dtau/dqd there.
  double local_gradient(Work& ws, const Eigen::Matrix3d& R, const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                        const Eigen::VectorXd& qdd, const Eigen::VectorXd* lam, Eigen::VectorXd& gz,
                        Eigen::MatrixXd* M = nullptr, Eigen::MatrixXd* Tqd = nullptr) const;

  // d2f/dz2: the dtheta and q columns by forward differences of local_gradient, the qd-qd block in
  // closed form from M_hat's derivatives (which the q columns give), the power's qd-qdd block
  // M_hat, the rest by symmetry; the torques are linear in qdd, so the qdd block is zero. The gradient into g0, f into
  // *f if given.
  Eigen::MatrixXd local_hessian(Work& ws, const Eigen::Matrix3d& R, const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                                const Eigen::VectorXd& qdd, const Eigen::VectorXd* lam, Eigen::VectorXd& g0,
                                double* f = nullptr) const;

  void structured_hessian(Work& ws, const Eigen::VectorXd& x, double obj_factor, const Eigen::VectorXd& lambda,
                          Eigen::MatrixXd& H) const;

  // The n torque rows from r0 at the joint state (q, qd, qdd) with basis b, attitude R and its
  // sensitivity S: values into g, derivatives into jac.
  void torque_rows(detail::MomentumEvaluators& ev, const Basis& b, const Eigen::Matrix3d& R, const Eigen::MatrixXd& S,
                   const Eigen::VectorXd& q, const Eigen::VectorXd& qd, const Eigen::VectorXd& qdd, int r0,
                   Eigen::VectorXd& g, Eigen::MatrixXd* jac) const;

  // The cost (W^2 s): the Gauss-Legendre sum of w_k (P_k^2 + a |qdd_k|^2), a the acceleration
  // weight. With derivatives, its gradient added into grad (nvar, zeroed) and, if
  // residual_jacobian (num_cost_residuals() x nvar, zeroed) is given, the residuals' rows.
  double cost_integral(detail::MomentumEvaluators& ev, const Eigen::MatrixXd& C, const Trajectory& tr, bool derivatives,
                       Eigen::VectorXd* grad, Eigen::MatrixXd* residual_jacobian) const;
  // w_k P_k^2 at quadrature node k (joint state q, qd, qdd with basis b, attitude R with
  // sensitivity S), adding 2 w_k P_k dP/dx + 2 w_k a qdd^T dqdd/dx into grad and, with
  // residual_jacobian, its rows k (sqrt(w_k) dP/dx) and nq + k n + j (sqrt(w_k a) dqdd_j/dx, nq the
  // node count).
  double power_term(detail::MomentumEvaluators& ev, size_t k, const Basis& b, const Eigen::Matrix3d& R,
                    const Eigen::MatrixXd& S, const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                    const Eigen::VectorXd& qdd, Eigen::VectorXd& grad, Eigen::MatrixXd* residual_jacobian) const;
  // The rows of via point v (0-based): qd, tau, q at the early via points, the collision rows;
  // values into g and, with derivatives, into ws.jac_dense.
  void via_rows(Work& ws, const Eigen::MatrixXd& C, const Trajectory& tr, int v, bool derivatives,
                Eigen::VectorXd& g) const;
  // The torques at t = 0 (q, qd are the grasp state; qdd(0) is free) and the free control points
  // themselves (the convex hull keeps q(t) inside their bounds); values into g, derivatives into
  // ws.jac_dense.
  void start_rows(Work& ws, const Eigen::MatrixXd& C, const Trajectory& tr, const Eigen::VectorXd& x, bool derivatives,
                  Eigen::VectorXd& g) const;
  // Cost and constraints (NlpProblem::evaluate, outputs sized by it).
  void evaluate(Work& ws, const Eigen::VectorXd& x, bool derivatives, double& cost, Eigen::VectorXd& g,
                Eigen::VectorXd* grad, Eigen::VectorXd* jac_values, Eigen::MatrixXd* residual_jacobian) const;
};

}  // namespace tumblegrasp::planner
