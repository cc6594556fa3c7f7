// The rigidization NLP's evaluation: the base-attitude integration with its sensitivity (the
// momentum in B depends on the attitude), the cost and the constraints with exact first
// derivatives.
#include <algorithm>
#include <cmath>

#include "rigidization_impl.hpp"
#include "tumblegrasp/core/so3_integrate.hpp"

namespace tumblegrasp::planner {

Eigen::MatrixXd RigidizationProblem::Impl::rate_derivative(const detail::RateJacobian& J, const Basis& b,
                                                           const Eigen::MatrixXd& S) const {
  Eigen::MatrixXd dw = J.theta * S;
  for (int a = 0; a < 3; ++a) {
    chain(b, 0, J.q.row(a), dw.row(a));
    chain(b, 1, J.qd.row(a), dw.row(a));
  }
  return dw;
}

void RigidizationProblem::Impl::integrate(const Eigen::MatrixXd& C, bool derivatives, Trajectory& tr,
                                          detail::MomentumEvaluators& e) const {
  Eigen::Matrix3d R = start.H_IB.R;
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(3, nvar);
  tr.R.assign(1, R);
  tr.S.clear();
  tr.w.clear();
  tr.dw.clear();
  if (derivatives) tr.S.push_back(S);
  Eigen::VectorXd q, qd, qdd;
  for (int s = 0; s < steps; ++s) {
    const Basis b = joint_state(C, (s + 0.5) * h, q, qd, qdd);
    e.prepare_rate(q, qd, derivatives);
    // The rate depends on the attitude (the momentum is fixed in I), so the midpoint rule takes
    // two.
    auto rate = [&](const Eigen::Matrix3d& Rs, const Eigen::MatrixXd* Ss, Eigen::MatrixXd* dw_dx) {
      if (dw_dx == nullptr) return e.rate(Rs, momentum, nullptr);
      detail::RateJacobian J;
      const Eigen::Vector3d w = e.rate(Rs, momentum, &J);
      *dw_dx = rate_derivative(J, b, *Ss);
      return w;
    };
    Eigen::MatrixXd dw;
    const Eigen::Vector3d w = so3::midpoint_step(R, derivatives ? &S : nullptr, h, true, rate, &dw);
    if (derivatives) {
      tr.dw.push_back(std::move(dw));
      tr.S.push_back(S);
    }
    tr.w.push_back(w);
    tr.R.push_back(R);
  }
}

void RigidizationProblem::Impl::attitude_at(const Trajectory& tr, double t, bool derivatives, Eigen::Matrix3d& R,
                                            Eigen::MatrixXd* S) const {
  int k = static_cast<int>(std::floor(t / h));
  k = std::clamp(k, 0, steps - 1);
  const double tau = t - k * h;
  const auto kk = static_cast<size_t>(k);
  R = tr.R[kk];
  if (derivatives) *S = tr.S[kk];
  so3::advance(R, derivatives ? S : nullptr, tau, tr.w[kk], derivatives ? &tr.dw[kk] : nullptr);
}

void RigidizationProblem::Impl::collision_rows(Work& ws, int v, const Basis& b, const Eigen::VectorXd& q,
                                               const Eigen::Matrix3d& R, bool derivatives, Eigen::VectorXd& g) const {
  Eigen::VectorXd s;
  Eigen::MatrixXd s_q;
  group_minima(ws, q, R, s, derivatives ? &s_q : nullptr);
  const int G = static_cast<int>(collision_groups.size());
  for (int k = 0; k < G; ++k) {
    const int row = row_collision + v * G + k;
    g[row] = s[k];
    if (derivatives) chain(b, 0, s_q.row(k), ws.jac_dense.row(row));
  }
}

void RigidizationProblem::Impl::group_minima(Work& ws, const Eigen::VectorXd& q, const Eigen::Matrix3d& R,
                                             Eigen::VectorXd& s, Eigen::MatrixXd* s_q, detail::CollisionReuse reuse,
                                             std::vector<collision::FrozenGroup>* frozen) const {
  const collision::CollisionModel& cm = *models.collision;
  dynamics::forward_kinematics(models.chaser, *ws.collision_kin, SE3::Identity(), q);
  const SE3 H_IB(R, Eigen::Vector3d::Zero());
  const collision::TargetPlacement target{SE3::Identity(), target_body, H_body_T};
  const int G = static_cast<int>(collision_groups.size());
  s.resize(G);
  if (s_q != nullptr) s_q->resize(G, n);
  Eigen::VectorXd w;
  if (frozen == nullptr) reuse = detail::CollisionReuse::Exact;
  if (reuse == detail::CollisionReuse::Record) frozen->resize(static_cast<size_t>(G));
  if (reuse == detail::CollisionReuse::Replay && frozen->size() != static_cast<size_t>(G))
    throw Error("rigidization problem: collision rows replayed before they were recorded", ErrorKind::Usage);
  for (int k = 0; k < G; ++k) {
    const auto gk = static_cast<size_t>(k);
    if (reuse == detail::CollisionReuse::Replay) {
      s[k] = collision::frozen_group_soft_minimum(cm, *ws.collision_data, (*frozen)[gk], *ws.collision_kin, H_IB,
                                                  target, detail::kCollisionSharpness, s_q != nullptr,
                                                  s_q != nullptr ? &w : nullptr);
    } else {
      s[k] =
          collision::group_soft_minimum(cm, *ws.collision_data, *ws.collision_kin, H_IB, target, collision_counted[gk],
                                        detail::kCollisionSharpness, s_q != nullptr, s_q != nullptr ? &w : nullptr);
      if (reuse == detail::CollisionReuse::Record)
        collision::freeze_group(cm, *ws.collision_data, *ws.collision_kin, H_IB, target, (*frozen)[gk]);
    }
    if (s_q != nullptr) s_q->row(k) = w.transpose() * ws.collision_data->d_q;
  }
}

void RigidizationProblem::Impl::torque_rows(detail::MomentumEvaluators& ev, const Basis& b, const Eigen::Matrix3d& R,
                                            const Eigen::MatrixXd& S, const Eigen::VectorXd& q,
                                            const Eigen::VectorXd& qd, const Eigen::VectorXd& qdd, int r0,
                                            Eigen::VectorXd& g, Eigen::MatrixXd* jac) const {
  Eigen::VectorXd tau;
  Eigen::MatrixXd Tth, Tq, Tqd, Tqdd;
  ev.torque_with_jacobian(R, q, qd, qdd, momentum, tau, Tth, Tq, Tqd, Tqdd);
  g.segment(r0, n) = tau;
  for (int a = 0; a < n; ++a) {
    auto r = jac->row(r0 + a);
    r += Tth.row(a) * S;
    chain(b, 0, Tq.row(a), r);
    chain(b, 1, Tqd.row(a), r);
    chain(b, 2, Tqdd.row(a), r);
  }
}

double RigidizationProblem::Impl::power_term(detail::MomentumEvaluators& ev, size_t k, const Basis& b,
                                             const Eigen::Matrix3d& R, const Eigen::MatrixXd& S,
                                             const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                                             const Eigen::VectorXd& qdd, Eigen::VectorXd& grad,
                                             Eigen::MatrixXd* residual_jacobian) const {
  Eigen::VectorXd tau;
  Eigen::MatrixXd Tth, Tq, Tqd, Tqdd;
  ev.torque_with_jacobian(R, q, qd, qdd, momentum, tau, Tth, Tq, Tqd, Tqdd);
  const double P = tau.dot(qd);
  Eigen::RowVectorXd dP = (qd.transpose() * Tth) * S;
  chain(b, 0, qd.transpose() * Tq, dP);
  chain(b, 1, qd.transpose() * Tqd + tau.transpose(), dP);
  chain(b, 2, qd.transpose() * Tqdd, dP);
  Eigen::Map<Eigen::RowVectorXd> grow(grad.data(), nvar);
  grow += (2.0 * gauss_w[k] * P) * dP;
  chain(b, 2, (2.0 * gauss_w[k] * accel_weight) * qdd.transpose(), grow);
  if (residual_jacobian) {
    // Residuals: sqrt(w_k) P_k, then sqrt(w_k a) qdd_j (the tie-breaker, linear in x).
    const auto nq = static_cast<Eigen::Index>(gauss_t.size());
    const auto k_i = static_cast<Eigen::Index>(k);
    residual_jacobian->row(k_i) = std::sqrt(gauss_w[k]) * dP;
    chain_joint_rows(b, 2, std::sqrt(gauss_w[k] * accel_weight), nq + k_i * n, *residual_jacobian);
  }
  return gauss_w[k] * P * P;
}

double RigidizationProblem::Impl::cost_integral(detail::MomentumEvaluators& ev, const Eigen::MatrixXd& C,
                                                const Trajectory& tr, bool derivatives, Eigen::VectorXd* grad,
                                                Eigen::MatrixXd* residual_jacobian) const {
  Eigen::VectorXd q, qd, qdd;
  Eigen::MatrixXd S;
  Eigen::Matrix3d R;
  double cost = 0.0;
  for (size_t k = 0; k < gauss_t.size(); ++k) {
    const Basis b = joint_state(C, gauss_t[k], q, qd, qdd);
    attitude_at(tr, gauss_t[k], derivatives, R, &S);
    if (derivatives) {
      cost += power_term(ev, k, b, R, S, q, qd, qdd, *grad, residual_jacobian);
    } else {
      const Eigen::VectorXd tau = ev.torque(R, q, qd, qdd, momentum);
      const double P = tau.dot(qd);
      cost += gauss_w[k] * P * P;
    }
    // Tie-breaker (exact: qdd is linear on each span, so any Gauss rule of 2+ points integrates its
    // square).
    cost += gauss_w[k] * accel_weight * qdd.squaredNorm();
  }
  return cost;
}

void RigidizationProblem::Impl::via_rows(Work& ws, const Eigen::MatrixXd& C, const Trajectory& tr, int v,
                                         bool derivatives, Eigen::VectorXd& g) const {
  Eigen::VectorXd q, qd, qdd;
  const Basis b = joint_state(C, via_time(v), q, qd, qdd);
  const size_t node = static_cast<size_t>((v + 1) * (steps / vias));
  const int r0 = v * rows_per_via;
  g.segment(r0, n) = qd;
  if (v < early_vias) {
    g.segment(row_early + v * n, n) = q;
    if (derivatives) chain_joint_rows(b, 0, 1.0, row_early + v * n, ws.jac_dense);
  }
  if (!derivatives) {
    g.segment(r0 + n, n) = ws.ev.torque(tr.R[node], q, qd, qdd, momentum);
    if (!collision_groups.empty()) collision_rows(ws, v, b, q, tr.R[node], false, g);
    return;
  }
  chain_joint_rows(b, 1, 1.0, r0, ws.jac_dense);
  if (!collision_groups.empty()) collision_rows(ws, v, b, q, tr.R[node], derivatives, g);
  torque_rows(ws.ev, b, tr.R[node], tr.S[node], q, qd, qdd, r0 + n, g, &ws.jac_dense);
}

void RigidizationProblem::Impl::start_rows(Work& ws, const Eigen::MatrixXd& C, const Trajectory& tr,
                                           const Eigen::VectorXd& x, bool derivatives, Eigen::VectorXd& g) const {
  Eigen::VectorXd q, qd, qdd;
  const Basis b = joint_state(C, 0.0, q, qd, qdd);
  if (!derivatives)
    g.segment(row_start, n) = ws.ev.torque(tr.R[0], q, qd, qdd, momentum);
  else
    torque_rows(ws.ev, b, tr.R[0], tr.S[0], q, qd, qdd, row_start, g, &ws.jac_dense);
  control_point_values(row_ctrl, x, g, derivatives ? &ws.jac_dense : nullptr);
}

void RigidizationProblem::Impl::evaluate(Work& ws, const Eigen::VectorXd& x, bool derivatives, double& cost,
                                         Eigen::VectorXd& g, Eigen::VectorXd* grad, Eigen::VectorXd* jac_values,
                                         Eigen::MatrixXd* residual_jacobian) const {
  const Eigen::MatrixXd C = control_points(x);
  Trajectory tr;
  integrate(C, derivatives, tr, ws.ev);
  g.setZero(ncon);
  if (derivatives) {
    grad->setZero(nvar);
    ws.jac_dense.setZero();
    if (residual_jacobian) residual_jacobian->setZero(num_cost_residuals(), nvar);
  }
  cost = cost_integral(ws.ev, C, tr, derivatives, grad, residual_jacobian);
  for (int v = 0; v < vias; ++v) via_rows(ws, C, tr, v, derivatives, g);
  start_rows(ws, C, tr, x, derivatives, g);
  if (derivatives) jacobian_values(ws.jac_dense, *jac_values);
}
}  // namespace tumblegrasp::planner
