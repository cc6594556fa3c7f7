#pragma once
// Point evaluations of the free-floating chaser used by the planner's NLPs, in double and in
// forward-mode AD (Eigen's AutoDiffScalar with fixed-size derivative vectors). Everything is
// computed with the base at the identity pose (the physics is invariant under a rigid motion of the
// whole system), then rotated by the integrated base attitude.

#include <unsupported/Eigen/AutoDiff>

#include "tumblegrasp/dynamics/algorithms.hpp"
#include "tumblegrasp/dynamics/target.hpp"
#include "tumblegrasp/planner/camera.hpp"

namespace tumblegrasp::planner::detail {

/// Joint count the fixed-size derivative vectors are laid out for (the 7-joint arm).
constexpr int kJoints = 7;
// Derivative directions are only taken where a map is nonlinear: the base twist is linear in qd and
// the joint torque linear in qdd, so those Jacobians come from the mass matrix in double.
using AD7 = Eigen::AutoDiffScalar<Eigen::Matrix<double, kJoints, 1>>;           // q
using AD14 = Eigen::AutoDiffScalar<Eigen::Matrix<double, 2 * kJoints, 1>>;      // q, qd
using AD17 = Eigen::AutoDiffScalar<Eigen::Matrix<double, 3 + 2 * kJoints, 1>>;  // dtheta, q, qd

inline Eigen::Matrix3d so3_exp(const Eigen::Vector3d& phi) {
  const double a = phi.norm();
  if (a < 1e-12) return Eigen::Matrix3d::Identity() + dynamics::skew<double>(phi);
  return Eigen::AngleAxisd(a, phi / a).toRotationMatrix();
}

/// Right Jacobian of SO(3): Exp(phi + d) ~ Exp(phi) Exp(J_r(phi) d).
inline Eigen::Matrix3d so3_right_jacobian(const Eigen::Vector3d& phi) {
  const double a = phi.norm();
  const Eigen::Matrix3d K = dynamics::skew<double>(phi);
  if (a < 1e-6) return Eigen::Matrix3d::Identity() - 0.5 * K + K * K / 6.0;
  return Eigen::Matrix3d::Identity() - (1.0 - std::cos(a)) / (a * a) * K +
         (a - std::sin(a)) / (a * a * a) * K * K;
}

template <typename S>
struct Workspace {
  dynamics::ModelTpl<S> model;
  dynamics::DataTpl<S> data;
  explicit Workspace(const dynamics::Model& m) : model(m.template cast<S>()), data(model) {}
};

/// Base twist [v_B; w_B] in B for zero total momentum.
template <typename S>
dynamics::Vector6<S> base_twist_body(Workspace<S>& w, const dynamics::VectorX<S>& q,
                                     const dynamics::VectorX<S>& qd) {
  dynamics::forward_kinematics(w.model, w.data, dynamics::SE3Tpl<S>::Identity(), q);
  dynamics::crba(w.model, w.data);
  dynamics::Vector6<S> tw;
  dynamics::base_twist_from_momentum(w.model, w.data, dynamics::Vector6<S>::Zero(), qd, tw);
  return tw;
}

/// Joint torques of the free-floating motion with zero momentum: the base acceleration is the one
/// for which no wrench acts on the base (Eq. 1, first block row = 0).
template <typename S>
dynamics::VectorX<S> joint_torque(Workspace<S>& w, const dynamics::VectorX<S>& q,
                                  const dynamics::VectorX<S>& qd, const dynamics::VectorX<S>& qdd) {
  const int n = w.model.n_joints;
  const dynamics::Vector6<S> tw = base_twist_body(w, q, qd);  // also FK + CRBA
  dynamics::VectorX<S> nu(6 + n);
  nu << tw, qd;
  dynamics::nonlinear_effects(w.model, w.data, nu);
  const auto& M = w.data.M;
  dynamics::Vector6<S> rhs = w.data.nle.template head<6>() + M.block(0, 6, 6, n) * qdd;
  w.data.Mb_llt.compute(M.template topLeftCorner<6, 6>());
  const dynamics::Vector6<S> a_b = -w.data.Mb_llt.solve(rhs);
  return M.block(0, 6, 6, n).transpose() * a_b + M.bottomRightCorner(n, n) * qdd +
         w.data.nle.tail(n);
}

/// Everything the constraints need at one instant.
struct PointOutputs {
  Eigen::VectorXd tau;
  Eigen::Matrix<double, 12, 1> terminal;  // position, orientation, twist errors to the pre-grasp frame
  double fov = 0, pitch = 0, depth = 0, pixel_vx = 0, pixel_vy = 0;
  dynamics::SE3 H_IB, H_IE;
  Eigen::Matrix<double, 6, 1> ee_twist;
};

struct PointJacobian {
  Eigen::MatrixXd tau_q, tau_qd, tau_qdd;    // n x n
  Eigen::MatrixXd via_theta, via_q, via_qd;  // 4 x {3, n, n}: fov, depth, pixel x, pixel y
  Eigen::MatrixXd term_theta, term_q, term_qd;  // 12 x {3, n, n}
};

/// The pose-dependent outputs [terminal (12), fov, depth, pixel_vx, pixel_vy] as functions of the
/// base attitude perturbation dtheta (R_IB = R_bar (1 + [dtheta]x), first order is exact for
/// derivatives at 0), q and qd.
template <typename S>
Eigen::Matrix<S, 16, 1> pose_outputs(Workspace<S>& w, int ee, const Eigen::Matrix3d& R_bar,
                                     const dynamics::Vector3<S>& dtheta, const Eigen::Vector3d& c0,
                                     const dynamics::VectorX<S>& q, const dynamics::VectorX<S>& qd,
                                     const dynamics::TargetState& tgt, double pitch_mid,
                                     const dynamics::SE3& pregrasp, dynamics::SE3Tpl<S>* H_IB_out,
                                     dynamics::SE3Tpl<S>* H_IE_out, dynamics::Vector6<S>* twist_out) {
  using V3 = dynamics::Vector3<S>;
  using M3 = dynamics::Matrix3<S>;
  dynamics::forward_kinematics(w.model, w.data, dynamics::SE3Tpl<S>::Identity(), q);
  dynamics::crba(w.model, w.data);
  dynamics::center_of_mass(w.model, w.data);
  dynamics::generalized_jacobian(w.model, w.data, ee);
  const dynamics::Vector6<S> twist_B = w.data.J_g * qd;
  const M3 R_b = R_bar.cast<S>() * (M3::Identity() + dynamics::skew<S>(dtheta));
  const V3 p_b = c0.cast<S>() - R_b * w.data.com;
  const dynamics::SE3Tpl<S>& H_BE = w.data.frame_pose[static_cast<size_t>(ee)];
  const M3 R_E = R_b * H_BE.R;
  const V3 p_E = p_b + R_b * H_BE.p;
  const V3 v_E = R_b * twist_B.template head<3>();
  const V3 w_E = R_b * twist_B.template tail<3>();

  Eigen::Matrix<S, 16, 1> out;
  // Terminal errors to the pre-grasp frame P (fixed in T).
  const Eigen::Vector3d w_T = tgt.H_IT.R * tgt.omega_T;
  const Eigen::Vector3d v_P = tgt.v_com + w_T.cross(pregrasp.p - tgt.H_IT.p);
  const M3 R_P = pregrasp.R.cast<S>();
  const M3 D = R_P.transpose() * R_E - R_E.transpose() * R_P;
  out.template segment<3>(0) = p_E - pregrasp.p.cast<S>();
  out[3] = S(0.5) * D(2, 1);
  out[4] = S(0.5) * D(0, 2);
  out[5] = S(0.5) * D(1, 0);
  out.template segment<3>(6) = v_E - v_P.cast<S>();
  out.template segment<3>(9) = w_E - w_T.cast<S>();
  // Camera constraints (Eqs. 8-10).
  const CameraView<S> cam = camera_view<S>(R_E, p_E, v_E, w_E, tgt.H_IT.R, tgt.H_IT.p, tgt.v_com);
  out[12] = (cam.pitch - S(pitch_mid)) * (cam.pitch - S(pitch_mid));
  out[13] = cam.depth;
  out[14] = cam.pixel_vx;
  out[15] = cam.pixel_vy;
  if (H_IB_out) *H_IB_out = dynamics::SE3Tpl<S>(R_b, p_b);
  if (H_IE_out) *H_IE_out = dynamics::SE3Tpl<S>(R_E, p_E);
  if (twist_out) *twist_out << v_E, w_E;
  return out;
}

/// All evaluators of one problem: a double workspace and one per AD type.
class Evaluators {
 public:
  Evaluators(const dynamics::Model& model, int ee) : ee_(ee), wd_(model), w7_(model), w14_(model), w17_(model) {}

  Eigen::Vector3d base_rate(const Eigen::VectorXd& q, const Eigen::VectorXd& qd) {
    return base_twist_body(wd_, q, qd).tail<3>();
  }

  void base_rate_with_jacobian(const Eigen::VectorXd& q, const Eigen::VectorXd& qd, Eigen::Vector3d& w,
                               Eigen::Matrix<double, 3, Eigen::Dynamic>& Aq,
                               Eigen::Matrix<double, 3, Eigen::Dynamic>& Aqd) {
    const int n = static_cast<int>(q.size());
    dynamics::VectorX<AD7> qa(n), qda(n);
    for (int j = 0; j < n; ++j) {
      qa[j] = AD7(q[j], kJoints, j);
      qda[j] = AD7(qd[j], Eigen::Matrix<double, kJoints, 1>::Zero());
    }
    const dynamics::Vector6<AD7> tw = base_twist_body(w7_, qa, qda);
    for (int a = 0; a < 3; ++a) {
      w[a] = tw[3 + a].value();
      Aq.row(a) = tw[3 + a].derivatives().head(n).transpose();
    }
    // w_B = -[M_b^-1 M_bm]_angular qd (zero momentum).
    (void)base_twist_body(wd_, q, qd);
    for (int c = 0; c < n; ++c) {
      const Eigen::Matrix<double, 6, 1> col =
          wd_.data.Mb_llt.solve(Eigen::Matrix<double, 6, 1>(wd_.data.M.block<6, 1>(0, 6 + c)));
      Aqd.col(c) = -col.tail<3>();
    }
  }

  Eigen::VectorXd torque(const Eigen::VectorXd& q, const Eigen::VectorXd& qd, const Eigen::VectorXd& qdd) {
    return joint_torque(wd_, q, qd, qdd);
  }

  void torque_with_jacobian(const Eigen::VectorXd& q, const Eigen::VectorXd& qd, const Eigen::VectorXd& qdd,
                            Eigen::VectorXd& tau, Eigen::MatrixXd& dq, Eigen::MatrixXd& dqd,
                            Eigen::MatrixXd& dqdd) {
    const int n = static_cast<int>(q.size());
    dynamics::VectorX<AD14> qa(n), qda(n), qdda(n);
    for (int j = 0; j < n; ++j) {
      qa[j] = AD14(q[j], 2 * kJoints, j);
      qda[j] = AD14(qd[j], 2 * kJoints, kJoints + j);
      qdda[j] = AD14(qdd[j], Eigen::Matrix<double, 2 * kJoints, 1>::Zero());
    }
    const dynamics::VectorX<AD14> t = joint_torque(w14_, qa, qda, qdda);
    tau.resize(n);
    dq.resize(n, n);
    dqd.resize(n, n);
    for (int i = 0; i < n; ++i) {
      tau[i] = t[i].value();
      dq.row(i) = t[i].derivatives().head(n).transpose();
      dqd.row(i) = t[i].derivatives().segment(kJoints, n).transpose();
    }
    // d tau / d qdd = M_hat = M_m - M_bm^T M_b^-1 M_bm (the generalized inertia, Eq. 25).
    dynamics::forward_kinematics(wd_.model, wd_.data, dynamics::SE3::Identity(), q);
    dynamics::crba(wd_.model, wd_.data);
    dynamics::generalized_jacobian(wd_.model, wd_.data, ee_);
    dqdd = wd_.data.M_hat;
  }

  /// Mechanical power tau^T qd and its gradient (the cost integrand is its square).
  void power_with_gradient(const Eigen::VectorXd& q, const Eigen::VectorXd& qd, const Eigen::VectorXd& qdd,
                           double& P, Eigen::RowVectorXd& dq, Eigen::RowVectorXd& dqd,
                           Eigen::RowVectorXd& dqdd) {
    Eigen::VectorXd tau;
    Eigen::MatrixXd Tq, Tqd, Tqdd;
    torque_with_jacobian(q, qd, qdd, tau, Tq, Tqd, Tqdd);
    P = tau.dot(qd);
    dq = qd.transpose() * Tq;
    dqd = qd.transpose() * Tqd + tau.transpose();
    dqdd = qd.transpose() * Tqdd;
  }

  /// The outputs at one instant of the approach; with_torque = false skips the joint torques and
  /// their Jacobian (camera points between the via points need only the camera rows).
  void point_outputs(const Eigen::Matrix3d& R_bar, const Eigen::Vector3d& c0, const Eigen::VectorXd& q,
                     const Eigen::VectorXd& qd, const Eigen::VectorXd& qdd,
                     const dynamics::TargetState& tgt, double pitch_mid, const dynamics::SE3& pregrasp,
                     PointJacobian* J, PointOutputs& out, bool with_torque = true) {
    const int n = static_cast<int>(q.size());
    Eigen::Matrix<double, 16, 1> o;
    if (!J) {
      dynamics::SE3 H_IB, H_IE;
      dynamics::Vector6<double> tw;
      o = pose_outputs<double>(wd_, ee_, R_bar, Eigen::Vector3d::Zero(), c0, q, qd, tgt, pitch_mid,
                               pregrasp, &H_IB, &H_IE, &tw);
      out.H_IB = H_IB;
      out.H_IE = H_IE;
      out.ee_twist = tw;
      if (with_torque) out.tau = torque(q, qd, qdd);
    } else {
      dynamics::VectorX<AD17> qa(n), qda(n);
      dynamics::Vector3<AD17> th;
      for (int a = 0; a < 3; ++a) th[a] = AD17(0.0, 17, a);
      for (int j = 0; j < n; ++j) {
        qa[j] = AD17(q[j], 17, 3 + j);
        qda[j] = AD17(qd[j], 17, 3 + kJoints + j);
      }
      dynamics::SE3Tpl<AD17> H_IB, H_IE;
      dynamics::Vector6<AD17> tw;
      const Eigen::Matrix<AD17, 16, 1> oa =
          pose_outputs<AD17>(w17_, ee_, R_bar, th, c0, qa, qda, tgt, pitch_mid, pregrasp, &H_IB, &H_IE, &tw);
      J->term_theta.resize(12, 3);
      J->term_q.resize(12, n);
      J->term_qd.resize(12, n);
      J->via_theta.resize(4, 3);
      J->via_q.resize(4, n);
      J->via_qd.resize(4, n);
      for (int r = 0; r < 16; ++r) {
        o[r] = oa[r].value();
        const auto& d = oa[r].derivatives();
        if (r < 12) {
          J->term_theta.row(r) = d.head<3>().transpose();
          J->term_q.row(r) = d.segment(3, n).transpose();
          J->term_qd.row(r) = d.segment(3 + kJoints, n).transpose();
        } else {
          J->via_theta.row(r - 12) = d.head<3>().transpose();
          J->via_q.row(r - 12) = d.segment(3, n).transpose();
          J->via_qd.row(r - 12) = d.segment(3 + kJoints, n).transpose();
        }
      }
      for (int a = 0; a < 3; ++a) {
        out.H_IE.p[a] = H_IE.p[a].value();
        out.H_IB.p[a] = H_IB.p[a].value();
        for (int b = 0; b < 3; ++b) {
          out.H_IE.R(a, b) = H_IE.R(a, b).value();
          out.H_IB.R(a, b) = H_IB.R(a, b).value();
        }
      }
      for (int a = 0; a < 6; ++a) out.ee_twist[a] = tw[a].value();
      if (with_torque) torque_with_jacobian(q, qd, qdd, out.tau, J->tau_q, J->tau_qd, J->tau_qdd);
    }
    out.terminal = o.head<12>();
    out.fov = o[12];
    out.depth = o[13];
    out.pixel_vx = o[14];
    out.pixel_vy = o[15];
    // The signed pitch for reports (the constraint only needs its square distance).
    out.pitch = camera_view<double>(out.H_IE.R, out.H_IE.p, out.ee_twist.head<3>(), out.ee_twist.tail<3>(),
                                    tgt.H_IT.R, tgt.H_IT.p, tgt.v_com)
                    .pitch;
  }

 private:
  int ee_;
  Workspace<double> wd_;
  Workspace<AD7> w7_;
  Workspace<AD14> w14_;
  Workspace<AD17> w17_;
};

}  // namespace tumblegrasp::planner::detail
