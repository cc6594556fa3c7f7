#pragma once
// The planner's point evaluations: the dynamics evaluation core (dynamics/free_floating.hpp, with
// its analytic derivatives) chained into the outputs the NLPs constrain. Everything is computed
// with the base at the identity pose (in B) and then rotated by the integrated base attitude.
//
// The camera and terminal outputs are small algebraic maps of the end-effector pose and twist in B,
// the CoM in B and the base attitude; they are differentiated by forward-mode AD over those 18
// intermediate values only (a few hundred flops), then chained with the core's Jacobians.

#include <unsupported/Eigen/AutoDiff>
#include <vector>

#include "tumblegrasp/core/so3.hpp"
#include "tumblegrasp/dynamics/free_floating.hpp"
#include "tumblegrasp/dynamics/target.hpp"
#include "tumblegrasp/planner/camera.hpp"

namespace tumblegrasp::planner::detail {

/// d2(c . tau)/dqd_a dqd_b = sum_i c_i ((M_b)_ia + (M_a)_ib - (M_i)_ab) (n square), M_k = dM/dq_k
/// of the joint-space inertia whose Christoffel symbols make the torques' part quadratic in qd
/// (twice Gamma_i,ab). Both structured Hessians use it.
inline Eigen::MatrixXd christoffel_contraction(const std::vector<Eigen::MatrixXd>& Mk, const Eigen::VectorXd& c) {
  const auto n = static_cast<int>(c.size());
  Eigen::MatrixXd out(n, n);
  for (int a = 0; a < n; ++a)
    for (int b = 0; b < n; ++b) {
      const auto& Ma = Mk[static_cast<size_t>(a)];
      const auto& Mb = Mk[static_cast<size_t>(b)];
      double v = 0.0;
      for (int i = 0; i < n; ++i) v += c[i] * (Mb(i, a) + Ma(i, b) - Mk[static_cast<size_t>(i)](a, b));
      out(a, b) = v;
    }
  return out;
}

/// Joint count the fixed-size output Jacobians are laid out for (the 7-joint arm).
constexpr int kJoints = 7;

/// Everything the constraints need at one instant.
struct PointOutputs {
  Eigen::VectorXd tau;
  Eigen::Matrix<double, 12, 1> terminal;  // position, orientation, twist errors to the pre-grasp frame
  double fov = 0, pitch = 0, depth = 0, pixel_vx = 0, pixel_vy = 0;
  double rel_vx = 0, rel_vy = 0;  // the apparent velocity's x, y in E (m/s): pixel_v = rel_v / depth
  dynamics::SE3 H_IB, H_IE;
  Eigen::Matrix<double, 6, 1> ee_twist;
};

struct PointJacobian {
  Eigen::MatrixXd tau_q, tau_qd, tau_qdd;       // n x n
  Eigen::MatrixXd via_theta, via_q, via_qd;     // 4 x {3, n, n}: fov, depth, rel_vx, rel_vy
  Eigen::MatrixXd term_theta, term_q, term_qd;  // 12 x {3, n, n}
};

/// The pose-dependent outputs [terminal (12), fov, depth, rel_vx, rel_vy] from the base attitude
/// R_b, the CoM c_B, and E's pose and twist in B (p_BE, R_BE, v, w); the CoM of the system is fixed
/// at c0 in I before the grasp, so p_b = c0 - R_b c_B.
template <typename S>
Eigen::Matrix<S, 16, 1> pose_outputs(const dynamics::Matrix3<S>& R_b, const dynamics::Vector3<S>& c_B,
                                     const dynamics::Vector3<S>& p_BE, const dynamics::Matrix3<S>& R_BE,
                                     const dynamics::Vector3<S>& v_B, const dynamics::Vector3<S>& w_B,
                                     const Eigen::Vector3d& c0, const dynamics::TargetState& tgt, double pitch_mid,
                                     const dynamics::SE3& pregrasp, dynamics::SE3Tpl<S>* H_IB_out,
                                     dynamics::SE3Tpl<S>* H_IE_out, dynamics::Vector6<S>* twist_out) {
  using V3 = dynamics::Vector3<S>;
  using M3 = dynamics::Matrix3<S>;
  const V3 p_b = c0.cast<S>() - R_b * c_B;
  const M3 R_E = R_b * R_BE;
  const V3 p_E = p_b + R_b * p_BE;
  const V3 v_E = R_b * v_B;
  const V3 w_E = R_b * w_B;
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
  out[14] = cam.rel_vx;
  out[15] = cam.rel_vy;
  if (H_IB_out) *H_IB_out = dynamics::SE3Tpl<S>(R_b, p_b);
  if (H_IE_out) *H_IE_out = dynamics::SE3Tpl<S>(R_E, p_E);
  if (twist_out) *twist_out << v_E, w_E;
  return out;
}

/// Evaluators of the approach (zero momentum) on the chaser model.
class Evaluators {
 public:
  Evaluators(const dynamics::Model& model, int ee) : model_(model), ee_(ee), d_(model_), frame_(model.n_joints) {}

  /// Base angular velocity in B at zero momentum.
  Eigen::Vector3d base_rate(const Eigen::VectorXd& q, const Eigen::VectorXd& qd) {
    dynamics::free_floating_kinematics(model_, d_, q);
    dynamics::free_floating_velocity(model_, d_, qd, kZero, false);
    return d_.base_twist.tail<3>();
  }

  void base_rate_with_jacobian(const Eigen::VectorXd& q, const Eigen::VectorXd& qd, Eigen::Vector3d& w,
                               Eigen::Matrix<double, 3, Eigen::Dynamic>& Aq,
                               Eigen::Matrix<double, 3, Eigen::Dynamic>& Aqd) {
    dynamics::free_floating_kinematics(model_, d_, q);
    dynamics::free_floating_velocity(model_, d_, qd, kZero, true);
    w = d_.base_twist.tail<3>();
    Aq = d_.V0_q.bottomRows<3>();
    Aqd = d_.V0_qd.bottomRows<3>();
  }

  Eigen::VectorXd torque(const Eigen::VectorXd& q, const Eigen::VectorXd& qd, const Eigen::VectorXd& qdd) {
    dynamics::free_floating_kinematics(model_, d_, q);
    dynamics::free_floating_velocity(model_, d_, qd, kZero, false);
    dynamics::free_floating_torque(model_, d_, qdd, false);
    return d_.tau;
  }

  /// Joint torques at zero momentum and their Jacobians (n x n each; d tau / d qdd = M^).
  void torque_with_jacobian(const Eigen::VectorXd& q, const Eigen::VectorXd& qd, const Eigen::VectorXd& qdd,
                            Eigen::VectorXd& tau, Eigen::MatrixXd& Tq, Eigen::MatrixXd& Tqd, Eigen::MatrixXd& Tqdd) {
    dynamics::free_floating_kinematics(model_, d_, q);
    dynamics::free_floating_velocity(model_, d_, qd, kZero, true);
    dynamics::free_floating_torque(model_, d_, qdd, true);
    tau = d_.tau;
    Tq = d_.tau_q;
    Tqd = d_.tau_qd;
    Tqdd = d_.M_hat;
  }

  /// Mechanical power tau^T qd and its gradient (the cost integrand is its square).
  void power_with_gradient(const Eigen::VectorXd& q, const Eigen::VectorXd& qd, const Eigen::VectorXd& qdd, double& P,
                           Eigen::RowVectorXd& dq, Eigen::RowVectorXd& dqd, Eigen::RowVectorXd& dqdd) {
    dynamics::free_floating_kinematics(model_, d_, q);
    dynamics::free_floating_velocity(model_, d_, qd, kZero, true);
    dynamics::free_floating_torque(model_, d_, qdd, true);
    P = d_.tau.dot(qd);
    dq.noalias() = qd.transpose() * d_.tau_q;
    dqd.noalias() = qd.transpose() * d_.tau_qd;
    dqd += d_.tau.transpose();
    dqdd.noalias() = qd.transpose() * d_.M_hat;
  }

  /// The outputs at one instant of the approach; with_torque = false skips the joint torques and
  /// their Jacobian (camera points between the via points need only the camera rows).
  void point_outputs(const Eigen::Matrix3d& R_bar, const Eigen::Vector3d& c0, const Eigen::VectorXd& q,
                     const Eigen::VectorXd& qd, const Eigen::VectorXd& qdd, const dynamics::TargetState& tgt,
                     double pitch_mid, const dynamics::SE3& pregrasp, PointJacobian* J, PointOutputs& out,
                     bool with_torque = true) {
    const bool deriv = J != nullptr;
    dynamics::free_floating_kinematics(model_, d_, q);
    dynamics::free_floating_velocity(model_, d_, qd, kZero, deriv);
    dynamics::free_floating_frame(model_, d_, ee_, deriv, frame_);
    if (with_torque) {
      dynamics::free_floating_torque(model_, d_, qdd, deriv);
      out.tau = d_.tau;
    }
    Eigen::Matrix<double, 16, 1> o;
    if (!deriv) {
      const dynamics::SE3& H_BE = frame_.pose;
      const Eigen::Vector3d v_B = frame_.twist.head<3>(), w_B = frame_.twist.tail<3>();
      dynamics::SE3 H_IB, H_IE;
      dynamics::Vector6<double> tw;
      o = pose_outputs<double>(R_bar, d_.com, H_BE.p, H_BE.R, v_B, w_B, c0, tgt, pitch_mid, pregrasp, &H_IB, &H_IE,
                               &tw);
      out.H_IB = H_IB;
      out.H_IE = H_IE;
      out.ee_twist = tw;
    } else {
      o = pose_outputs_with_jacobian(R_bar, c0, tgt, pitch_mid, pregrasp, *J, out);
      if (with_torque) {
        J->tau_q = d_.tau_q;
        J->tau_qd = d_.tau_qd;
        J->tau_qdd = d_.M_hat;
      }
    }
    store(o, tgt, out);
  }

  /// point_outputs with J at another base attitude R_bar, for the joint state of the last
  /// point_outputs call with J (its kinematics are reused; J's torque blocks are left as they are).
  void point_outputs_at_attitude(const Eigen::Matrix3d& R_bar, const Eigen::Vector3d& c0,
                                 const dynamics::TargetState& tgt, double pitch_mid, const dynamics::SE3& pregrasp,
                                 PointJacobian& J, PointOutputs& out) const {
    store(pose_outputs_with_jacobian(R_bar, c0, tgt, pitch_mid, pregrasp, J, out), tgt, out);
  }

 private:
  static void store(const Eigen::Matrix<double, 16, 1>& o, const dynamics::TargetState& tgt, PointOutputs& out) {
    out.terminal = o.head<12>();
    out.fov = o[12];
    out.depth = o[13];
    out.rel_vx = o[14];
    out.rel_vy = o[15];
    out.pixel_vx = o[14] / o[13];
    out.pixel_vy = o[15] / o[13];
    // The signed pitch for reports (the constraint only needs its square distance).
    out.pitch = camera_view<double>(out.H_IE.R, out.H_IE.p, out.ee_twist.head<3>(), out.ee_twist.tail<3>(), tgt.H_IT.R,
                                    tgt.H_IT.p, tgt.v_com)
                    .pitch;
  }

  // The 16 pose outputs (pose_outputs) at the kinematics prepared in d_ and frame_, with their
  // Jacobians into J (term_*, via_*: by forward-mode AD over the 18 intermediates, chained with the
  // core's q and qd derivatives) and the poses and twist into out.
  Eigen::Matrix<double, 16, 1> pose_outputs_with_jacobian(const Eigen::Matrix3d& R_bar, const Eigen::Vector3d& c0,
                                                          const dynamics::TargetState& tgt, double pitch_mid,
                                                          const dynamics::SE3& pregrasp, PointJacobian& J,
                                                          PointOutputs& out) const {
    const int n = model_.n_joints;
    const dynamics::SE3& H_BE = frame_.pose;
    const Eigen::Vector3d v_B = frame_.twist.head<3>(), w_B = frame_.twist.tail<3>();
    Eigen::Matrix<double, 16, 1> o;
    // Intermediates: dtheta (base attitude, right perturbation), dc_B, dp_BE, dphi (R_BE ->
    // Exp(dphi) R_BE), dv, dw; first order is exact for the derivatives at 0.
    using AD = Eigen::AutoDiffScalar<Eigen::Matrix<double, 18, 1>>;
    using V3 = dynamics::Vector3<AD>;
    using M3 = dynamics::Matrix3<AD>;
    V3 th, dc, dp, dphi, dv, dw;
    for (int a = 0; a < 3; ++a) {
      th[a] = AD(0.0, 18, a);
      dc[a] = AD(d_.com[a], 18, 3 + a);
      dp[a] = AD(H_BE.p[a], 18, 6 + a);
      dphi[a] = AD(0.0, 18, 9 + a);
      dv[a] = AD(v_B[a], 18, 12 + a);
      dw[a] = AD(w_B[a], 18, 15 + a);
    }
    const M3 R_b = R_bar.cast<AD>() * (M3::Identity() + dynamics::skew<AD>(th));
    const M3 R_BE = (M3::Identity() + dynamics::skew<AD>(dphi)) * H_BE.R.cast<AD>();
    dynamics::SE3Tpl<AD> H_IB, H_IE;
    dynamics::Vector6<AD> tw;
    const Eigen::Matrix<AD, 16, 1> oa =
        pose_outputs<AD>(R_b, dc, dp, R_BE, dv, dw, c0, tgt, pitch_mid, pregrasp, &H_IB, &H_IE, &tw);
    // d(intermediates)/dq and /dqd from the core.
    Eigen::Matrix<double, 15, Eigen::Dynamic> Iq(15, n), Iqd(15, n);
    Iq.topRows<3>() = d_.com_q;
    Iq.middleRows<6>(3) = frame_.pose_q;
    Iq.bottomRows<6>() = frame_.twist_q;
    Iqd.topRows<9>().setZero();
    Iqd.bottomRows<6>() = frame_.twist_qd;
    Eigen::Matrix<double, 16, 18> D;
    for (int r = 0; r < 16; ++r) {
      o[r] = oa[r].value();
      D.row(r) = oa[r].derivatives().transpose();
    }
    J.term_theta = D.topLeftCorner<12, 3>();
    J.term_q.noalias() = D.topRightCorner<12, 15>() * Iq;
    J.term_qd.noalias() = D.topRightCorner<12, 15>() * Iqd;
    J.via_theta = D.bottomLeftCorner<4, 3>();
    J.via_q.noalias() = D.bottomRightCorner<4, 15>() * Iq;
    J.via_qd.noalias() = D.bottomRightCorner<4, 15>() * Iqd;
    for (int a = 0; a < 3; ++a) {
      out.H_IE.p[a] = H_IE.p[a].value();
      out.H_IB.p[a] = H_IB.p[a].value();
      for (int b = 0; b < 3; ++b) {
        out.H_IE.R(a, b) = H_IE.R(a, b).value();
        out.H_IB.R(a, b) = H_IB.R(a, b).value();
      }
    }
    for (int a = 0; a < 6; ++a) out.ee_twist[a] = tw[a].value();
    return o;
  }

  inline static const Eigen::Matrix<double, 6, 1> kZero = Eigen::Matrix<double, 6, 1>::Zero();
  dynamics::Model model_;  // a copy: the workspace below is sized from it
  int ee_;
  dynamics::FreeFloatingData d_;
  dynamics::FrameMotion frame_;
};

/// Conserved momentum of the compound: linear momentum P (kg m/s) and angular momentum L_c about
/// the system CoM (kg m^2/s), both in I.
struct Momentum {
  Eigen::Vector3d P = Eigen::Vector3d::Zero();
  Eigen::Vector3d L_c = Eigen::Vector3d::Zero();
};

/// Derivatives of the base angular velocity w_B (in B) at one instant: with respect to the
/// right-trivialized attitude perturbation (R -> R Exp(dtheta)), to q and to qd.
struct RateJacobian {
  Eigen::Matrix3d theta;
  Eigen::Matrix<double, 3, kJoints> q, qd;
};

/// Evaluators of the rigidization on the compound model, whose momentum is not zero. In B the
/// conserved momentum reads [P_B; L_B] = [R^T P; R^T L_c + c_B(q) x P_B] (about B's origin), so
/// the base twist and the torques depend on the attitude R as well as on (q, qd, qdd).
class MomentumEvaluators {
 public:
  explicit MomentumEvaluators(const dynamics::Model& model) : model_(model), d_(model_) {}

  /// Base-rate terms at (q, qd); rate() then evaluates at any attitude.
  void prepare_rate(const Eigen::VectorXd& q, const Eigen::VectorXd& qd, bool derivatives) {
    dynamics::free_floating_kinematics(model_, d_, q);
    qd_ = qd;
    derivatives_ = derivatives;
  }

  /// Base angular velocity in B at attitude R for the prepared (q, qd), with its derivatives if the
  /// preparation asked for them.
  Eigen::Vector3d rate(const Eigen::Matrix3d& R, const Momentum& h, RateJacobian* J) {
    const bool deriv = J && derivatives_;
    dynamics::free_floating_velocity(model_, d_, qd_, body_momentum(R, h), deriv);
    if (deriv) {
      const Eigen::Matrix<double, 6, 6>& Vh = d_.V0_h;
      J->q = d_.V0_q.bottomRows<3>() + Vh.bottomRightCorner<3, 3>() * momentum_q(R, h);
      J->qd = d_.V0_qd.bottomRows<3>();
      J->theta = Vh.bottomRows<3>() * momentum_theta(R, h);
    }
    return d_.base_twist.tail<3>();
  }

  /// Base twist in B at attitude R for the prepared (q, qd).
  Eigen::Matrix<double, 6, 1> twist(const Eigen::Matrix3d& R, const Momentum& h) {
    dynamics::free_floating_velocity(model_, d_, qd_, body_momentum(R, h), false);
    return d_.base_twist;
  }

  /// CoM of the compound in B for the prepared q.
  const Eigen::Vector3d& com_body() const { return d_.com; }

  Eigen::VectorXd torque(const Eigen::Matrix3d& R, const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                         const Eigen::VectorXd& qdd, const Momentum& h,
                         Eigen::Matrix<double, 6, 1>* twist_B = nullptr) {
    dynamics::free_floating_kinematics(model_, d_, q);
    dynamics::free_floating_velocity(model_, d_, qd, body_momentum(R, h), false);
    dynamics::free_floating_torque(model_, d_, qdd, false);
    if (twist_B) *twist_B = d_.base_twist;
    return d_.tau;
  }

  /// Torques and their derivatives: d/dtheta (n x 3, right-trivialized attitude perturbation),
  /// d/dq, d/dqd, d/dqdd (n x n; the last is the generalized inertia M^ of Eq. 25).
  void torque_with_jacobian(const Eigen::Matrix3d& R, const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                            const Eigen::VectorXd& qdd, const Momentum& h, Eigen::VectorXd& tau,
                            Eigen::MatrixXd& dtheta, Eigen::MatrixXd& dq, Eigen::MatrixXd& dqd, Eigen::MatrixXd& dqdd) {
    dynamics::free_floating_kinematics(model_, d_, q);
    dynamics::free_floating_velocity(model_, d_, qd, body_momentum(R, h), true);
    dynamics::free_floating_torque(model_, d_, qdd, true);
    tau = d_.tau;
    dtheta.noalias() = d_.tau_h * momentum_theta(R, h);
    dq = d_.tau_q;
    dq.noalias() += d_.tau_h.rightCols<3>() * momentum_q(R, h);
    dqd = d_.tau_qd;
    dqdd = d_.M_hat;
  }

 private:
  // [P_B; L_B] for attitude R at the prepared CoM.
  Eigen::Matrix<double, 6, 1> body_momentum(const Eigen::Matrix3d& R, const Momentum& h) const {
    Eigen::Matrix<double, 6, 1> m;
    m.head<3>() = R.transpose() * h.P;
    m.tail<3>() = R.transpose() * h.L_c + d_.com.cross(Eigen::Vector3d(m.head<3>()));
    return m;
  }
  // d[P_B; L_B]/dtheta = [[P_B]x; [R^T L_c]x + [c_B]x [P_B]x] (d(R^T a)/dtheta = [R^T a]x).
  Eigen::Matrix<double, 6, 3> momentum_theta(const Eigen::Matrix3d& R, const Momentum& h) const {
    const Eigen::Vector3d P_B = R.transpose() * h.P;
    Eigen::Matrix<double, 6, 3> dm;
    dm.topRows<3>() = so3::hat(P_B);
    dm.bottomRows<3>() = so3::hat(Eigen::Vector3d(R.transpose() * h.L_c)) + so3::hat(d_.com) * so3::hat(P_B);
    return dm;
  }
  // dL_B/dq = -[P_B]x dc_B/dq (the linear part does not depend on q).
  Eigen::Matrix<double, 3, Eigen::Dynamic> momentum_q(const Eigen::Matrix3d& R, const Momentum& h) const {
    const Eigen::Vector3d P_B = R.transpose() * h.P;
    return -so3::hat(P_B) * d_.com_q;
  }

  dynamics::Model model_;
  bool derivatives_ = false;
  dynamics::FreeFloatingData d_;
  Eigen::VectorXd qd_;
};

}  // namespace tumblegrasp::planner::detail
