#pragma once
// Point evaluations of the free-floating compound (chaser + grasped Target) with non-zero total
// momentum, in double and in forward-mode AD, for the rigidization NLP.
//
// As in free_floating_eval.hpp everything is computed with the base at the identity pose (the
// physics is invariant under a rigid change of inertial frame: take the inertial frame that
// coincides with B at this instant). What the base pose changes is how the conserved momentum
// reads in that frame. With the linear momentum P and the angular momentum L_c about the system
// CoM (both in I and constant: no external wrench, and the CoM moves with the constant velocity
// P / m), the momentum about B's origin, in B, is
//   P_B = R^T P,   L_B = R^T L_c + c_B(q) x P_B,
// where R = R_IB and c_B the CoM in B. So the base twist (and the joint torques) depend on
// (R, q, qd[, qdd]); the base position is not needed (p_b = c(t) - R c_B(q)).

#include "free_floating_eval.hpp"

namespace tumblegrasp::planner::detail {

/// Conserved momentum of the compound: linear momentum P (kg m/s) and angular momentum L_c about
/// the system CoM (kg m^2/s), both in I.
struct Momentum {
  Eigen::Vector3d P = Eigen::Vector3d::Zero();
  Eigen::Vector3d L_c = Eigen::Vector3d::Zero();
};

/// [P_B; L_B]: the momentum about B's origin, in B, for base attitude R and CoM c_B (in B).
template <typename S, typename SR>
dynamics::Vector6<S> body_momentum(const dynamics::Matrix3<SR>& R, const dynamics::Vector3<S>& c_B,
                                   const Momentum& h) {
  const dynamics::Vector3<SR> P_B = R.transpose() * h.P.cast<SR>();
  const dynamics::Vector3<SR> Lc_B = R.transpose() * h.L_c.cast<SR>();
  dynamics::Vector6<S> m;
  for (int a = 0; a < 3; ++a) {
    m[a] = S(P_B[a]);
    m[3 + a] = S(Lc_B[a]);
  }
  const dynamics::Vector3<S> P_Bs = m.template head<3>();
  m.template tail<3>() += c_B.cross(P_Bs);
  return m;
}

/// The q- and qd-dependent parts of the base twist at one instant: M_b (about B's origin, in B),
/// M_bm qd and c_B, with M_b factored. The base twist in B for attitude R is then
/// M_b^-1 ([P_B; L_B](R) - M_bm qd).
template <typename S>
struct RateTerms {
  Eigen::LLT<dynamics::Matrix6<S>> Mb_llt;
  dynamics::Vector6<S> Mbm_qd;
  dynamics::Vector3<S> c_B;
};

template <typename S>
void rate_terms(Workspace<S>& w, const dynamics::VectorX<S>& q, const dynamics::VectorX<S>& qd,
                RateTerms<S>& out) {
  dynamics::forward_kinematics(w.model, w.data, dynamics::SE3Tpl<S>::Identity(), q);
  dynamics::crba(w.model, w.data);
  dynamics::center_of_mass(w.model, w.data);
  out.Mb_llt.compute(w.data.M.template topLeftCorner<6, 6>());
  out.Mbm_qd = w.data.M.block(0, 6, 6, w.model.n_joints) * qd;
  out.c_B = w.data.com;
}

/// Base twist [v_B; w_B] in B (B origin's velocity and the angular velocity) for attitude R.
template <typename S>
dynamics::Vector6<S> base_twist_with_momentum(const RateTerms<S>& t, const Eigen::Matrix3d& R, const Momentum& h) {
  return t.Mb_llt.solve(body_momentum<S, double>(R, t.c_B, h) - t.Mbm_qd);
}

/// Joint torques of the compound's free-floating motion with momentum h: the base twist from the
/// momentum, the base acceleration the one for which no wrench acts on the base. Optionally also
/// the base twist in B. R is the base attitude (AD-typed so that its perturbation can be taken).
template <typename S>
dynamics::VectorX<S> compound_torque(Workspace<S>& w, const dynamics::Matrix3<S>& R, const dynamics::VectorX<S>& q,
                                     const dynamics::VectorX<S>& qd, const dynamics::VectorX<S>& qdd,
                                     const Momentum& h, dynamics::Vector6<S>* twist_B = nullptr) {
  const int n = w.model.n_joints;
  dynamics::forward_kinematics(w.model, w.data, dynamics::SE3Tpl<S>::Identity(), q);
  dynamics::crba(w.model, w.data);
  dynamics::center_of_mass(w.model, w.data);
  const dynamics::Vector6<S> mom = body_momentum<S, S>(R, w.data.com, h);
  dynamics::Vector6<S> tw;
  dynamics::base_twist_from_momentum(w.model, w.data, mom, qd, tw);  // also factors M_b
  dynamics::VectorX<S> nu(6 + n);
  nu << tw, qd;
  dynamics::nonlinear_effects(w.model, w.data, nu);
  const auto& M = w.data.M;
  const dynamics::Vector6<S> rhs = w.data.nle.template head<6>() + M.block(0, 6, 6, n) * qdd;
  const dynamics::Vector6<S> a_b = -w.data.Mb_llt.solve(rhs);
  if (twist_B) *twist_B = tw;
  return M.block(0, 6, 6, n).transpose() * a_b + M.bottomRightCorner(n, n) * qdd + w.data.nle.tail(n);
}

/// Derivatives of the base angular velocity w_B (in B) at one instant: with respect to the
/// right-trivialized attitude perturbation (R -> R Exp(dtheta)), to q and to qd.
struct RateJacobian {
  Eigen::Matrix3d theta;
  Eigen::Matrix<double, 3, kJoints> q, qd;
};

/// All evaluators of the rigidization problem on the compound model.
class MomentumEvaluators {
 public:
  MomentumEvaluators(const dynamics::Model& model, int ee) : ee_(ee), wd_(model), w7_(model), w17_(model) {}

  /// Base-rate terms at (q, qd); with `derivatives`, also in AD over q.
  void prepare_rate(const Eigen::VectorXd& q, const Eigen::VectorXd& qd, bool derivatives) {
    rate_terms(wd_, q, qd, td_);
    derivatives_ = derivatives;
    if (!derivatives) return;
    const int n = static_cast<int>(q.size());
    dynamics::VectorX<AD7> qa(n), qda(n);
    for (int j = 0; j < n; ++j) {
      qa[j] = AD7(q[j], kJoints, j);
      qda[j] = AD7(qd[j], Eigen::Matrix<double, kJoints, 1>::Zero());
    }
    rate_terms(w7_, qa, qda, t7_);
    // d w_B / d qd = -[M_b^-1 M_bm]_angular: w_B is affine in qd.
    for (int c = 0; c < n; ++c) {
      const Eigen::Matrix<double, 6, 1> col =
          td_.Mb_llt.solve(Eigen::Matrix<double, 6, 1>(wd_.data.M.block<6, 1>(0, 6 + c)));
      rate_qd_.col(c) = -col.tail<3>();
    }
  }

  /// Base angular velocity in B at attitude R for the prepared (q, qd); its derivatives if the
  /// preparation took them.
  Eigen::Vector3d rate(const Eigen::Matrix3d& R, const Momentum& h, RateJacobian* J) const {
    const Eigen::Matrix<double, 6, 1> tw = base_twist_with_momentum(td_, R, h);
    if (J) {
      const dynamics::Vector6<AD7> ta = base_twist_with_momentum(t7_, R, h);
      for (int a = 0; a < 3; ++a) J->q.row(a) = ta[3 + a].derivatives().transpose();
      J->qd = rate_qd_;
      // d(R^T a)/dtheta = [R^T a]x, so d[P_B; L_B]/dtheta = [[P_B]x; [R^T L_c]x + [c_B]x [P_B]x].
      const Eigen::Vector3d P_B = R.transpose() * h.P;
      Eigen::Matrix<double, 6, 3> dm;
      dm.topRows<3>() = dynamics::skew<double>(P_B);
      dm.bottomRows<3>() = dynamics::skew<double>(Eigen::Vector3d(R.transpose() * h.L_c)) +
                           dynamics::skew<double>(td_.c_B) * dynamics::skew<double>(P_B);
      J->theta = td_.Mb_llt.solve(dm).bottomRows<3>();
    }
    return tw.tail<3>();
  }

  /// Base twist in B at attitude R for the prepared (q, qd).
  Eigen::Matrix<double, 6, 1> twist(const Eigen::Matrix3d& R, const Momentum& h) const {
    return base_twist_with_momentum(td_, R, h);
  }

  /// CoM of the compound in B for the prepared q.
  const Eigen::Vector3d& com_body() const { return td_.c_B; }

  Eigen::VectorXd torque(const Eigen::Matrix3d& R, const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                         const Eigen::VectorXd& qdd, const Momentum& h,
                         Eigen::Matrix<double, 6, 1>* twist_B = nullptr) {
    return compound_torque<double>(wd_, R, q, qd, qdd, h, twist_B);
  }

  /// Torques and their derivatives: d/dtheta (n x 3, right-trivialized attitude perturbation),
  /// d/dq, d/dqd, d/dqdd (n x n; the last is the generalized inertia M^ of Eq. 25, independent of
  /// the momentum because tau is affine in qdd).
  void torque_with_jacobian(const Eigen::Matrix3d& R, const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                            const Eigen::VectorXd& qdd, const Momentum& h, Eigen::VectorXd& tau,
                            Eigen::MatrixXd& dtheta, Eigen::MatrixXd& dq, Eigen::MatrixXd& dqd,
                            Eigen::MatrixXd& dqdd) {
    const int n = static_cast<int>(q.size());
    dynamics::VectorX<AD17> qa(n), qda(n), qdda(n);
    dynamics::Vector3<AD17> th;
    for (int a = 0; a < 3; ++a) th[a] = AD17(0.0, 17, a);
    for (int j = 0; j < n; ++j) {
      qa[j] = AD17(q[j], 17, 3 + j);
      qda[j] = AD17(qd[j], 17, 3 + kJoints + j);
      qdda[j] = AD17(qdd[j], Eigen::Matrix<double, 17, 1>::Zero());
    }
    const dynamics::Matrix3<AD17> Ra =
        R.cast<AD17>() * (dynamics::Matrix3<AD17>::Identity() + dynamics::skew<AD17>(th));
    const dynamics::VectorX<AD17> t = compound_torque<AD17>(w17_, Ra, qa, qda, qdda, h);
    tau.resize(n);
    dtheta.resize(n, 3);
    dq.resize(n, n);
    dqd.resize(n, n);
    for (int i = 0; i < n; ++i) {
      tau[i] = t[i].value();
      const auto& d = t[i].derivatives();
      dtheta.row(i) = d.head<3>().transpose();
      dq.row(i) = d.segment(3, n).transpose();
      dqd.row(i) = d.segment(3 + kJoints, n).transpose();
    }
    dynamics::forward_kinematics(wd_.model, wd_.data, dynamics::SE3::Identity(), q);
    dynamics::crba(wd_.model, wd_.data);
    dynamics::generalized_jacobian(wd_.model, wd_.data, ee_);
    dqdd = wd_.data.M_hat;
  }

 private:
  int ee_;
  bool derivatives_ = false;
  Workspace<double> wd_;
  Workspace<AD7> w7_;
  Workspace<AD17> w17_;
  RateTerms<double> td_;
  RateTerms<AD7> t7_;
  Eigen::Matrix<double, 3, kJoints> rate_qd_;
};

}  // namespace tumblegrasp::planner::detail
