// The tracking phase's law (header tracking.hpp): at one (t, R_IB, q) the joint rates of the
// M^-weighted, singularity-damped inverse differential kinematics that drive E along the commanded
// relative motion to G, with the null-space reference and the saturation at the joint limits.
// Used by track() (tracking.cpp), which steps it with RKMK4 and records the samples.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include "tumblegrasp/core/so3.hpp"
#include "tumblegrasp/dynamics/free_floating.hpp"
#include "tumblegrasp/planner/tracking.hpp"

namespace tumblegrasp::planner::detail {

using dynamics::SE3;
using dynamics::TargetState;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;

// The homing profile sigma(u) = 10 u^3 - 15 u^4 + 6 u^5 on u in [0, 1] and its derivative: rest to
// rest with zero acceleration at both ends, so the relative motion is C2 across t_f1 and the end of
// homing.
inline double homing_profile(double u) {
  return u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
}
inline double homing_profile_rate(double u) {
  return 30.0 * u * u * (1.0 - u) * (1.0 - u);
}

// Duration (s) over which the null-space reference passes from the approach's final joint rates to
// the posture term: short against the 1 s posture time constant, so the self-motion that the posture
// term removes before the grasp is hardly delayed (a handover over the whole homing left more of it
// for the rigidization to absorb).
inline constexpr double kHandover = 0.5;

// Joint position and rate bounds: the URDF's (joint_limits without margin), or the planner's
// (planner_joint_limits).
using JointBounds = JointLimits;

// Everything the law computes at one (t, R_IB, q).
struct Point {
  Eigen::VectorXd qd;
  Eigen::Vector3d w_B;  // base angular velocity in B
  SE3 H_IB, H_IE, H_IG;
  Vec6 base_twist, ee_twist, grasp_twist;  // in I
  Eigen::Vector3d r_cmd;                   // commanded ^g r^{ge}
  double sigma_min = 0.0;
};

class Tracker {
 public:
  // `saturation`: the bounds the law keeps (see saturate()).
  Tracker(const Scenario& sc, const ScenarioModels& m, const TrackingOptions& o, const Eigen::VectorXd& q_pref,
          const Eigen::VectorXd& qd_start, const Eigen::Vector3d& c0, const JointBounds& saturation)
      : sc_(sc),
        m_(m),
        o_(o),
        core_(m.chaser),
        frame_(m.chaser.n_joints),
        n_(m.chaser.n_joints),
        q_pref_(q_pref),
        qd_start_(qd_start),
        c0_(c0),
        b_(saturation) {
    Y_.resize(n_, 6);
    zero_ = Eigen::VectorXd::Zero(n_);
    z_.resize(n_);
    lo_.resize(n_);
    hi_.resize(n_);
  }

  // A new start of the same phase: the null-space reference's posture and the joint rates handed
  // over at t_f1 (the approach's tracking rows predict from many starts with one Tracker).
  void restart(const Eigen::VectorXd& q_pref, const Eigen::VectorXd& qd_start) {
    q_pref_ = q_pref;
    qd_start_ = qd_start;
    offset_ = false;
  }
  // Commands the relative motion displaced by E's pose error to it at t_f1 (p: the law's point
  // there), held fixed in G, so that the feedback acts on what the saturation and the damping leave
  // of the motion and not on that initial error (the tracking rows' prediction from the approach's
  // iterates; at a converged approach the error is the NLP's tolerance).
  void hold_initial_offset(const Point& p) {
    const Eigen::Matrix3d& R_IG = p.H_IG.R;
    offset_p_ = R_IG.transpose() * (p.H_IE.p - p.H_IG.p) - p.r_cmd;
    offset_R_ = R_IG.transpose() * p.H_IE.R;
    offset_ = true;
  }

  // The law of the homing piece (homing = true) or of the dwell piece after it.
  bool eval(double t, const TargetState& tgt, bool homing, const Eigen::Matrix3d& R, const Eigen::VectorXd& q,
            Point& out) {
    const dynamics::Model& model = m_.chaser;
    const int ee = m_.end_effector_frame;
    // The dynamics' core in B (the base at the identity: the physics is invariant under a rigid
    // motion of the whole system; the approach evaluates the same way), then rotated by R_IB. At
    // zero momentum J_g, M^ and the base twist's map dV_0/dqd depend on q alone, so the velocity
    // and torque stages run once, at qd = qdd = 0, before qd is known.
    dynamics::free_floating_kinematics(model, core_, q);
    dynamics::free_floating_velocity(model, core_, zero_, Vec6::Zero(), true);
    dynamics::free_floating_torque(model, core_, zero_, false);  // for M^
    dynamics::free_floating_frame(model, core_, ee, true, frame_);
    out.H_IB = SE3(R, c0_ - R * core_.com);
    out.H_IE = out.H_IB * frame_.pose;
    dynamics::target_frame_motion(m_.target, tgt, m_.grasp_frame, out.H_IG, out.grasp_twist);

    // Commanded relative motion (header): a quintic rest-to-rest profile along z_G, then at rest at G.
    const double tau = t - sc_.t_approach;
    Eigen::Vector3d r_d = Eigen::Vector3d::Zero(), v_d = Eigen::Vector3d::Zero();
    if (homing) {
      const RelativeReference ref = homing_reference(sc_.planner, tau);
      r_d = ref.r;
      v_d = ref.v;
    }
    out.r_cmd = r_d;
    const Eigen::Matrix3d& R_IG = out.H_IG.R;
    const Eigen::Vector3d v_G = out.grasp_twist.head<3>(), w_G = out.grasp_twist.tail<3>();
    const Eigen::Vector3d r_I = R_IG * (offset_ ? Eigen::Vector3d(r_d + offset_p_) : r_d);
    const Eigen::Vector3d p_des = out.H_IG.p + r_I;
    Vec6 u;
    u.head<3>() = v_G + w_G.cross(r_I) + R_IG * v_d;
    u.tail<3>() = w_G;
    u.head<3>() += o_.task_gain * (p_des - out.H_IE.p);
    const Eigen::Matrix3d R_des = offset_ ? Eigen::Matrix3d(R_IG * offset_R_) : R_IG;
    u.tail<3>() += o_.task_gain * so3::log(R_des * out.H_IE.R.transpose());
    Vec6 u_B;
    u_B.head<3>() = R.transpose() * u.head<3>();
    u_B.tail<3>() = R.transpose() * u.tail<3>();

    // M^-weighted pseudo-inverse J^# = M^-1 J^T (J M^-1 J^T + lambda^2 / m 1)^-1, damped only near a
    // kinematic singularity (the weighting does not change J_g's rank). It minimizes
    // |J qd - u|^2 + lambda^2 qd^T (M^ / m) qd with m = tr(M^) / n, so lambda is in the units of J_g's
    // singular values whatever the inertia scale.
    const auto& J = frame_.twist_qd;  // J_g in B
    M_hat_llt_.compute(core_.M_hat);
    Y_ = J.transpose();
    M_hat_llt_.solveInPlace(Y_);
    Mat6 A = J * Y_;
    out.sigma_min = damp(J, core_.M_hat, A);
    const Eigen::LDLT<Mat6> A_ldlt(A);
    // Null-space reference: the approach's final joint rates handed over to the posture term along
    // the homing profile, so qd is continuous at t_f1 (J qd_start is the task twist there).
    z_ = o_.nullspace_gain * (q_pref_ - q);
    if (homing) {
      const double beta = homing_profile(std::clamp(tau / kHandover, 0.0, 1.0));
      z_ = beta * z_ + (1.0 - beta) * qd_start_;
    }
    const Vec6 Jz = J * z_;
    out.qd = Y_ * A_ldlt.solve(u_B - Jz) + z_;  // J^# u + (1 - J^# J) z
    if (o_.saturate_limits) saturate(q, u_B, out.qd);

    const Vec6 tw = core_.V0_qd * out.qd;  // the base twist in B (Eq. 32 at zero momentum)
    out.w_B = tw.tail<3>();
    out.base_twist.head<3>() = R * tw.head<3>();
    out.base_twist.tail<3>() = R * tw.tail<3>();
    const Vec6 e_B = J * out.qd;
    out.ee_twist.head<3>() = R * e_B.head<3>();
    out.ee_twist.tail<3>() = R * e_B.tail<3>();
    return out.qd.allFinite() && out.H_IB.p.allFinite() && out.w_B.allFinite();
  }

  // Damps A = J W^-1 J^T near a kinematic singularity of J (see eval); returns J's sigma_min.
  template <typename JacobianT, typename WeightT>
  double damp(const JacobianT& J, const WeightT& W, Mat6& A) const {
    const Mat6 JJt = J * J.transpose();
    Eigen::SelfAdjointEigenSolver<Mat6> eig(JJt, Eigen::EigenvaluesOnly);
    const double sigma_min = std::sqrt(std::max(0.0, eig.eigenvalues()(0)));
    if (sigma_min < o_.singular_threshold) {
      const double r = sigma_min / o_.singular_threshold;
      const double m_bar = W.trace() / static_cast<double>(W.rows());
      A.diagonal().array() += o_.max_damping * o_.max_damping * (1.0 - r * r) / m_bar;
    }
    return sigma_min;
  }

  // Saturation in the null space (header): while some free joint's rate leaves its bounds and more
  // free joints remain than the task has rows, the worst one is fixed on the bound it leaves and the
  // least-energy problem min (qd - z)^T M^ (qd - z) s.t. J qd = u is solved again over the others.
  void saturate(const Eigen::VectorXd& q, const Vec6& u_B, Eigen::VectorXd& qd) {
    const auto& J = frame_.twist_qd;
    bool inside = true;
    for (int j = 0; j < n_; ++j) {
      lo_[j] = std::clamp(o_.limit_gain * (b_.q_lo[j] - q[j]), -b_.qd_max[j], b_.qd_max[j]);
      hi_[j] = std::clamp(o_.limit_gain * (b_.q_hi[j] - q[j]), -b_.qd_max[j], b_.qd_max[j]);
      inside = inside && qd[j] >= lo_[j] && qd[j] <= hi_[j];
    }
    if (inside) return;  // the common case: nothing to saturate
    std::vector<int> F(static_cast<size_t>(n_)), S;
    for (int j = 0; j < n_; ++j) F[static_cast<size_t>(j)] = j;
    while (static_cast<int>(F.size()) > 6) {
      size_t worst = F.size();
      double excess = 0.0;
      for (size_t i = 0; i < F.size(); ++i) {
        const int j = F[i];
        const double e = std::max(qd[j] - hi_[j], lo_[j] - qd[j]);
        if (e > excess) {
          excess = e;
          worst = i;
        }
      }
      if (worst == F.size()) return;
      const int js = F[worst];
      qd[js] = std::clamp(qd[js], lo_[js], hi_[js]);
      S.push_back(js);
      F.erase(F.begin() + static_cast<std::ptrdiff_t>(worst));
      // Optimality: M_FF e_F + M_FS e_S + J_F^T lambda = 0 with e = qd - z, and J_F qd_F = u - J_S qd_S.
      const Eigen::MatrixXd M_FF = core_.M_hat(F, F);
      const Eigen::LLT<Eigen::MatrixXd> llt(M_FF);
      const Eigen::MatrixXd J_F = J(Eigen::all, F);
      const Eigen::VectorXd e_S = qd(S) - z_(S);
      const Eigen::VectorXd e0 = -llt.solve(core_.M_hat(F, S) * e_S);
      const Eigen::MatrixXd Y_F = llt.solve(J_F.transpose());
      Mat6 A_F = J_F * Y_F;
      damp(J_F, M_FF, A_F);
      const Eigen::VectorXd base = z_(F) + e0;
      const Vec6 rhs = u_B - J(Eigen::all, S) * qd(S) - J_F * base;
      qd(F) = base + Y_F * Eigen::LDLT<Mat6>(A_F).solve(rhs);
    }
  }

  // Joint torques of the free-floating motion at zero momentum: the base acceleration is the one
  // for which no wrench acts on the base (Eq. 1, first block row = 0).
  Eigen::VectorXd torque(const Eigen::VectorXd& q, const Eigen::VectorXd& qd, const Eigen::VectorXd& qdd) {
    const dynamics::Model& model = m_.chaser;
    dynamics::free_floating_kinematics(model, core_, q);
    dynamics::free_floating_velocity(model, core_, qd, Vec6::Zero(), false);
    dynamics::free_floating_torque(model, core_, qdd, false);
    return core_.tau;
  }

 private:
  const Scenario& sc_;
  const ScenarioModels& m_;
  const TrackingOptions& o_;
  dynamics::FreeFloatingData core_;
  dynamics::FrameMotion frame_;
  Eigen::LLT<Eigen::MatrixXd> M_hat_llt_;
  int n_;
  Eigen::VectorXd q_pref_, qd_start_;
  Eigen::Vector3d c0_;
  Eigen::Matrix<double, Eigen::Dynamic, 6> Y_;
  Eigen::VectorXd z_, zero_;
  const JointBounds& b_;     // saturation bounds
  Eigen::VectorXd lo_, hi_;  // rate bounds at the current q
  bool offset_ = false;      // hold_initial_offset()
  Eigen::Vector3d offset_p_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d offset_R_ = Eigen::Matrix3d::Identity();
};

// The posture the law's null-space reference pulls toward: the approach's final configuration
// pulled inside twice the planner's position margin. The approach may end with a joint on its
// margin-tightened bound (often the wrist roll), and G's rotation during tracking would otherwise
// carry it past the URDF limit.
inline Eigen::VectorXd preferred_posture(const dynamics::Model& model, const PlannerSettings& ps,
                                         const Eigen::VectorXd& q_end) {
  return q_end.cwiseMax((model.q_min.array() + 2.0 * ps.position_margin).matrix())
      .cwiseMin((model.q_max.array() - 2.0 * ps.position_margin).matrix());
}

// A coarse run of the tracking law (the default gains, the saturation on at the planner's bounds,
// as track() steps it; the initial pose error held, Tracker::hold_initial_offset) for the approach
// NLP's tracking rows: from one approach end state it returns the law's joint
// rates at the nodes of the tracking phase stepped with RKMK4 steps of at most `step` s (track()
// takes planner.tracking_step). It records nothing else and checks no limit and no collision. Not
// real-time: the posture of each run and the saturation of a joint allocate.
class TrackingPredictor {
 public:
  // tgt: the Target at t_f1; c0: the system's CoM in I (m), fixed before the grasp; step (s) > 0.
  TrackingPredictor(const Scenario& sc, const ScenarioModels& m, const TargetState& tgt, const Eigen::Vector3d& c0,
                    double step);
  ~TrackingPredictor();
  TrackingPredictor(const TrackingPredictor&) = delete;
  TrackingPredictor& operator=(const TrackingPredictor&) = delete;

  // The rates at every node from t_f1 to the end of tracking (n x nodes(), rad/s) from base
  // attitude R (R_IB at t_f1), q and qd (the approach's final joint state). False if the law fails
  // (a non-finite rate); qd_out is then partly filled.
  bool run(const Eigen::Matrix3d& R, const Eigen::VectorXd& q, const Eigen::VectorXd& qd, Eigen::MatrixXd& qd_out);
  int nodes() const;

 private:
  struct State;
  std::unique_ptr<State> s_;
};

}  // namespace tumblegrasp::planner::detail
