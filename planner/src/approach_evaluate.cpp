// The approach NLP's evaluation: the base-attitude integration with its sensitivity, the cost and
// the constraints with exact first derivatives.
#include "approach_impl.hpp"
#include "tracking_steps.hpp"

#include <limits>

namespace tumblegrasp::planner {

void ApproachProblem::Impl::integrate_base(Work& work, const Eigen::MatrixXd& C, bool derivatives,
                                           std::vector<Eigen::Matrix3d>& R_via, std::vector<Eigen::MatrixXd>& S_via,
                                           std::vector<BaseStep>* base_steps) const {
  detail::Evaluators& ev = work.ev;
  Eigen::Matrix3d R = scenario.H_IB0.R;
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(3, nvar);
  Eigen::MatrixXd dw = Eigen::MatrixXd::Zero(3, nvar);
  Eigen::VectorXd q, qd, qdd;
  R_via.clear();
  S_via.clear();
  if (base_steps) base_steps->assign(static_cast<size_t>(steps), BaseStep{});
  const int per_via = steps / cams;
  for (int s = 0; s < steps; ++s) {
    const Basis b = joint_state(C, (s + 0.5) * h, q, qd, qdd);
    // Zero momentum: the body rate is a function of (q, qd) alone, so the midpoint rule needs one rate.
    auto rate = [&](const Eigen::Matrix3d&, const Eigen::MatrixXd*, Eigen::MatrixXd* dw_dx) -> Eigen::Vector3d {
      if (dw_dx == nullptr) return ev.base_rate(q, qd);
      Eigen::Vector3d w;
      Eigen::Matrix<double, 3, Eigen::Dynamic> Aq(3, n), Aqd(3, n);
      ev.base_rate_with_jacobian(q, qd, w, Aq, Aqd);
      dw_dx->setZero(3, nvar);
      for (int a = 0; a < 3; ++a) {
        chain(b, 0, Aq.row(a), dw_dx->row(a));
        chain(b, 1, Aqd.row(a), dw_dx->row(a));
      }
      if (base_steps) {
        BaseStep& st = (*base_steps)[static_cast<size_t>(s)];
        st.b = b;
        st.q = q;
        st.qd = qd;
        st.w = w;
        st.Aq = Aq;
        st.Aqd = Aqd;
        st.dw = *dw_dx;
      }
      return w;
    };
    so3::midpoint_step(R, derivatives ? &S : nullptr, h, false, rate, &dw);
    if ((s + 1) % per_via == 0) {
      R_via.push_back(R);
      if (derivatives) S_via.push_back(S);
    }
  }
}

void ApproachProblem::Impl::collision_rows(Work& work, int via, const Eigen::Matrix3d& R, const Eigen::VectorXd& q,
                                           const TargetState& tgt, bool terminal, bool derivatives,
                                           Eigen::Ref<Eigen::VectorXd> rows, Eigen::MatrixXd& d_theta,
                                           Eigen::MatrixXd& d_q) const {
  const collision::CollisionModel& cm = *models.collision;
  dynamics::FreeFloatingData& kin = *work.collision_kin;
  collision::CollisionData* const collision_data = work.collision_data.get();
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
    const auto& counted = collision_counted[terminal ? 1 : 0][static_cast<size_t>(gi)];
    const detail::CollisionReuse reuse = derivatives ? work.collision_reuse : detail::CollisionReuse::Exact;
    const auto slot = static_cast<size_t>(via * G + gi);
    if (reuse == detail::CollisionReuse::Record && work.frozen_groups.size() <= slot)
      work.frozen_groups.resize(static_cast<size_t>(vias * G));
    if (reuse == detail::CollisionReuse::Replay && work.frozen_groups.size() <= slot)
      throw Error("approach problem: collision rows replayed before they were recorded", ErrorKind::Usage);
    double s;
    if (reuse == detail::CollisionReuse::Replay) {
      s = collision::frozen_group_soft_minimum(cm, *collision_data, work.frozen_groups[slot], kin.data, H_IB, target,
                                               kCollisionSharpness, derivatives, derivatives ? &w : nullptr);
    } else {
      s = collision::group_soft_minimum(cm, *collision_data, kin.data, H_IB, target, counted, kCollisionSharpness,
                                        derivatives, derivatives ? &w : nullptr);
      if (reuse == detail::CollisionReuse::Record)
        collision::freeze_group(cm, *collision_data, kin.data, H_IB, target, work.frozen_groups[slot]);
    }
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

double ApproachProblem::Impl::cost_integral(detail::Evaluators& ev, const Eigen::MatrixXd& C, bool derivatives,
                                            Eigen::VectorXd* grad, Eigen::MatrixXd* residual_jacobian) const {
  Eigen::VectorXd q, qd, qdd;
  double cost = 0.0;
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
  return cost;
}

void ApproachProblem::Impl::start_rows(Work& work, const Eigen::MatrixXd& C, const Eigen::VectorXd& x, bool derivatives,
                                       Eigen::VectorXd& g) const {
  Eigen::VectorXd q, qd, qdd;
  const Basis b = joint_state(C, 0.0, q, qd, qdd);
  if (!derivatives) {
    g.segment(row_start, n) = work.ev.torque(q, qd, qdd);
  } else {
    Eigen::VectorXd tau;
    Eigen::MatrixXd Tq, Tqd, Tqdd;
    work.ev.torque_with_jacobian(q, qd, qdd, tau, Tq, Tqd, Tqdd);
    g.segment(row_start, n) = tau;
    for (int a = 0; a < n; ++a) {
      auto r = work.jac_dense.row(row_start + a);
      chain(b, 0, Tq.row(a), r);
      chain(b, 1, Tqd.row(a), r);
      chain(b, 2, Tqdd.row(a), r);
    }
  }
  control_point_values(row_ctrl, x, g, derivatives ? &work.jac_dense : nullptr);
}

void ApproachProblem::Impl::camera_rows(const detail::PointOutputs& out, int rc, Eigen::VectorXd& g,
                                        detail::PointJacobian* J) const {
  g[rc] = out.fov;
  g[rc + 1] = out.depth;
  const double kx2 = pixel_bound[0] * pixel_bound[0], ky2 = pixel_bound[1] * pixel_bound[1];
  g[rc + 2] = out.rel_vx * out.rel_vx - kx2 * out.depth * out.depth;
  g[rc + 3] = out.rel_vy * out.rel_vy - ky2 * out.depth * out.depth;
  if (J)  // the point Jacobian's rows 2, 3 are d rel_v; row 1 is d depth
    for (Eigen::MatrixXd* D : {&J->via_theta, &J->via_q, &J->via_qd}) {
      D->row(2) = 2.0 * out.rel_vx * D->row(2) - (2.0 * kx2 * out.depth) * D->row(1);
      D->row(3) = 2.0 * out.rel_vy * D->row(3) - (2.0 * ky2 * out.depth) * D->row(1);
    }
}

void ApproachProblem::Impl::terminal_rows(const detail::PointOutputs& out, const Basis& b, const Eigen::VectorXd& q,
                                          const Eigen::VectorXd& qd, bool derivatives, Eigen::VectorXd& g,
                                          Eigen::MatrixXd& jac_dense) const {
  g.segment(row_terminal, 12) = out.terminal;
  g.segment(row_lookahead, n) = q + lookahead * qd;
  if (derivatives) {
    chain_joint_rows(b, 0, 1.0, row_lookahead, jac_dense);
    chain_joint_rows(b, 1, lookahead, row_lookahead, jac_dense);
  }
}

bool ApproachProblem::Impl::tracking_values(Work& work, const Eigen::Matrix3d& R, const Eigen::VectorXd& q,
                                            const Eigen::VectorXd& qd, Eigen::Ref<Eigen::VectorXd> rows) const {
  if (!work.tracking)
    work.tracking = std::make_unique<detail::TrackingPredictor>(scenario, models, target_at_cam.back(), c0,
                                                                scenario.planner.approach.tracking_prediction_step);
  Eigen::MatrixXd& r = work.tracking_qd;
  if (!work.tracking->run(R, q, qd, r)) {
    rows.setConstant(std::numeric_limits<double>::quiet_NaN());
    return false;
  }
  for (int j = 0; j < n; ++j) {
    // Soft maximum of +-qd_j / qd_max_j over the nodes: above the largest |qd_j| / qd_max_j by at
    // most log(2 nodes) / kTrackingRowSharpness.
    r.row(j) /= nominal_rate[j];
    const double top = r.row(j).cwiseAbs().maxCoeff();
    const double sum = (detail::kTrackingRowSharpness * (r.row(j).array() - top)).exp().sum() +
                       (detail::kTrackingRowSharpness * (-r.row(j).array() - top)).exp().sum();
    rows[j] = top + std::log(sum) / detail::kTrackingRowSharpness;
  }
  return true;
}

void ApproachProblem::Impl::tracking_rows(Work& work, const Basis& b, const Eigen::Matrix3d& R,
                                          const Eigen::VectorXd& q, const Eigen::VectorXd& qd, const Eigen::MatrixXd* S,
                                          Eigen::VectorXd& g) const {
  if (tracking_count == 0) return;
  auto rows = g.segment(row_tracking, n);
  const bool ok = tracking_values(work, R, q, qd, rows);
  if (S == nullptr || !ok) return;
  const double f = scenario.planner.approach.tracking_rate_fraction;
  if (rows.maxCoeff() < kTrackingGate * f) return;  // far from binding (header)
  // Central differences in the end state: the attitude (right perturbation, as S), q and qd (forward
  // differences left the repair's approach at Ipopt's acceptable level: docs/planner.md). A failed
  // prediction makes its columns NaN, which the solver refuses as an evaluation error.
  constexpr double kStep = 1e-5;
  Eigen::MatrixXd d_theta(n, 3), d_q(n, n), d_qd(n, n);
  Eigen::VectorXd yp(n), ym(n), qx = q, qdx = qd;
  for (int a = 0; a < 3; ++a) {
    tracking_values(work, R * so3::exp(kStep * Eigen::Vector3d::Unit(a)), q, qd, yp);
    tracking_values(work, R * so3::exp(-kStep * Eigen::Vector3d::Unit(a)), q, qd, ym);
    d_theta.col(a) = (yp - ym) / (2.0 * kStep);
  }
  // Column j of d_out: the rows' central difference in entry j of v (qx or qdx, the others as given).
  auto joint_column = [&](Eigen::VectorXd& v, const Eigen::VectorXd& v0, int j, Eigen::MatrixXd& d_out) {
    v[j] = v0[j] + kStep;
    tracking_values(work, R, qx, qdx, yp);
    v[j] = v0[j] - kStep;
    tracking_values(work, R, qx, qdx, ym);
    v[j] = v0[j];
    d_out.col(j) = (yp - ym) / (2.0 * kStep);
  };
  for (int j = 0; j < n; ++j) {
    joint_column(qx, q, j, d_q);
    joint_column(qdx, qd, j, d_qd);
  }
  add_point_rows(work.jac_dense, row_tracking, b, *S, d_theta, d_q, d_qd, nullptr);
}

void ApproachProblem::Impl::add_point_rows(Eigen::MatrixXd& jac_dense, int row, const Basis& b,
                                           const Eigen::MatrixXd& S, const Eigen::MatrixXd& d_theta,
                                           const Eigen::MatrixXd& d_q, const Eigen::MatrixXd& d_qd,
                                           const Eigen::MatrixXd* d_qdd) const {
  for (Eigen::Index a = 0; a < d_q.rows(); ++a) {
    auto r = jac_dense.row(row + static_cast<int>(a));
    r += d_theta.row(a) * S;
    chain(b, 0, d_q.row(a), r);
    chain(b, 1, d_qd.row(a), r);
    if (d_qdd) chain(b, 2, d_qdd->row(a), r);
  }
}

void ApproachProblem::Impl::camera_point_rows(Work& work, const Eigen::MatrixXd& C, const Eigen::Matrix3d& R,
                                              const Eigen::MatrixXd* S, int c, Eigen::VectorXd& g) const {
  const bool derivatives = S != nullptr;
  Eigen::MatrixXd& jac_dense = work.jac_dense;
  Eigen::VectorXd q, qd, qdd;
  const int cams_per_via = cams / vias;
  const double t = (c + 1) * T / cams;
  const Basis b = joint_state(C, t, q, qd, qdd);
  const bool via = (c + 1) % cams_per_via == 0;
  const int v = (c + 1) / cams_per_via - 1;
  const int r0 = row_via + v * rows_per_via;
  const int rc = row_camera + 4 * c;
  const TargetState& tgt = target_at_cam[static_cast<size_t>(c)];
  detail::PointOutputs out;
  detail::PointJacobian J;
  work.ev.point_outputs(R, c0, q, qd, qdd, tgt, scenario.planner.pitch_mid, pregrasp(tgt), derivatives ? &J : nullptr,
                        out, via);
  if (via) {
    g.segment(r0, n) = qd;
    g.segment(r0 + n, n) = out.tau;
  }
  camera_rows(out, rc, g, derivatives ? &J : nullptr);
  const bool terminal = (c == cams - 1);
  if (terminal) {
    terminal_rows(out, b, q, qd, derivatives, g, jac_dense);
    tracking_rows(work, b, R, q, qd, S, g);
  }
  Eigen::MatrixXd col_theta, col_q;
  const int groups = static_cast<int>(collision_groups.size());
  const int rcol = row_collision + v * groups;
  if (via && groups > 0)
    collision_rows(work, v, R, q, tgt, terminal, derivatives, g.segment(rcol, groups), col_theta, col_q);
  if (!derivatives) return;
  if (via && groups > 0)
    add_point_rows(jac_dense, rcol, b, *S, col_theta, col_q, Eigen::MatrixXd::Zero(col_q.rows(), n), nullptr);
  if (via) {
    chain_joint_rows(b, 1, 1.0, r0, jac_dense);
    add_point_rows(jac_dense, r0 + n, b, *S, Eigen::MatrixXd::Zero(n, 3), J.tau_q, J.tau_qd, &J.tau_qdd);
  }
  add_point_rows(jac_dense, rc, b, *S, J.via_theta, J.via_q, J.via_qd, nullptr);
  if (terminal) add_point_rows(jac_dense, row_terminal, b, *S, J.term_theta, J.term_q, J.term_qd, nullptr);
}

void ApproachProblem::Impl::evaluate(Work& work, const Eigen::VectorXd& x, bool derivatives, double& cost,
                                     Eigen::VectorXd& g, Eigen::VectorXd* grad, Eigen::VectorXd* jac_values,
                                     Eigen::MatrixXd* residual_jacobian) const {
  const Eigen::MatrixXd C = control_points(x);
  std::vector<Eigen::Matrix3d> R_via;
  std::vector<Eigen::MatrixXd> S_via;
  integrate_base(work, C, derivatives, R_via, S_via);
  g.setZero(ncon);
  if (derivatives) {
    grad->setZero(nvar);
    work.jac_dense.setZero();
    if (residual_jacobian) residual_jacobian->setZero(num_cost_residuals(), nvar);
  }
  // Cost: integral of (tau^T qd)^2 = |r|^2 with r_k = sqrt(w_k) P_k (Gauss-Newton form).
  cost = cost_integral(work.ev, C, derivatives, grad, residual_jacobian);
  start_rows(work, C, x, derivatives, g);
  // Camera points (Eqs. 8-10); every (cams / vias)-th is a via point with the joint limits, and the
  // last is t_f1, which also carries the terminal constraints.
  for (int c = 0; c < cams; ++c) {
    const auto i = static_cast<size_t>(c);
    camera_point_rows(work, C, R_via[i], derivatives ? &S_via[i] : nullptr, c, g);
  }
  if (derivatives) jacobian_values(work.jac_dense, *jac_values);
}

}  // namespace tumblegrasp::planner
