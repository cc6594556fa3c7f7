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
#include "splitmix.hpp"
#include "tumblegrasp/planner/tracking.hpp"
#include "tumblegrasp/synthesizer/bspline.hpp"

namespace tumblegrasp::planner {

using dynamics::SE3;
using dynamics::TargetState;

using detail::kCollisionSharpness;


struct ApproachProblem::Impl : detail::PhaseSpline {
  Scenario scenario;
  ScenarioModels models;
  Eigen::Vector3d omega_T0;
  int nvar = 0, steps = 0, vias = 0, cams = 0, ncon = 0;
  double h = 0.0;
  detail::Evaluators ev;
  Eigen::Vector3d c0;               // system CoM in I (fixed before the grasp)
  std::vector<TargetState> target_at_cam;  // at t_c = c T / cams, c = 1..cams (the vias are among them)
  std::vector<double> gauss_t, gauss_w;     // cost quadrature
  Eigen::VectorXd q_lo, q_hi, qd_max, tau_max;
  // Layout.
  int row_terminal = 0, row_via = 12, rows_per_via = 0, row_camera = 0, row_lookahead = 0;
  std::array<double, 2> pixel_bound{0.0, 0.0};  // 1/s, the via-margin-tightened bounds of Eqs. 9-10
  double lookahead = 0.0;  // s: 1 / the tracking law's limit gain
  std::vector<std::string> names;
  std::vector<ConstraintRow> row_info;  // parallel to names
  Eigen::VectorXd g_lo, g_hi;
  JacobianStructure structure;
  std::vector<bool> linear;
  Eigen::MatrixXd jac_dense;  // ncon x nvar scratch
  // Collision rows: one per via point and pair group (soft minimum of distance - margin over the
  // group's pairs, >= 0); absent when the scenario checks no pair.
  std::vector<collision::PairGroup> collision_groups;
  int row_collision = 0;
  std::unique_ptr<dynamics::FreeFloatingData> collision_kin;
  std::unique_ptr<collision::CollisionData> collision_data;
  // Per group, the pairs its row counts: [0] at the via points before t_f1, [1] at t_f1 (without
  // the pairs allowed near the grasp).
  std::vector<std::vector<char>> collision_counted[2];

  Impl(const Scenario& sc, const ScenarioModels& m, const Eigen::Vector3d& w0)
      : scenario(sc), models(m), omega_T0(w0), ev(m.chaser, m.end_effector_frame) {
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

    gauss_legendre(gauss_t, gauss_w);  // cost quadrature

    if (m.collision) {
      const collision::CollisionModel& cm = *m.collision;
      collision_groups = detail::present_groups(cm, [](const collision::CollisionPair&) { return true; });
      for (collision::PairGroup grp : collision_groups) {
        collision_counted[0].push_back(detail::group_mask(cm, grp, [](const collision::CollisionPair&) { return true; }));
        collision_counted[1].push_back(
            detail::group_mask(cm, grp, [](const collision::CollisionPair& p) { return !p.near_grasp_allowed; }));
      }
      collision_kin = std::make_unique<dynamics::FreeFloatingData>(m.chaser);
      collision_data = std::make_unique<collision::CollisionData>(*m.collision);
    }
    q_lo = m.chaser.q_min.array() + ps.position_margin;
    q_hi = m.chaser.q_max.array() - ps.position_margin;
    qd_max = m.chaser.qd_max * ps.velocity_fraction;
    tau_max = m.chaser.tau_max * ps.torque_fraction;
    build_layout();
  }

  void build_layout() {
    const PlannerSettings& ps = scenario.planner;
    rows_per_via = 3 * n;
    row_camera = row_via + vias * rows_per_via;
    row_lookahead = row_camera + 4 * cams;
    row_collision = row_lookahead + n;
    ncon = row_collision + vias * static_cast<int>(collision_groups.size());
    g_lo.setZero(ncon);
    g_hi.setZero(ncon);
    names.clear();
    row_info.clear();
    using FK = synthesizer::FailureKind;
    auto row = [&](std::string name, FK kind, int index, double t) {
      names.push_back(std::move(name));
      row_info.push_back({kind, index, t});
    };
    const char* axes[3] = {"x", "y", "z"};
    for (const char* what : {"position", "orientation", "velocity", "angular_velocity"})
      for (int i = 0; i < 3; ++i) row(std::string("terminal.") + what + "." + axes[i], FK::Terminal, -1, T);
    linear.assign(static_cast<size_t>(ncon), false);
    const double inf = 2e19;  // Ipopt's infinity
    for (int v = 0; v < vias; ++v) {
      const int r0 = row_via + v * rows_per_via;
      const std::string p = "via[" + std::to_string(v + 1) + "].";
      const double t_v = (v + 1) * T / vias;
      for (int j = 0; j < n; ++j) {
        row(p + "q[" + std::to_string(j) + "]", FK::JointPosition, j, t_v);
        g_lo[r0 + j] = q_lo[j];
        g_hi[r0 + j] = q_hi[j];
        linear[static_cast<size_t>(r0 + j)] = true;
      }
      for (int j = 0; j < n; ++j) {
        row(p + "qd[" + std::to_string(j) + "]", FK::JointVelocity, j, t_v);
        g_lo[r0 + n + j] = -qd_max[j];
        g_hi[r0 + n + j] = qd_max[j];
        linear[static_cast<size_t>(r0 + n + j)] = true;
      }
      for (int j = 0; j < n; ++j) {
        row(p + "tau[" + std::to_string(j) + "]", FK::JointTorque, j, t_v);
        g_lo[r0 + 2 * n + j] = -tau_max[j];
        g_hi[r0 + 2 * n + j] = tau_max[j];
      }
    }
    for (int c = 0; c < cams; ++c) {
      const int r0 = row_camera + 4 * c;
      const std::string p = "camera[" + std::to_string(c + 1) + "].";
      const double t_c = (c + 1) * T / cams;
      row(p + "fov_pitch", FK::FovPitch, -1, t_c);
      g_lo[r0] = -inf;
      const double keep = 1.0 - ps.camera_margin;
      g_hi[r0] = keep * keep * ps.pitch_delta * ps.pitch_delta;
      row(p + "depth", FK::Depth, -1, t_c);
      g_lo[r0 + 1] = kMinDepth;
      g_hi[r0 + 1] = inf;
      // Eqs. 9-10 as |v| <= k z, squared: v^2 - (k z)^2 <= 0 (m^2/s^2). With the depth row
      // (z >= kMinDepth > 0) this is the same set as |v / z| <= k, without the division: the
      // initial guesses pass the Target's CoM behind the camera (z through 0), where v / z and its
      // gradient blow up and Ipopt spent most of its iterations (README: Performance).
      pixel_bound = {keep * ps.pixel_velocity_max_x, keep * ps.pixel_velocity_max_y};
      row(p + "pixel_velocity_x", FK::PixelVelocityX, -1, t_c);
      g_lo[r0 + 2] = -inf;
      g_hi[r0 + 2] = 0.0;
      row(p + "pixel_velocity_y", FK::PixelVelocityY, -1, t_c);
      g_lo[r0 + 3] = -inf;
      g_hi[r0 + 3] = 0.0;
    }
    // Hand-over to tracking: q(t_f1) + qd(t_f1) / k within the margin-tightened limits, k the tracking
    // law's limit gain. It is the condition under which the law's rate bound near a position limit
    // (k times the distance to it) does not bind at t_f1, so the joint rates stay continuous there.
    lookahead = 1.0 / TrackingOptions{}.limit_gain;
    for (int j = 0; j < n; ++j) {
      row("terminal.lookahead[" + std::to_string(j) + "]", FK::Lookahead, j, T);
      g_lo[row_lookahead + j] = q_lo[j];
      g_hi[row_lookahead + j] = q_hi[j];
      linear[static_cast<size_t>(row_lookahead + j)] = true;
    }
    for (int v = 0; v < vias; ++v)
      for (size_t k = 0; k < collision_groups.size(); ++k) {
        row("via[" + std::to_string(v + 1) + "].collision." + collision::group_name(collision_groups[k]), FK::Collision, -1,
            (v + 1) * T / vias);
        g_lo[row_collision + v * static_cast<int>(collision_groups.size()) + static_cast<int>(k)] = 0.0;
        g_hi[row_collision + v * static_cast<int>(collision_groups.size()) + static_cast<int>(k)] = inf;
      }
    // Structure: linear rows touch the active basis functions of their own joint only.
    structure = {};
    for (int r = 0; r < ncon; ++r) {
      if (!linear[static_cast<size_t>(r)]) {
        for (int c = 0; c < nvar; ++c) {
          structure.rows.push_back(r);
          structure.cols.push_back(c);
        }
        continue;
      }
      if (r >= row_lookahead) {
        const int j = r - row_lookahead;
        for (int c = 0; c < nb; ++c) {
          structure.rows.push_back(r);
          structure.cols.push_back(j * nb + c);
        }
        continue;
      }
      const int v = (r - row_via) / rows_per_via;
      const int within = (r - row_via) % rows_per_via;
      const int j = within % n;
      const int deriv = within / n;
      double w[4];
      const int first = basis.weights((v + 1) * T / vias, T, deriv, w);
      for (int i = 0; i < 4; ++i) {
        const int c = first + i;
        if (c < 2) continue;  // c_0, c_1 are fixed by q(0), qd(0)
        structure.rows.push_back(r);
        structure.cols.push_back(j * nb + c - 2);
      }
    }
    jac_dense.setZero(ncon, nvar);
  }

  Eigen::MatrixXd control_points(const Eigen::VectorXd& x) const {
    return spline_points(x, scenario.q_init, Eigen::VectorXd::Zero(n));
  }

  // Integrates the base attitude over [0, T]; stores R and the sensitivity S at every camera node.
  void integrate_base(const Eigen::MatrixXd& C, bool derivatives, std::vector<Eigen::Matrix3d>& R_via,
                      std::vector<Eigen::MatrixXd>& S_via) {
    Eigen::Matrix3d R = scenario.H_IB0.R;
    Eigen::MatrixXd S = Eigen::MatrixXd::Zero(3, nvar);
    Eigen::MatrixXd dw = Eigen::MatrixXd::Zero(3, nvar);
    Eigen::VectorXd q, qd, qdd;
    R_via.clear();
    S_via.clear();
    const int per_via = steps / cams;
    for (int s = 0; s < steps; ++s) {
      const double t = (s + 0.5) * h;
      const Basis b = joint_state(C, t, q, qd, qdd);
      Eigen::Vector3d w;
      if (derivatives) {
        Eigen::Matrix<double, 3, Eigen::Dynamic> Aq(3, n), Aqd(3, n);
        ev.base_rate_with_jacobian(q, qd, w, Aq, Aqd);
        dw.setZero();
        for (int a = 0; a < 3; ++a) {
          chain(b, 0, Aq.row(a), dw.row(a));
          chain(b, 1, Aqd.row(a), dw.row(a));
        }
        const Eigen::Matrix3d E = so3::exp(h * w);
        S = E.transpose() * S + h * so3::right_jacobian(h * w) * dw;
      } else {
        w = ev.base_rate(q, qd);
      }
      R = R * so3::exp(h * w);
      if ((s + 1) % per_via == 0) {
        R_via.push_back(R);
        if (derivatives) S_via.push_back(S);
      }
    }
  }

  // Per pair group: the soft minimum (collision::group_soft_minimum, k = kCollisionSharpness) of
  // distance - margin over the group's pairs. One smooth row per group keeps the NLP small (every
  // pair is checked; most are far from their bound); s >= 0 implies every pair keeps its margin, at
  // a cost of at most log(pairs) / k when pairs tie (3.5 mm for two). With derivatives, ds/dtheta
  // (body-side base attitude perturbation) and ds/dq, the base position following the CoM condition
  // p_b = c0 - R c_B(q).
  void collision_rows(const Eigen::Matrix3d& R, const Eigen::VectorXd& q, const TargetState& tgt, bool terminal,
                      bool derivatives,
                      Eigen::Ref<Eigen::VectorXd> rows, Eigen::MatrixXd& d_theta, Eigen::MatrixXd& d_q) {
    const collision::CollisionModel& cm = *models.collision;
    dynamics::FreeFloatingData& kin = *collision_kin;
    dynamics::free_floating_kinematics(models.chaser, kin, q);
    const SE3 H_IB(R, c0 - R * kin.com);
    const collision::TargetPlacement target{tgt.H_IT, -1, SE3::Identity()};
    const auto G = static_cast<Eigen::Index>(collision_groups.size());
    if (derivatives) {
      d_theta.setZero(G, 3);
      d_q.setZero(G, n);
    }
    const Eigen::Matrix3d Rc = R * so3::hat(kin.com);
    Eigen::VectorXd w;
    for (Eigen::Index gi = 0; gi < G; ++gi) {
      // At t_f1 the terminal constraints fix the gripper at the pre-grasp pose, whose clearance to
      // G's ring is set by the geometry (4.45 cm with the default standoff): the pairs allowed
      // near the grasp are not held to their margin there (collision_counted[1]).
      const double s = collision::group_soft_minimum(cm, *collision_data, kin.data, H_IB, target,
                                                     collision_counted[terminal ? 1 : 0][static_cast<size_t>(gi)],
                                                     kCollisionSharpness, derivatives, derivatives ? &w : nullptr);
      if (!std::isfinite(s)) {  // every pair of the group is allowed here
        rows[gi] = 1.0;
        if (derivatives) w.setZero();
        continue;
      }
      rows[gi] = s;
      if (!derivatives) continue;
      for (Eigen::Index i = 0; i < w.size(); ++i) {
        if (w[i] == 0.0) continue;
        const Eigen::RowVector3d dp = collision_data->d_base.row(i).head<3>();
        d_theta.row(gi) += w[i] * (collision_data->d_base.row(i).tail<3>() + dp * Rc);
        d_q.row(gi) += w[i] * (collision_data->d_q.row(i) - dp * R * kin.com_q);
      }
    }
  }

  dynamics::SE3 pregrasp(const TargetState& st) const {
    SE3 H_IG;
    Eigen::Matrix<double, 6, 1> tw;
    dynamics::target_frame_motion(models.target, st, models.grasp_frame, H_IG, tw);
    return SE3(H_IG.R, H_IG.p - scenario.planner.pregrasp_standoff * H_IG.R.col(2));
  }

  void evaluate(const Eigen::VectorXd& x, bool derivatives, double& cost, Eigen::VectorXd& g,
                Eigen::VectorXd* grad, Eigen::VectorXd* jac_values, Eigen::MatrixXd* residual_jacobian) {
    const Eigen::MatrixXd C = control_points(x);
    std::vector<Eigen::Matrix3d> R_via;
    std::vector<Eigen::MatrixXd> S_via;
    integrate_base(C, derivatives, R_via, S_via);
    g.setZero(ncon);
    if (derivatives) {
      grad->setZero(nvar);
      jac_dense.setZero();
      if (residual_jacobian) residual_jacobian->setZero(static_cast<Eigen::Index>(gauss_t.size()), nvar);
    }
    Eigen::VectorXd q, qd, qdd;

    // Cost: integral of (tau^T qd)^2 = |r|^2 with r_k = sqrt(w_k) P_k (Gauss-Newton form).
    cost = 0.0;
    for (size_t k = 0; k < gauss_t.size(); ++k) {
      const Basis b = joint_state(C, gauss_t[k], q, qd, qdd);
      if (derivatives) {
        double P;
        Eigen::RowVectorXd dq(n), dqd(n), dqdd(n);
        ev.power_with_gradient(q, qd, qdd, P, dq, dqd, dqdd);
        cost += gauss_w[k] * P * P;
        Eigen::RowVectorXd dP = Eigen::RowVectorXd::Zero(nvar);
        chain(b, 0, dq, dP);
        chain(b, 1, dqd, dP);
        chain(b, 2, dqdd, dP);
        *grad += (2.0 * gauss_w[k] * P) * dP.transpose();
        if (residual_jacobian) residual_jacobian->row(static_cast<Eigen::Index>(k)) = std::sqrt(gauss_w[k]) * dP;
      } else {
        const Eigen::VectorXd tau = ev.torque(q, qd, qdd);
        const double P = tau.dot(qd);
        cost += gauss_w[k] * P * P;
      }
    }

    // Camera points (Eqs. 8-10); every (cams / vias)-th is a via point with the joint limits, and the
    // last is t_f1, which also carries the terminal constraints.
    const int cams_per_via = cams / vias;
    for (int c = 0; c < cams; ++c) {
      const double t = (c + 1) * T / cams;
      const Basis b = joint_state(C, t, q, qd, qdd);
      const bool via = (c + 1) % cams_per_via == 0;
      const int v = (c + 1) / cams_per_via - 1;
      const int r0 = row_via + v * rows_per_via;
      const int rc = row_camera + 4 * c;
      const TargetState& tgt = target_at_cam[static_cast<size_t>(c)];
      detail::PointOutputs out;
      detail::PointJacobian J;
      ev.point_outputs(R_via[static_cast<size_t>(c)], c0, q, qd, qdd, tgt, scenario.planner.pitch_mid,
                       pregrasp(tgt), derivatives ? &J : nullptr, out, via);
      if (via) {
        g.segment(r0, n) = q;
        g.segment(r0 + n, n) = qd;
        g.segment(r0 + 2 * n, n) = out.tau;
      }
      g[rc] = out.fov;
      g[rc + 1] = out.depth;
      const double kx2 = pixel_bound[0] * pixel_bound[0], ky2 = pixel_bound[1] * pixel_bound[1];
      g[rc + 2] = out.rel_vx * out.rel_vx - kx2 * out.depth * out.depth;
      g[rc + 3] = out.rel_vy * out.rel_vy - ky2 * out.depth * out.depth;
      if (derivatives)  // the point Jacobian's rows 2, 3 are d rel_v; row 1 is d depth
        for (Eigen::MatrixXd* D : {&J.via_theta, &J.via_q, &J.via_qd}) {
          D->row(2) = 2.0 * out.rel_vx * D->row(2) - (2.0 * kx2 * out.depth) * D->row(1);
          D->row(3) = 2.0 * out.rel_vy * D->row(3) - (2.0 * ky2 * out.depth) * D->row(1);
        }
      const bool terminal = (c == cams - 1);
      if (terminal) {
        g.segment(row_terminal, 12) = out.terminal;
        g.segment(row_lookahead, n) = q + lookahead * qd;
        if (derivatives)
          for (int j = 0; j < n; ++j) {
            Eigen::RowVectorXd e = Eigen::RowVectorXd::Zero(n);
            e[j] = 1.0;
            chain(b, 0, e, jac_dense.row(row_lookahead + j));
            chain(b, 1, lookahead * e, jac_dense.row(row_lookahead + j));
          }
      }
      Eigen::MatrixXd col_theta, col_q;
      const int rcol = row_collision + v * static_cast<int>(collision_groups.size());
      if (via && !collision_groups.empty())
        collision_rows(R_via[static_cast<size_t>(c)], q, tgt, terminal, derivatives,
                       g.segment(rcol, static_cast<int>(collision_groups.size())), col_theta, col_q);
      if (!derivatives) continue;
      const Eigen::MatrixXd& S = S_via[static_cast<size_t>(c)];
      auto add_rows = [&](int row, const Eigen::MatrixXd& d_theta, const Eigen::MatrixXd& d_q,
                          const Eigen::MatrixXd& d_qd, const Eigen::MatrixXd* d_qdd) {
        for (Eigen::Index a = 0; a < d_q.rows(); ++a) {
          auto r = jac_dense.row(row + static_cast<int>(a));
          r += d_theta.row(a) * S;
          chain(b, 0, d_q.row(a), r);
          chain(b, 1, d_qd.row(a), r);
          if (d_qdd) chain(b, 2, d_qdd->row(a), r);
        }
      };
      if (via && !collision_groups.empty())
        add_rows(rcol, col_theta, col_q, Eigen::MatrixXd::Zero(col_q.rows(), n), nullptr);
      if (via) {
        for (int j = 0; j < n; ++j) {
          Eigen::RowVectorXd e = Eigen::RowVectorXd::Zero(n);
          e[j] = 1.0;
          chain(b, 0, e, jac_dense.row(r0 + j));
          chain(b, 1, e, jac_dense.row(r0 + n + j));
        }
        add_rows(r0 + 2 * n, Eigen::MatrixXd::Zero(n, 3), J.tau_q, J.tau_qd, &J.tau_qdd);
      }
      add_rows(rc, J.via_theta, J.via_q, J.via_qd, nullptr);
      if (terminal) add_rows(row_terminal, J.term_theta, J.term_q, J.term_qd, nullptr);
    }
    if (derivatives) {
      for (size_t k = 0; k < structure.rows.size(); ++k)
        (*jac_values)[static_cast<Eigen::Index>(k)] = jac_dense(structure.rows[k], structure.cols[k]);
    }
  }
};

ApproachProblem::ApproachProblem(const Scenario& scenario, const ScenarioModels& models,
                                 const Eigen::Vector3d& omega_T0)
    : impl_(std::make_unique<Impl>(scenario, models, omega_T0)) {}
ApproachProblem::~ApproachProblem() = default;

int ApproachProblem::num_variables() const { return impl_->nvar; }
int ApproachProblem::num_constraints() const { return impl_->ncon; }
void ApproachProblem::constraint_bounds(Eigen::VectorXd& lower, Eigen::VectorXd& upper) const {
  lower = impl_->g_lo;
  upper = impl_->g_hi;
}
const std::vector<std::string>& ApproachProblem::constraint_names() const { return impl_->names; }
const std::vector<ConstraintRow>& ApproachProblem::constraint_rows() const { return impl_->row_info; }
const JacobianStructure& ApproachProblem::jacobian_structure() const { return impl_->structure; }
const std::vector<bool>& ApproachProblem::linear_rows() const { return impl_->linear; }
double ApproachProblem::duration() const { return impl_->T; }

int ApproachProblem::num_cost_residuals() const { return static_cast<int>(impl_->gauss_t.size()); }

void ApproachProblem::evaluate(const Eigen::VectorXd& x, bool derivatives, double& cost,
                               Eigen::VectorXd& g, Eigen::VectorXd* grad,
                               Eigen::VectorXd* jac_values, Eigen::MatrixXd* residual_jacobian) {
  if (x.size() != impl_->nvar) throw Error("approach problem: wrong number of variables");
  if (derivatives && (!grad || !jac_values))
    throw Error("approach problem: derivative outputs missing");
  if (derivatives) {
    grad->resize(impl_->nvar);
    jac_values->resize(static_cast<Eigen::Index>(impl_->structure.rows.size()));
  }
  impl_->evaluate(x, derivatives, cost, g, grad, jac_values, derivatives ? residual_jacobian : nullptr);
}

Eigen::VectorXd ApproachProblem::fit_parameters(const Eigen::VectorXd& t, const Eigen::MatrixXd& q) const {
  const Impl& m = *impl_;
  if (q.rows() != m.n || q.cols() != t.size() || t.size() < m.nb)
    throw Error("approach problem: fit_parameters needs n x K samples with K >= " + std::to_string(m.nb) +
                    " (got " + std::to_string(q.rows()) + " x " + std::to_string(q.cols()) + ", " +
                    std::to_string(t.size()) + " times)",
                ErrorKind::Usage);
  // q(t) is affine in x and each joint depends on its own parameters only.
  const auto K = t.size();
  Eigen::VectorXd qq, qd, qdd;
  const Eigen::MatrixXd C0 = m.control_points(Eigen::VectorXd::Zero(m.nvar));
  Eigen::MatrixXd offset(m.n, K);
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(K, m.nb);
  for (Eigen::Index k = 0; k < K; ++k) {
    const double tk = std::clamp(t[k], 0.0, m.T);
    const auto b = m.joint_state(C0, tk, qq, qd, qdd);
    offset.col(k) = qq;
    for (int i = 0; i < 4; ++i) {
      const int p = m.param_of(b.first + i);
      if (p >= 0) A(k, p) += b.w[0][i];
    }
  }
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(A);
  Eigen::VectorXd x(m.nvar);
  for (int j = 0; j < m.n; ++j) {
    const Eigen::VectorXd rhs = (q.row(j) - offset.row(j)).transpose();
    x.segment(j * m.nb, m.nb) = qr.solve(rhs);
  }
  return x;
}

Eigen::MatrixXd ApproachProblem::control_points(const Eigen::VectorXd& x) const {
  return impl_->control_points(x);
}

dynamics::SE3 ApproachProblem::pregrasp_pose(double t) const {
  const TargetState s0 = target_initial_state(impl_->scenario, impl_->omega_T0);
  return impl_->pregrasp(dynamics::propagate_target(impl_->models.target, s0, t));
}

namespace {

using detail::splitmix_uniform;


// Damped least squares on the fixed-base Jacobian towards the pose P, clamped to [lo, hi] after every
// step; returns the final pose error norm (position m + rotation rad).
double clamped_ik(const dynamics::Model& model, dynamics::Data& d, const SE3& H_IB, int ee, const SE3& P,
                  const Eigen::VectorXd& lo, const Eigen::VectorXd& hi, Eigen::VectorXd& q) {
  const int n = model.n_joints;
  double err = INFINITY;
  for (int it = 0; it < 500; ++it) {
    dynamics::forward_kinematics(model, d, H_IB, q);
    const SE3& E = d.frame_pose[static_cast<size_t>(ee)];
    Eigen::Matrix<double, 6, 1> e;
    e.head<3>() = P.p - E.p;
    const Eigen::AngleAxisd aa(P.R * E.R.transpose());
    e.tail<3>() = aa.axis() * aa.angle();
    err = e.norm();
    if (err < 1e-10) break;
    dynamics::frame_jacobian(model, d, ee);
    const Eigen::MatrixXd J = d.J.rightCols(n);
    const double lambda = 0.05;
    const Eigen::Matrix<double, 6, 6> A =
        J * J.transpose() + lambda * lambda * Eigen::Matrix<double, 6, 6>::Identity();
    Eigen::VectorXd dq = J.transpose() * A.ldlt().solve(e);
    const double step = dq.cwiseAbs().maxCoeff();
    if (step > 0.2) dq *= 0.2 / step;
    q = (q + dq).cwiseMax(lo).cwiseMin(hi);
  }
  return err;
}

}  // namespace

Eigen::VectorXd ApproachProblem::initial_guess() const { return initial_guesses(1).front(); }

std::vector<Eigen::VectorXd> ApproachProblem::pregrasp_configurations(int count) const {
  const Impl& m = *impl_;
  const dynamics::Model& model = m.models.chaser;
  const SE3 P = pregrasp_pose(m.T);
  dynamics::Data d(model);
  const int ee = m.models.end_effector_frame;
  // IK of the pre-grasp pose at t_f1 with the base held at its initial pose, from q_in and from
  // deterministic pseudo-random starts within the limits (splitmix64 of the scenario seed, so the
  // guesses are the same on every platform): a start from q_in alone often ends on a joint limit
  // when the branch it follows leaves the range. The converged solutions, nearest q_in first, one
  // per configuration (closer than kDistinct rad to an earlier one: the same), are the end points.
  std::uint64_t state = m.scenario.planner.seed;
  auto uniform = [&state]() { return splitmix_uniform(state); };
  constexpr int kStarts = 24;
  constexpr double kConverged = 1e-8;
  constexpr double kDistinct = 0.1;
  struct Candidate {
    Eigen::VectorXd q;
    double err, dist;
  };
  std::vector<Candidate> all;
  for (int start = 0; start <= kStarts; ++start) {
    Eigen::VectorXd q = m.scenario.q_init;
    if (start > 0)
      for (int j = 0; j < m.n; ++j) q[j] = m.q_lo[j] + uniform() * (m.q_hi[j] - m.q_lo[j]);
    const double err = clamped_ik(model, d, m.scenario.H_IB0, ee, P, m.q_lo, m.q_hi, q);
    all.push_back({q, err, (q - m.scenario.q_init).norm()});
  }
  // Converged ones first, nearest q_in first; without any, the least error (stable: start order
  // breaks ties).
  const bool any = std::any_of(all.begin(), all.end(), [&](const Candidate& c) { return c.err < kConverged; });
  std::stable_sort(all.begin(), all.end(), [&](const Candidate& a, const Candidate& b) {
    const bool ca = a.err < kConverged, cb = b.err < kConverged;
    if (ca != cb) return ca;
    return ca ? a.dist < b.dist : a.err < b.err;
  });
  std::vector<Eigen::VectorXd> ends;
  for (const Candidate& c : all) {
    if (static_cast<int>(ends.size()) >= std::max(1, count)) break;
    if (any && !(c.err < kConverged)) break;
    if (std::any_of(ends.begin(), ends.end(), [&](const Eigen::VectorXd& e) { return (e - c.q).norm() < kDistinct; }))
      continue;
    ends.push_back(c.q);
  }
  return ends;
}

Eigen::VectorXd ApproachProblem::blend_to(const Eigen::VectorXd& q_end, const Eigen::VectorXd& bump) const {
  const Impl& m = *impl_;
  // Smooth blend q_in -> q_f with zero start velocity, sampled at the Greville abscissae, plus
  // bump * sin(pi u) (zero at both ends), clamped to the margin-tightened limits.
  Eigen::VectorXd x(m.nvar);
  for (int l = 0; l < m.nb; ++l) {
    const double u = m.basis.greville_fraction(l + 2);
    const double s = u * u * (3.0 - 2.0 * u);
    Eigen::VectorXd c = m.scenario.q_init + s * (q_end - m.scenario.q_init);
    if (bump.size() == m.n) c += std::sin(M_PI * u) * bump;
    for (int j = 0; j < m.n; ++j) x[j * m.nb + l] = std::clamp(c[j], m.q_lo[j], m.q_hi[j]);
  }
  return x;
}

Eigen::VectorXd ApproachProblem::follow_path(const std::vector<Eigen::VectorXd>& waypoints) const {
  const Impl& m = *impl_;
  if (waypoints.empty() || std::any_of(waypoints.begin(), waypoints.end(), [&](const Eigen::VectorXd& w) {
        return w.size() != m.n;
      }))
    throw Error("approach problem: follow_path needs waypoints of " + std::to_string(m.n) + " joints", ErrorKind::Usage);
  std::vector<double> s{0.0};
  for (size_t i = 1; i < waypoints.size(); ++i) s.push_back(s.back() + (waypoints[i] - waypoints[i - 1]).norm());
  const double L = s.back();
  Eigen::VectorXd x(m.nvar);
  for (int l = 0; l < m.nb; ++l) {
    const double u = m.basis.greville_fraction(l + 2);
    const double at = L * u * u * (3.0 - 2.0 * u);
    size_t k = 1;
    while (k + 1 < s.size() && s[k] < at) ++k;
    Eigen::VectorXd c = waypoints.back();
    if (waypoints.size() > 1 && s[k] > s[k - 1]) {
      const double f = std::clamp((at - s[k - 1]) / (s[k] - s[k - 1]), 0.0, 1.0);
      c = waypoints[k - 1] + f * (waypoints[k] - waypoints[k - 1]);
    }
    for (int j = 0; j < m.n; ++j) x[j * m.nb + l] = std::clamp(c[j], m.q_lo[j], m.q_hi[j]);
  }
  return x;
}

Eigen::VectorXd ApproachProblem::perturbed_guess(const Eigen::VectorXd& q_end, double scale, std::uint64_t& rng) const {
  const Impl& m = *impl_;
  // Normal deviates by Box-Muller from the splitmix64 stream.
  auto normal = [&rng]() {
    const double u1 = 1.0 - splitmix_uniform(rng), u2 = splitmix_uniform(rng);
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
  };
  Eigen::VectorXd end = q_end, bump(m.n);
  for (int j = 0; j < m.n; ++j) end[j] = std::clamp(q_end[j] + 0.5 * scale * normal(), m.q_lo[j], m.q_hi[j]);
  for (int j = 0; j < m.n; ++j) bump[j] = scale * normal();
  return blend_to(end, bump);
}

std::vector<Eigen::VectorXd> ApproachProblem::initial_guesses(int count) const {
  std::vector<Eigen::VectorXd> guesses;
  for (const Eigen::VectorXd& q : pregrasp_configurations(count)) guesses.push_back(blend_to(q));
  return guesses;
}

std::vector<ApproachSample> ApproachProblem::sample(const Eigen::VectorXd& x,
                                                    const std::vector<double>& times) {
  Impl& m = *impl_;
  const Eigen::MatrixXd C = m.control_points(x);
  std::vector<ApproachSample> out;
  const TargetState s0 = target_initial_state(m.scenario, m.omega_T0);
  // Same midpoint attitude integration as evaluate(); samples between nodes integrate a partial
  // step from the preceding node.
  Eigen::Matrix3d R = m.scenario.H_IB0.R;
  double t_node = 0.0;
  Eigen::VectorXd q, qd, qdd;
  auto advance = [&](double t_to) {
    while (t_node + m.h <= t_to + 1e-12) {
      m.joint_state(C, t_node + 0.5 * m.h, q, qd, qdd);
      R = R * so3::exp(m.h * m.ev.base_rate(q, qd));
      t_node += m.h;
    }
  };
  for (double t : times) {
    if (t < t_node - 1e-12) {  // times must ascend; restart otherwise
      R = m.scenario.H_IB0.R;
      t_node = 0.0;
    }
    advance(t);
    Eigen::Matrix3d Rt = R;
    const double rest = t - t_node;
    if (rest > 1e-12) {
      m.joint_state(C, t_node + 0.5 * rest, q, qd, qdd);
      Rt = R * so3::exp(rest * m.ev.base_rate(q, qd));
    }
    ApproachSample smp;
    smp.t = t;
    m.joint_state(C, t, smp.q, smp.qd, smp.qdd);
    const TargetState tgt = dynamics::propagate_target(m.models.target, s0, t);
    detail::PointOutputs po;
    m.ev.point_outputs(Rt, m.c0, smp.q, smp.qd, smp.qdd, tgt, m.scenario.planner.pitch_mid,
                       m.pregrasp(tgt), nullptr, po);
    smp.tau = po.tau;
    smp.H_IB = po.H_IB;
    smp.H_IE = po.H_IE;
    smp.ee_twist = po.ee_twist;
    smp.H_IT = tgt.H_IT;
    dynamics::target_frame_motion(m.models.target, tgt, m.models.grasp_frame, smp.H_IG, smp.grasp_twist);
    smp.pitch = po.pitch;
    smp.depth = po.depth;
    smp.pixel_vx = po.pixel_vx;
    smp.pixel_vy = po.pixel_vy;
    out.push_back(smp);
  }
  return out;
}

}  // namespace tumblegrasp::planner
