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
#include "phase_spline.hpp"
#include "row_layout.hpp"
#include "splitmix.hpp"
#include "tumblegrasp/core/so3_integrate.hpp"
#include "tumblegrasp/planner/tracking.hpp"
#include "tumblegrasp/synthesizer/bspline.hpp"

namespace tumblegrasp::planner {

using dynamics::SE3;
using dynamics::TargetState;

using detail::kCollisionSharpness;

struct ApproachProblem::Impl : detail::PhaseSpline, detail::RowLayout {
  using Work = ApproachProblem::Workspace::Data;
  Scenario scenario;
  ScenarioModels models;
  Eigen::Vector3d omega_T0;
  int nvar = 0, steps = 0, vias = 0, cams = 0, ncon = 0;
  double h = 0.0;
  Eigen::Vector3d c0;               // system CoM in I (fixed before the grasp)
  std::vector<TargetState> target_at_cam;  // at t_c = c T / cams, c = 1..cams (the vias are among them)
  std::vector<double> gauss_t, gauss_w;     // cost quadrature
  JointLimits limits;  // planner.limits
  // Layout.
  int row_terminal = 0, row_via = 12, rows_per_via = 0, row_start = 0, row_ctrl = 0, row_camera = 0, row_lookahead = 0;
  std::array<double, 2> pixel_bound{0.0, 0.0};  // 1/s, the via-margin-tightened bounds of Eqs. 9-10
  double lookahead = 0.0;  // s: 1 / the tracking law's limit gain
  JacobianStructure structure;
  // Collision rows: one per via point and pair group (soft minimum of distance - margin over the
  // group's pairs, >= 0); absent when the scenario checks no pair.
  std::vector<collision::PairGroup> collision_groups;
  int row_collision = 0;
  // Per group, the pairs its row counts: [0] at the via points before t_f1, [1] at t_f1 (without
  // the pairs allowed near the grasp).
  std::vector<std::vector<char>> collision_counted[2];

  Impl(const Scenario& sc, const ScenarioModels& m, const Eigen::Vector3d& w0)
      : scenario(sc), models(m), omega_T0(w0) {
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
                  " joints; the planner's derivative evaluators are sized for " +
                  std::to_string(detail::kJoints));
    }
    if (steps <= 0 || vias <= 0 || steps % vias != 0) {
      throw Error("approach problem: planner.approach.integration_steps (" + std::to_string(steps) +
                  ") must be a positive multiple of via_points (" + std::to_string(vias) + ")");
    }
    if (cams % vias != 0 || steps % cams != 0) {
      throw Error("approach problem: planner.approach.camera_points (" + std::to_string(cams) +
                  ") must be a multiple of via_points (" + std::to_string(vias) +
                  ") and divide integration_steps (" + std::to_string(steps) + ")");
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
        collision_counted[0].push_back(detail::group_mask(cm, grp, [](const collision::CollisionPair&) { return true; }));
        collision_counted[1].push_back(
            detail::group_mask(cm, grp, [](const collision::CollisionPair& p) { return !p.near_grasp_allowed; }));
      }
    }
    limits = planner_joint_limits(m.chaser, ps);
    build_layout();
  }


  void build_layout();

  Eigen::MatrixXd control_points(const Eigen::VectorXd& x) const {
    return spline_points(x, scenario.q_init, Eigen::VectorXd::Zero(n));
  }

  // Integrates the base attitude over [0, T]; stores R and the sensitivity S at every camera node.
  void integrate_base(Work& w, const Eigen::MatrixXd& C, bool derivatives, std::vector<Eigen::Matrix3d>& R_via,
                      std::vector<Eigen::MatrixXd>& S_via) const;

  // Per pair group: the soft minimum (collision::group_soft_minimum, k = kCollisionSharpness) of
  // distance - margin over the group's pairs. One smooth row per group keeps the NLP small (every
  // pair is checked; most are far from their bound); s >= 0 implies every pair keeps its margin, at
  // a cost of at most log(pairs) / k when pairs tie (3.5 mm for two). With derivatives, ds/dtheta
  // (body-side base attitude perturbation) and ds/dq, the base position following the CoM condition
  // p_b = c0 - R c_B(q).
  void collision_rows(Work& w, const Eigen::Matrix3d& R, const Eigen::VectorXd& q, const TargetState& tgt,
                      bool terminal, bool derivatives, Eigen::Ref<Eigen::VectorXd> rows, Eigen::MatrixXd& d_theta,
                      Eigen::MatrixXd& d_q) const;

  dynamics::SE3 pregrasp(const TargetState& st) const {
    SE3 H_IG;
    Eigen::Matrix<double, 6, 1> tw;
    dynamics::target_frame_motion(models.target, st, models.grasp_frame, H_IG, tw);
    return pregrasp_frame(scenario.planner, H_IG);
  }

  void evaluate(Work& w, const Eigen::VectorXd& x, bool derivatives, double& cost, Eigen::VectorXd& g,
                Eigen::VectorXd* grad, Eigen::VectorXd* jac_values, Eigen::MatrixXd* residual_jacobian) const;
};

// The scratch of one evaluating thread (ApproachProblem::Workspace).
struct ApproachProblem::Workspace::Data {
  const ApproachProblem::Impl* owner;  // the problem it is sized for
  detail::Evaluators ev;
  Eigen::MatrixXd jac_dense;  // ncon x nvar
  std::unique_ptr<dynamics::FreeFloatingData> collision_kin;
  std::unique_ptr<collision::CollisionData> collision_data;

  explicit Data(const ApproachProblem::Impl& m)
      : owner(&m), ev(m.models.chaser, m.models.end_effector_frame),
        jac_dense(Eigen::MatrixXd::Zero(m.ncon, m.nvar)) {
    if (m.models.collision) {
      collision_kin = std::make_unique<dynamics::FreeFloatingData>(m.models.chaser);
      collision_data = std::make_unique<collision::CollisionData>(*m.models.collision);
    }
  }
};

}  // namespace tumblegrasp::planner
