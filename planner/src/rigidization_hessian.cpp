// The rigidization NLP's structured Hessian (HessianMode::Structured): the local second
// derivatives of the power and of lambda^T tau, chained through the spline basis and the attitude
// sensitivity, and the collision rows' curvature.
#include <algorithm>
#include <cmath>
#include <vector>

#include "rigidization_impl.hpp"
#include "tumblegrasp/core/so3.hpp"

namespace tumblegrasp::planner {

double RigidizationProblem::Impl::local_gradient(Work& ws, const Eigen::Matrix3d& R, const Eigen::VectorXd& q,
                                                 const Eigen::VectorXd& qd, const Eigen::VectorXd& qdd,
                                                 const Eigen::VectorXd* lam, Eigen::VectorXd& gz, Eigen::MatrixXd* M,
                                                 Eigen::MatrixXd* Tqd_out) const {
  Eigen::VectorXd tau;
  Eigen::MatrixXd Tth, Tq, Tqd, Tqdd;
  ws.ev.torque_with_jacobian(R, q, qd, qdd, momentum, tau, Tth, Tq, Tqd, Tqdd);
  if (M) *M = Tqdd;
  if (Tqd_out) *Tqd_out = Tqd;
  const Eigen::VectorXd& c = lam ? *lam : qd;
  gz.resize(3 + 3 * n);
  gz.head<3>() = Tth.transpose() * c;
  gz.segment(3, n) = Tq.transpose() * c;
  gz.segment(3 + n, n) = Tqd.transpose() * c;
  if (!lam) gz.segment(3 + n, n) += tau;
  gz.segment(3 + 2 * n, n) = Tqdd.transpose() * c;
  return c.dot(tau);
}

Eigen::MatrixXd RigidizationProblem::Impl::local_hessian(Work& ws, const Eigen::Matrix3d& R, const Eigen::VectorXd& q,
                                                         const Eigen::VectorXd& qd, const Eigen::VectorXd& qdd,
                                                         const Eigen::VectorXd* lam, Eigen::VectorXd& g0,
                                                         double* f) const {
  const int m = 3 + 3 * n, moved = 3 + n;
  Eigen::VectorXd gi, qp = q;
  Eigen::MatrixXd M0, Tqd, Mi;
  const double f0 = local_gradient(ws, R, q, qd, qdd, lam, g0, &M0, &Tqd);
  if (f) *f = f0;
  Eigen::MatrixXd Hz = Eigen::MatrixXd::Zero(m, m);
  std::vector<Eigen::MatrixXd> Mk(static_cast<size_t>(n));
  for (int i = 0; i < moved; ++i) {
    double step = 1e-6;
    if (i < 3) {
      local_gradient(ws, R * so3::exp(step * Eigen::Vector3d::Unit(i)), q, qd, qdd, lam, gi);
    } else {
      const int j = i - 3;
      step *= std::max(1.0, std::abs(q[j]));
      qp[j] = q[j] + step;
      local_gradient(ws, R, qp, qd, qdd, lam, gi, &Mi);
      qp[j] = q[j];
      Mk[static_cast<size_t>(j)] = (Mi - M0) / step;
    }
    Hz.col(i) = (gi - g0) / step;
  }
  // The attitude and q columns' transposes fill their rows in the qd and qdd columns.
  Hz.topRightCorner(moved, 2 * n) = Hz.bottomLeftCorner(2 * n, moved).transpose();
  // qd-qd in closed form: the torques are quadratic in qd through M_hat's Christoffel symbols alone
  // (the momentum's terms are at most linear in qd), so d2(c . tau)/dqd_a dqd_b =
  // sum_i c_i ((M_b)_ia + (M_a)_ib - (M_i)_ab) with M_k = dM_hat/dq_k; the power adds
  // Tqd + Tqd^T (c = qd), and M_hat in its qd-qdd block (tau is linear in qdd).
  const Eigen::VectorXd& c = lam ? *lam : qd;
  auto qdqd = Hz.block(3 + n, 3 + n, n, n);
  qdqd = detail::christoffel_contraction(Mk, c);
  if (!lam) {
    qdqd += Tqd + Tqd.transpose();
    Hz.block(3 + n, 3 + 2 * n, n, n) = M0;
    Hz.block(3 + 2 * n, 3 + n, n, n) = M0.transpose();
  }
  const Eigen::MatrixXd Ht = Hz.transpose();
  return 0.5 * (Hz + Ht);
}

void RigidizationProblem::Impl::structured_hessian(Work& ws, const Eigen::VectorXd& x, double obj_factor,
                                                   const Eigen::VectorXd& lambda, Eigen::MatrixXd& H) const {
  const Eigen::MatrixXd C = control_points(x);
  Trajectory tr;
  integrate(C, true, tr, ws.ev);
  H.setZero(nvar, nvar);
  Eigen::VectorXd q, qd, qdd, gz;
  Eigen::MatrixXd S;
  Eigen::Matrix3d R;
  Eigen::RowVectorXd dP(nvar);
  // a |qdd|^2's local Hessian over (q, qd, qdd), halved: the identity in the qdd block.
  Eigen::MatrixXd Hacc = Eigen::MatrixXd::Zero(3 * n, 3 * n);
  Hacc.bottomRightCorner(n, n).setIdentity();
  for (size_t k = 0; k < gauss_t.size(); ++k) {
    const Basis b = joint_state(C, gauss_t[k], q, qd, qdd);
    attitude_at(tr, gauss_t[k], true, R, &S);
    double P = 0.0;
    const Eigen::MatrixXd Hz = local_hessian(ws, R, q, qd, qdd, nullptr, gz, &P);
    // cost w_k (P^2 + a |qdd|^2): 2 w_k (dP^T dP + P d2P + a dqdd^T dqdd).
    dP = gz.head<3>().transpose() * S;
    add_joint_state_row(b, 3, gz.tail(3 * n), dP);
    const double c = 2.0 * obj_factor * gauss_w[k];
    H.noalias() += c * (dP.transpose() * dP);
    add_state_curvature(b, S, 3, Hz, c * P, H);
    add_joint_state_curvature(b, 3, Hacc, c * accel_weight, H);
  }
  const int per_via = steps / vias;
  const int G_groups = static_cast<int>(collision_groups.size());
  // Torque points: the phase start (p = 0, node 0) and via point v = p - 1.
  for (int p = 0; p <= vias; ++p) {
    const int v = p - 1;
    const Eigen::VectorXd lam = lambda.segment(p == 0 ? row_start : v * rows_per_via + n, n);
    bool collision_active = false;
    for (int k = 0; p > 0 && k < G_groups; ++k) collision_active |= lambda[row_collision + v * G_groups + k] != 0.0;
    const bool torque_active = !lam.isZero(0.0);
    if (!torque_active && !collision_active) continue;
    const Basis b = joint_state(C, p == 0 ? 0.0 : via_time(v), q, qd, qdd);
    const size_t node = static_cast<size_t>(p * per_via);
    if (torque_active)
      add_state_curvature(b, tr.S[node], 3, local_hessian(ws, tr.R[node], q, qd, qdd, &lam, gz), 1.0, H);
    if (!collision_active) continue;
    // The collision rows' curvature: their distances depend on q alone, so d2s/dq2 by forward
    // differences of the groups' q-gradients (one forward kinematics per perturbed q for all), the
    // pairs computed at q frozen for the steps (collision::FrozenGroup: refined, no GJK).
    Eigen::VectorXd s0, sp;
    Eigen::MatrixXd g0, gp;
    std::vector<collision::FrozenGroup> frozen;  // the pairs at q, replayed at the steps (no GJK)
    group_minima(ws, q, tr.R[node], s0, &g0, detail::CollisionReuse::Record, &frozen);
    std::vector<Eigen::MatrixXd> Hq(static_cast<size_t>(G_groups), Eigen::MatrixXd(n, n));
    Eigen::VectorXd qp = q;
    for (int j = 0; j < n; ++j) {
      const double step = 1e-6 * std::max(1.0, std::abs(q[j]));
      qp[j] = q[j] + step;
      group_minima(ws, qp, tr.R[node], sp, &gp, detail::CollisionReuse::Replay, &frozen);
      for (int k = 0; k < G_groups; ++k) Hq[static_cast<size_t>(k)].col(j) = (gp.row(k) - g0.row(k)).transpose() / step;
      qp[j] = q[j];
    }
    for (int k = 0; k < G_groups; ++k) {
      const double l = lambda[row_collision + v * G_groups + k];
      if (l == 0.0) continue;
      const Eigen::MatrixXd& Hk = Hq[static_cast<size_t>(k)];
      add_joint_state_curvature(b, 1, Eigen::MatrixXd(0.5 * (Hk + Hk.transpose())), l, H);
    }
  }
  const Eigen::MatrixXd Ht = H.transpose();
  H = 0.5 * (H + Ht);
}

}  // namespace tumblegrasp::planner
