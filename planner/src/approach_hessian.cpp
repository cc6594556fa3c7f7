// The approach NLP's structured Hessian (HessianMode::Structured): the exact second derivatives of
// every instant's local functions in its local state, chained through the spline basis and the
// attitude sensitivity, plus the attitude's own curvature from an adjoint sweep of its integration.
#include <algorithm>
#include <cmath>
#include <vector>

#include "approach_impl.hpp"

namespace tumblegrasp::planner {

namespace {

// The forward-difference step for a coordinate of value v.
double step_for(double v) {
  return 1e-6 * std::max(1.0, std::abs(v));
}

// A local function of the joint state z = (q, qd, qdd) (3n) at zero momentum: the power
// f = qd . tau (lam null) or f = lam . tau, with its gradient gz and Hessian Hz over z.
//
// The torques are those of the reduced Lagrangian T = 1/2 qd^T M(q) qd (the momentum map at zero
// momentum leaves no gyroscopic term): tau = M qdd + c(q, qd), c quadratic in qd with Christoffel
// symbols from M_k = dM/dq_k. The q columns of Hz come from forward differences of the analytic
// gradient in q (which also give the M_k), the rest in closed form: the qdd block is zero; qd-qdd is
// M for the power, zero for lam . tau; qd-qd is (M_a qd)_b + (M_b qd)_a + sum_k qd_k (M_k)_ab for the
// power (P = qd^T M qdd + 1/2 qd^T Mdot qd) and sum_i lam_i ((M_b)_ia + (M_a)_ib - (M_i)_ab) for
// lam . tau.
double joint_state_hessian(detail::Evaluators& ev, int n, const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                           const Eigen::VectorXd& qdd, const Eigen::VectorXd* lam, Eigen::VectorXd& gz,
                           Eigen::MatrixXd& Hz) {
  Eigen::VectorXd tau;
  Eigen::MatrixXd Tq, Tqd, M;
  auto gradient = [&](const Eigen::VectorXd& qq, Eigen::VectorXd& g) {
    ev.torque_with_jacobian(qq, qd, qdd, tau, Tq, Tqd, M);
    const Eigen::VectorXd& c = lam ? *lam : qd;
    g.resize(3 * n);
    g << Tq.transpose() * c, Tqd.transpose() * c, M.transpose() * c;
    if (!lam) g.segment(n, n) += tau;
    return c.dot(tau);
  };
  const double f = gradient(q, gz);
  const Eigen::MatrixXd M0 = M;
  std::vector<Eigen::MatrixXd> Mk(static_cast<size_t>(n));
  Hz.setZero(3 * n, 3 * n);
  Eigen::VectorXd qp = q, gk;
  for (int k = 0; k < n; ++k) {
    const double step = step_for(q[k]);
    qp[k] = q[k] + step;
    gradient(qp, gk);
    qp[k] = q[k];
    Hz.col(k) = (gk - gz) / step;
    Mk[static_cast<size_t>(k)] = (M - M0) / step;
  }
  // The q columns' transposes fill the q rows of the other columns.
  Hz.topRightCorner(n, 2 * n) = Hz.bottomLeftCorner(2 * n, n).transpose();
  auto qdqd = Hz.block(n, n, n, n);
  if (lam) {
    qdqd = detail::christoffel_contraction(Mk, *lam);
  } else {
    for (int a = 0; a < n; ++a)
      for (int b = 0; b < n; ++b) {
        double v = Mk[static_cast<size_t>(a)].row(b).dot(qd) + Mk[static_cast<size_t>(b)].row(a).dot(qd);
        for (int k = 0; k < n; ++k) v += qd[k] * Mk[static_cast<size_t>(k)](a, b);
        qdqd(a, b) = v;
      }
  }
  if (!lam) {
    Hz.block(n, 2 * n, n, n) = M0;
    Hz.block(2 * n, n, n, n) = M0.transpose();
  }
  const Eigen::MatrixXd Ht = Hz.transpose();
  Hz = 0.5 * (Hz + Ht);
  return f;
}

// The columns of d2f/dw2 over w = (dtheta, q) (3 + n) of a local function at (R, q) from its
// gradient g0 there (over w and possibly more coordinates: its rows) and grad(R', q', same_q, g)
// at perturbed points: forward differences, the attitude perturbed on the right (R Exp(step e_i))
// with same_q true, first: until the q columns, grad's last call was at (R, q) itself, whose
// kinematics the attitude columns may reuse. Symmetrizing the result also removes the antisymmetric part that the
// right-trivialized attitude coordinates leave in the mixed differences.
template <class Gradient>
Eigen::MatrixXd pose_columns(int n, const Eigen::Matrix3d& R, const Eigen::VectorXd& q, const Eigen::VectorXd& g0,
                             Gradient&& grad) {
  Eigen::MatrixXd Hw(g0.size(), 3 + n);
  Eigen::VectorXd qp = q, gi;
  for (int i = 0; i < 3 + n; ++i) {
    double step = 1e-6;
    if (i < 3) {
      grad(Eigen::Matrix3d(R * so3::exp(step * Eigen::Vector3d::Unit(i))), qp, true, gi);
    } else {
      step = step_for(q[i - 3]);
      qp[i - 3] = q[i - 3] + step;
      grad(R, qp, false, gi);
      qp[i - 3] = q[i - 3];
    }
    Hw.col(i) = (gi - g0) / step;
  }
  return Hw;
}

}  // namespace

void ApproachProblem::Impl::cost_hessian(Work& work, const Eigen::MatrixXd& C, double obj_factor,
                                         Eigen::MatrixXd& H) const {
  Eigen::VectorXd q, qd, qdd, gz;
  Eigen::MatrixXd Hz;
  Eigen::RowVectorXd dP(nvar);
  for (size_t k = 0; k < gauss_t.size(); ++k) {
    const Basis b = joint_state(C, gauss_t[k], q, qd, qdd);
    const double P = joint_state_hessian(work.ev, n, q, qd, qdd, nullptr, gz, Hz);
    // w_k P^2: 2 w_k (dP^T dP + P d2P).
    dP.setZero();
    add_joint_state_row(b, 3, gz, dP);
    const double c = 2.0 * obj_factor * gauss_w[k];
    H.noalias() += c * (dP.transpose() * dP);
    add_joint_state_curvature(b, 3, Hz, c * P, H);
  }
}

void ApproachProblem::Impl::via_torque_hessian(Work& work, const Eigen::MatrixXd& C, const Eigen::VectorXd& lambda,
                                               Eigen::MatrixXd& H) const {
  Eigen::VectorXd q, qd, qdd, gz;
  Eigen::MatrixXd Hz;
  for (int v = 0; v < vias; ++v) {
    const Eigen::VectorXd lam = lambda.segment(row_via + v * rows_per_via + n, n);
    if (lam.isZero(0.0)) continue;
    const Basis b = joint_state(C, (v + 1) * T / vias, q, qd, qdd);
    joint_state_hessian(work.ev, n, q, qd, qdd, &lam, gz, Hz);
    add_joint_state_curvature(b, 3, Hz, 1.0, H);
  }
}

Eigen::Vector3d ApproachProblem::Impl::camera_point_hessian(Work& work, const Eigen::MatrixXd& C,
                                                            const Eigen::Matrix3d& R, const Eigen::MatrixXd& S, int c,
                                                            const Eigen::VectorXd& lambda, Eigen::MatrixXd& H) const {
  Eigen::VectorXd q, qd, qdd;
  const int cams_per_via = cams / vias;
  const Basis b = joint_state(C, (c + 1) * T / cams, q, qd, qdd);
  const bool via = (c + 1) % cams_per_via == 0, terminal = (c == cams - 1);
  const int v = (c + 1) / cams_per_via - 1, rc = row_camera + 4 * c;
  const TargetState& tgt = target_at_cam[static_cast<size_t>(c)];
  const SE3 P = pregrasp(tgt);
  const Eigen::Vector4d lam_cam = lambda.segment<4>(rc);
  Eigen::Matrix<double, 12, 1> lam_term = Eigen::Matrix<double, 12, 1>::Zero();
  if (terminal) lam_term = lambda.segment<12>(row_terminal);
  Eigen::VectorXd g(ncon);
  detail::PointOutputs out;
  detail::PointJacobian J;
  // The camera and terminal rows, lambda-weighted, over (dtheta, q, qd). The outputs depend on qd
  // through E's twist, linearly: the terminal twist errors and rel_v are affine in qd, and the
  // pixel rows rel_v^2 - (k z)^2 are the only curvature in qd, 2 lam drel_v/dqd^T drel_v/dqd.
  Eigen::Matrix<double, 2, Eigen::Dynamic> drel_qd(2, n);
  auto pose_gradient = [&](const Eigen::Matrix3d& Rp, const Eigen::VectorXd& qq, bool same_q, Eigen::VectorXd& gw) {
    if (same_q)
      work.ev.point_outputs_at_attitude(Rp, c0, tgt, scenario.planner.pitch_mid, P, J, out);
    else
      work.ev.point_outputs(Rp, c0, qq, qd, qdd, tgt, scenario.planner.pitch_mid, P, &J, out, false);
    drel_qd = J.via_qd.bottomRows<2>();
    camera_rows(out, rc, g, &J);
    gw.resize(3 + 2 * n);
    gw << J.via_theta.transpose() * lam_cam, J.via_q.transpose() * lam_cam, J.via_qd.transpose() * lam_cam;
    if (terminal) {
      gw.head<3>() += J.term_theta.transpose() * lam_term;
      gw.segment(3, n) += J.term_q.transpose() * lam_term;
      gw.segment(3 + n, n) += J.term_qd.transpose() * lam_term;
    }
  };
  Eigen::VectorXd gw;
  pose_gradient(R, q, false, gw);
  Eigen::MatrixXd Hw(3 + 2 * n, 3 + 2 * n);
  Hw.bottomRightCorner(n, n) = 2.0 * (lam_cam[2] * drel_qd.row(0).transpose() * drel_qd.row(0) +
                                      lam_cam[3] * drel_qd.row(1).transpose() * drel_qd.row(1));
  Hw.leftCols(3 + n) = pose_columns(n, R, q, gw, pose_gradient);
  Hw.topRightCorner(3 + n, n) = Hw.bottomLeftCorner(n, 3 + n).transpose();
  Eigen::Vector3d mu = gw.head<3>();
  // The collision rows over (dtheta, q): the pairs frozen at this point, replayed at its steps.
  const int groups = static_cast<int>(collision_groups.size());
  const int rcol = row_collision + v * groups;
  if (via && groups > 0 && !lambda.segment(rcol, groups).isZero(0.0)) {
    const Eigen::VectorXd lam_col = lambda.segment(rcol, groups);
    detail::CollisionReuseScope reuse(work);
    auto collision_gradient = [&](const Eigen::Matrix3d& Rp, const Eigen::VectorXd& qq, bool, Eigen::VectorXd& gc) {
      Eigen::VectorXd rows(groups);
      Eigen::MatrixXd d_theta, d_q;
      collision_rows(work, v, Rp, qq, tgt, terminal, true, rows, d_theta, d_q);
      gc.resize(3 + n);
      gc << d_theta.transpose() * lam_col, d_q.transpose() * lam_col;
    };
    Eigen::VectorXd gc;
    reuse.set(detail::CollisionReuse::Record);
    collision_gradient(R, q, false, gc);
    reuse.set(detail::CollisionReuse::Replay);
    Hw.topLeftCorner(3 + n, 3 + n) += pose_columns(n, R, q, gc, collision_gradient);
    mu += gc.head<3>();
  }
  const Eigen::MatrixXd Ht = Hw.transpose();
  Hw = 0.5 * (Hw + Ht);
  add_state_curvature(b, S, 2, Hw, 1.0, H);  // Gw^T Hw Gw, Gw = [S; dq/dx; dqd/dx]
  return mu;
}

void ApproachProblem::Impl::attitude_curvature(Work& work, const std::vector<BaseStep>& base_steps,
                                               const std::vector<Eigen::Vector3d>& mu, Eigen::MatrixXd& H) const {
  // psi(x) = sum_c mu_c . theta_c(x) with mu fixed; its Hessian is sym(d/dx sum_c S_c^T mu_c) (the
  // right-trivialized chart's transport between x and x + dx is antisymmetric and drops out). The
  // midpoint rule gives S_{s+1} = E_s^T S_s + h J_r(phi_s) dw_s (phi_s = h w_s, E_s = Exp(phi_s),
  // dw_s = W_s B_s), so sum_c S_c^T mu_c = sum_s dw_s^T h J_r(phi_s)^T a_{s+1} with the adjoint a
  // (a_s = E_s a_{s+1}, plus mu_c where step s ends at camera point c). Differentiating each factor
  // in turn: the rate's curvature in (q, qd) weighted by v_s = h J_r^T a_{s+1} (forward differences
  // of the analytic rate Jacobian in q; the rate is linear in qd), the right Jacobian's derivative
  // (central differences of its closed form) and the adjoint's own derivative A_s = da_s/dx, swept
  // backwards: A_s = E_s (A_{s+1} - [a_{s+1}]x J_r(phi_s) h dw_s).
  const int per_cam = steps / cams;
  Eigen::Matrix<double, 3, Eigen::Dynamic> Aq(3, n), Aqd(3, n);
  Eigen::MatrixXd D = Eigen::MatrixXd::Zero(nvar, nvar), A = Eigen::MatrixXd::Zero(3, nvar);
  Eigen::Vector3d a = Eigen::Vector3d::Zero();
  for (int s = steps - 1; s >= 0; --s) {
    const auto i = static_cast<size_t>(s);
    const BaseStep& st = base_steps[i];
    const Basis& b = st.b;
    const Eigen::VectorXd &q = st.q, &qd = st.qd;
    const Eigen::Vector3d phi = h * st.w;
    const Eigen::MatrixXd& dw = st.dw;
    if ((s + 1) % per_cam == 0) a += mu[static_cast<size_t>((s + 1) / per_cam - 1)];
    const Eigen::Matrix3d Jr = so3::right_jacobian(phi);
    const Eigen::Vector3d v = h * Jr.transpose() * a;
    // (i) d2(v . w)/dz2 over z = (q, qd): the q columns differenced, the qd block zero.
    Eigen::MatrixXd Hz = Eigen::MatrixXd::Zero(2 * n, 2 * n);
    Eigen::VectorXd g0(2 * n), gj(2 * n), qp = q;
    Eigen::Vector3d w;
    g0 << st.Aq.transpose() * v, st.Aqd.transpose() * v;
    for (int j = 0; j < n; ++j) {
      const double step = step_for(q[j]);
      qp[j] = q[j] + step;
      work.ev.base_rate_with_jacobian(qp, qd, w, Aq, Aqd);
      qp[j] = q[j];
      gj << Aq.transpose() * v, Aqd.transpose() * v;
      Hz.col(j) = (gj - g0) / step;
    }
    Hz.topRightCorner(n, n) = Hz.bottomLeftCorner(n, n).transpose();
    Hz.bottomRightCorner(n, n).setZero();
    add_joint_state_curvature(b, 2, Eigen::MatrixXd(0.5 * (Hz + Eigen::MatrixXd(Hz.transpose()))), 1.0, D);
    // (ii) d(J_r(phi)^T a)/dphi times dphi/dx = h dw.
    Eigen::Matrix3d DJ;
    for (int k = 0; k < 3; ++k) {
      const double e = 1e-5;
      const Eigen::Vector3d dk = e * Eigen::Vector3d::Unit(k);
      DJ.col(k) =
          (so3::right_jacobian(phi + dk).transpose() * a - so3::right_jacobian(phi - dk).transpose() * a) / (2.0 * e);
    }
    D.noalias() += (h * h) * (dw.transpose() * (DJ * dw));
    // (iii) the adjoint's derivative.
    D.noalias() += h * (dw.transpose() * (Jr.transpose() * A));
    const Eigen::Matrix3d E = so3::exp(phi);
    A = E * (A - h * (so3::hat(a) * Jr) * dw);
    a = E * a;
  }
  const Eigen::MatrixXd Dt = D.transpose();
  H += 0.5 * (D + Dt);
}

void ApproachProblem::Impl::structured_hessian(Work& work, const Eigen::VectorXd& x, double obj_factor,
                                               const Eigen::VectorXd& lambda, Eigen::MatrixXd& H) const {
  const Eigen::MatrixXd C = control_points(x);
  std::vector<Eigen::Matrix3d> R_cam;
  std::vector<Eigen::MatrixXd> S_cam;
  std::vector<BaseStep> base_steps;
  integrate_base(work, C, true, R_cam, S_cam, &base_steps);
  H.setZero(nvar, nvar);
  cost_hessian(work, C, obj_factor, H);
  via_torque_hessian(work, C, lambda, H);
  // The start torques are linear in x (q(0), qd(0) fixed), and so are the joint rate, control
  // point and hand-over rows: no curvature.
  std::vector<Eigen::Vector3d> mu(static_cast<size_t>(cams));
  for (int c = 0; c < cams; ++c) {
    const auto i = static_cast<size_t>(c);
    mu[i] = camera_point_hessian(work, C, R_cam[i], S_cam[i], c, lambda, H);
  }
  attitude_curvature(work, base_steps, mu, H);
  const Eigen::MatrixXd Ht = H.transpose();
  H = 0.5 * (H + Ht);
}

}  // namespace tumblegrasp::planner
