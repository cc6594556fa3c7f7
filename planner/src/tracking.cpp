#include "tumblegrasp/planner/tracking.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <sstream>
#include <vector>

#include "tumblegrasp/core/error.hpp"
#include "tumblegrasp/core/so3.hpp"
#include "tumblegrasp/dynamics/algorithms.hpp"

namespace tumblegrasp::planner {

using dynamics::SE3;
using dynamics::TargetState;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;

const char* to_string(TrackingStatus s) noexcept {
  switch (s) {
    case TrackingStatus::Ok: return "Ok";
    case TrackingStatus::LimitViolated: return "LimitViolated";
    case TrackingStatus::NumericalFailure: return "NumericalFailure";
    case TrackingStatus::CollisionViolated: return "CollisionViolated";
  }
  return "Unknown";
}

const char* to_string(LimitKind k) noexcept {
  switch (k) {
    case LimitKind::None: return "none";
    case LimitKind::Position: return "position";
    case LimitKind::Velocity: return "velocity";
  }
  return "unknown";
}

synthesizer::SolveStats tracking_stats(const TrackingResult& r) {
  synthesizer::SolveStats s;
  s.solver_status = 0;
  s.iterations = r.iterations;
  s.max_constraint_violation = r.max_violation;
  return s;
}

namespace {

// The homing profile sigma(u) = 10 u^3 - 15 u^4 + 6 u^5 on u in [0, 1] and its derivative: rest to
// rest with zero acceleration at both ends, so the relative motion is C2 across t_f1 and the end of
// homing.
double homing_profile(double u) { return u * u * u * (10.0 - 15.0 * u + 6.0 * u * u); }
double homing_profile_rate(double u) { return 30.0 * u * u * (1.0 - u) * (1.0 - u); }

// Duration (s) over which the null-space reference passes from the approach's final joint rates to
// the posture term: short against the 1 s posture time constant, so the self-motion that the posture
// term removes before the grasp is hardly delayed (a handover over the whole homing left more of it
// for the rigidization to absorb).
constexpr double kHandover = 0.5;

// Separates the two samples of the doubled node at the end of homing (s). Small against any step,
// large against the rounding of maneuver times (~4e-15 s at 20 s).
constexpr double kDoubledNodeGap = 1e-6;


std::string num(double v) {
  std::ostringstream s;
  s.precision(17);
  s << v;
  return s.str();
}

void require(bool ok, const std::string& message) {
  if (!ok) throw Error("track: " + message, ErrorKind::Usage);
}

// Joint position and rate bounds: the URDF's, or the planner's (position margin and velocity
// fraction applied).
struct JointBounds {
  Eigen::VectorXd q_lo, q_hi, qd_max;
  JointBounds(const dynamics::Model& model, double margin, double velocity_fraction)
      : q_lo(model.q_min.array() + margin), q_hi(model.q_max.array() - margin),
        qd_max(model.qd_max * velocity_fraction) {}
};

// Everything the law computes at one (t, R_IB, q).
struct Point {
  Eigen::VectorXd qd;
  Eigen::Vector3d w_B;   // base angular velocity in B
  SE3 H_IB, H_IE, H_IG;
  Vec6 base_twist, ee_twist, grasp_twist;  // in I
  Eigen::Vector3d r_cmd;                   // commanded ^g r^{ge}
  double sigma_min = 0.0;
};

class Tracker {
 public:
  // `saturation`: the bounds the law keeps (see saturate()).
  Tracker(const Scenario& sc, const ScenarioModels& m, const TrackingOptions& o,
          const Eigen::VectorXd& q_pref, const Eigen::VectorXd& qd_start, const Eigen::Vector3d& c0,
          const JointBounds& saturation)
      : sc_(sc), m_(m), o_(o), d_(m.chaser), n_(m.chaser.n_joints), q_pref_(q_pref), qd_start_(qd_start), c0_(c0),
        b_(saturation) {
    Y_.resize(n_, 6);
    z_.resize(n_);
    lo_.resize(n_);
    hi_.resize(n_);
  }

  // The law of the homing piece (homing = true) or of the dwell piece after it.
  bool eval(double t, const TargetState& tgt, bool homing, const Eigen::Matrix3d& R,
            const Eigen::VectorXd& q, Point& out) {
    const dynamics::Model& model = m_.chaser;
    const int ee = m_.end_effector_frame;
    // Kinematics with the base at the identity (the physics is invariant under a rigid motion of
    // the whole system; the approach evaluates the same way), then rotated by R_IB.
    dynamics::forward_kinematics(model, d_, SE3::Identity(), q);
    dynamics::crba(model, d_);
    dynamics::center_of_mass(model, d_);
    dynamics::generalized_jacobian(model, d_, ee);
    out.H_IB = SE3(R, c0_ - R * d_.com);
    out.H_IE = out.H_IB * d_.frame_pose[static_cast<size_t>(ee)];
    dynamics::target_frame_motion(m_.target, tgt, m_.grasp_frame, out.H_IG, out.grasp_twist);

    // Commanded relative motion (header): a quintic rest-to-rest profile along z_G, then at rest at G.
    const double s = sc_.planner.pregrasp_standoff, Th = sc_.planner.homing_duration;
    const double tau = t - sc_.t_approach;
    const double uh = std::clamp(tau / Th, 0.0, 1.0);
    Eigen::Vector3d r_d = Eigen::Vector3d::Zero(), v_d = Eigen::Vector3d::Zero();
    if (homing) {
      r_d.z() = -s * (1.0 - homing_profile(uh));
      v_d.z() = s * homing_profile_rate(uh) / Th;
    }
    out.r_cmd = r_d;
    const Eigen::Matrix3d& R_IG = out.H_IG.R;
    const Eigen::Vector3d v_G = out.grasp_twist.head<3>(), w_G = out.grasp_twist.tail<3>();
    const Eigen::Vector3d r_I = R_IG * r_d;
    const Eigen::Vector3d p_des = out.H_IG.p + r_I;
    Vec6 u;
    u.head<3>() = v_G + w_G.cross(r_I) + R_IG * v_d;
    u.tail<3>() = w_G;
    u.head<3>() += o_.task_gain * (p_des - out.H_IE.p);
    u.tail<3>() += o_.task_gain * so3::log(R_IG * out.H_IE.R.transpose());
    Vec6 u_B;
    u_B.head<3>() = R.transpose() * u.head<3>();
    u_B.tail<3>() = R.transpose() * u.tail<3>();

    // M^-weighted pseudo-inverse J^# = M^-1 J^T (J M^-1 J^T + lambda^2 / m 1)^-1, damped only near a
    // kinematic singularity (the weighting does not change J_g's rank). It minimizes
    // |J qd - u|^2 + lambda^2 qd^T (M^ / m) qd with m = tr(M^) / n, so lambda is in the units of J_g's
    // singular values whatever the inertia scale.
    const auto& J = d_.J_g;
    d_.M_hat_llt.compute(d_.M_hat);
    Y_ = J.transpose();
    d_.M_hat_llt.solveInPlace(Y_);
    Mat6 A = J * Y_;
    out.sigma_min = damp(J, d_.M_hat, A);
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

    Vec6 tw;
    dynamics::base_twist_from_momentum(model, d_, Vec6::Zero(), out.qd, tw);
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
    const auto& J = d_.J_g;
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
      const Eigen::MatrixXd M_FF = d_.M_hat(F, F);
      const Eigen::LLT<Eigen::MatrixXd> llt(M_FF);
      const Eigen::MatrixXd J_F = J(Eigen::all, F);
      const Eigen::VectorXd e_S = qd(S) - z_(S);
      const Eigen::VectorXd e0 = -llt.solve(d_.M_hat(F, S) * e_S);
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
    dynamics::forward_kinematics(model, d_, SE3::Identity(), q);
    dynamics::crba(model, d_);
    Vec6 tw;
    dynamics::base_twist_from_momentum(model, d_, Vec6::Zero(), qd, tw);
    Eigen::VectorXd nu(6 + n_);
    nu << tw, qd;
    dynamics::nonlinear_effects(model, d_, nu);
    const Vec6 rhs = d_.nle.head<6>() + d_.M.block(0, 6, 6, n_) * qdd;
    d_.Mb_llt.compute(d_.M.topLeftCorner<6, 6>());
    const Vec6 a_b = -d_.Mb_llt.solve(rhs);
    return d_.M.block(0, 6, 6, n_).transpose() * a_b + d_.M.bottomRightCorner(n_, n_) * qdd +
           d_.nle.tail(n_);
  }

 private:
  const Scenario& sc_;
  const ScenarioModels& m_;
  const TrackingOptions& o_;
  dynamics::Data d_;
  int n_;
  Eigen::VectorXd q_pref_, qd_start_;
  Eigen::Vector3d c0_;
  Eigen::Matrix<double, Eigen::Dynamic, 6> Y_;
  Eigen::VectorXd z_;
  const JointBounds& b_;     // saturation bounds
  Eigen::VectorXd lo_, hi_;  // rate bounds at the current q
};

void validate(const Scenario& sc, const ScenarioModels& m, const Eigen::Vector3d& omega_T0,
              const TrackingStart& start, const Eigen::VectorXd& q_pref, const TrackingOptions& o) {
  const int n = m.chaser.n_joints;
  const PlannerSettings& ps = sc.planner;
  require(n >= 1, "model '" + m.chaser.name + "' has no joints");
  require(m.end_effector_frame >= 0 && m.end_effector_frame < static_cast<int>(m.chaser.frames.size()),
          "models.end_effector_frame " + std::to_string(m.end_effector_frame) + " is not a frame of '" +
              m.chaser.name + "'");
  require(m.grasp_frame >= 0 && m.grasp_frame < static_cast<int>(m.target.frames.size()),
          "models.grasp_frame " + std::to_string(m.grasp_frame) + " is not a frame of the Target");
  require(omega_T0.allFinite(), "omega_T0 (tumble key, rad/s) must be finite");
  auto vec = [&](const Eigen::VectorXd& v, const char* name) {
    require(v.size() == n, std::string(name) + ": has " + std::to_string(v.size()) + " entries, expected " +
                               std::to_string(n) + " (joints of '" + m.chaser.name + "')");
    require(v.allFinite(), std::string(name) + ": contains NaN or inf");
  };
  vec(start.q, "start.q");
  vec(start.qd, "start.qd");
  vec(q_pref, "q_preferred");
  require(start.H_IB.R.allFinite() && start.H_IB.p.allFinite(), "start.H_IB: contains NaN or inf");
  const double orth = (start.H_IB.R.transpose() * start.H_IB.R - Eigen::Matrix3d::Identity()).norm();
  require(orth <= 1e-9 && start.H_IB.R.determinant() > 0.0,
          "start.H_IB.R: is not a rotation (|R^T R - 1| = " + num(orth) + ", det = " +
              num(start.H_IB.R.determinant()) + "), expected |R^T R - 1| <= 1e-9 and det > 0");
  require(std::isfinite(sc.t_approach) && sc.t_approach >= 0.0,
          "scenario t_approach (t_f1) = " + num(sc.t_approach) + " s, expected finite and >= 0");
  require(std::isfinite(sc.t_tracking) && sc.t_tracking > 0.0,
          "scenario t_tracking = " + num(sc.t_tracking) + " s, expected > 0");
  require(std::isfinite(ps.tracking_step) && ps.tracking_step > 0.0,
          "planner.tracking_step = " + num(ps.tracking_step) + " s, expected > 0");
  require(sc.t_tracking / ps.tracking_step <= 1e6,
          "planner.tracking_step = " + num(ps.tracking_step) + " s gives more than 1e6 steps over " +
              num(sc.t_tracking) + " s");
  require(std::isfinite(ps.homing_duration) && ps.homing_duration > 0.0 && ps.homing_duration <= sc.t_tracking,
          "planner.homing_duration = " + num(ps.homing_duration) + " s, expected in (0, t_tracking = " +
              num(sc.t_tracking) + "]");
  require(std::isfinite(ps.pregrasp_standoff) && ps.pregrasp_standoff >= 0.0,
          "planner.pregrasp_standoff = " + num(ps.pregrasp_standoff) + " m, expected finite and >= 0");
  require(std::isfinite(ps.position_margin) && ps.position_margin >= 0.0,
          "planner.position_margin = " + num(ps.position_margin) + " rad, expected >= 0");
  require(std::isfinite(ps.velocity_fraction) && ps.velocity_fraction > 0.0,
          "planner.velocity_fraction = " + num(ps.velocity_fraction) + ", expected > 0");
  require(std::isfinite(o.task_gain) && o.task_gain >= 0.0, "options.task_gain = " + num(o.task_gain) +
                                                                " 1/s, expected finite and >= 0");
  require(std::isfinite(o.nullspace_gain) && o.nullspace_gain >= 0.0,
          "options.nullspace_gain = " + num(o.nullspace_gain) + " 1/s, expected finite and >= 0");
  require(std::isfinite(o.singular_threshold) && o.singular_threshold >= 0.0,
          "options.singular_threshold = " + num(o.singular_threshold) + ", expected finite and >= 0");
  require(std::isfinite(o.max_damping) && o.max_damping >= 0.0,
          "options.max_damping = " + num(o.max_damping) + ", expected finite and >= 0");
  require(std::isfinite(o.limit_gain) && o.limit_gain > 0.0,
          "options.limit_gain = " + num(o.limit_gain) + " 1/s, expected finite and > 0");
}

// d/dt of the rows of `f` at the (possibly non-uniform) times `t`, within one smooth piece
// [first, last]: 3-point formulas (central inside, one-sided at the ends).
void differentiate(const Eigen::VectorXd& t, const Eigen::MatrixXd& f, int first, int last, Eigen::MatrixXd& df) {
  const int k = last - first + 1;
  if (k <= 1) {
    if (k == 1) df.col(first).setZero();
    return;
  }
  if (k == 2) {
    const Eigen::VectorXd d = (f.col(last) - f.col(first)) / (t(last) - t(first));
    df.col(first) = d;
    df.col(last) = d;
    return;
  }
  for (int i = first; i <= last; ++i) {
    const int c = std::clamp(i, first + 1, last - 1);  // centre of the 3-point stencil
    const double t0 = t(c - 1), t1 = t(c), t2 = t(c + 1), x = t(i);
    // Derivative of the Lagrange interpolant through (t0, t1, t2) at x.
    const double l0 = ((x - t1) + (x - t2)) / ((t0 - t1) * (t0 - t2));
    const double l1 = ((x - t0) + (x - t2)) / ((t1 - t0) * (t1 - t2));
    const double l2 = ((x - t0) + (x - t1)) / ((t2 - t0) * (t2 - t1));
    df.col(i) = l0 * f.col(c - 1) + l1 * f.col(c) + l2 * f.col(c + 1);
  }
}

}  // namespace

TrackingResult track(const Scenario& sc, const ScenarioModels& m, const Eigen::Vector3d& omega_T0,
                     const TrackingStart& start, const Eigen::VectorXd& q_preferred,
                     const TrackingOptions& options) {
  validate(sc, m, omega_T0, start, q_preferred, options);
  const dynamics::Model& model = m.chaser;
  const PlannerSettings& ps = sc.planner;
  const int n = model.n_joints;
  const double t1 = sc.t_approach, t2 = sc.t_approach + sc.t_tracking;
  const double Th = ps.homing_duration;
  const double ts = t1 + Th;

  // The CoM stays where the start state puts it (zero linear momentum).
  Eigen::Vector3d c0;
  {
    dynamics::Data d(model);
    dynamics::forward_kinematics(model, d, start.H_IB, start.q);
    dynamics::center_of_mass(model, d);
    c0 = d.com;
  }
  // The law keeps the planner's limits (the rigidization NLP starts from the grasp state and holds
  // them from its first via point); the status checks those or the nominal ones.
  const JointBounds planner_bounds(model, ps.position_margin, ps.velocity_fraction);
  const JointBounds checked = options.nominal_limits ? JointBounds(model, 0.0, 1.0) : planner_bounds;
  const Eigen::VectorXd& q_lo = checked.q_lo;
  const Eigen::VectorXd& q_hi = checked.q_hi;
  const Eigen::VectorXd& qd_max = checked.qd_max;

  // Step plan: the homing piece [t1, ts] in N1 equal steps; the dwell piece starts with the tiny
  // step to the doubled node, then N2 equal steps to t2.
  struct Piece {
    bool homing;
    double t_begin, t_end;
    int steps;
    bool lead_step;  // first step is the kDoubledNodeGap step
  };
  std::vector<Piece> pieces;
  pieces.push_back({true, t1, ts, std::max(1, static_cast<int>(std::ceil(Th / ps.tracking_step - 1e-9))), false});
  const double dwell = t2 - ts - kDoubledNodeGap;
  if (dwell > 0.0)
    pieces.push_back({false, ts, t2, std::max(1, static_cast<int>(std::ceil(dwell / ps.tracking_step - 1e-9))), true});

  TargetState tgt;
  tgt = dynamics::propagate_target(m.target, target_initial_state(sc, omega_T0), t1);  // as ApproachProblem::pregrasp_pose(t_f1)

  Tracker tr(sc, m, options, q_preferred, start.qd, c0, planner_bounds);
  TrackingResult res;
  std::vector<double> times;
  std::vector<Eigen::VectorXd> qs, qds;
  std::vector<Vec6> btw, etw, gtw;
  std::vector<double> perr, oerr, sig;
  std::vector<Eigen::Vector4d> quats;
  std::vector<Eigen::Vector3d> rel_p;
  std::vector<Vec6> rel_tw;
  int homing_last = -1;  // index of the last homing sample
  bool failed = false;

  // Collision checks at every node (pairs allowed near the grasp excepted), against half the margin.
  const collision::CollisionModel* cm = m.collision.get();
  std::optional<collision::CollisionData> cdata;
  std::optional<dynamics::Data> cfk;
  if (cm) {
    cdata.emplace(*cm);
    cfk.emplace(model);
  }
  bool collided = false;
  double least_clearance = std::numeric_limits<double>::infinity();
  auto check_collisions = [&](double t, const Eigen::VectorXd& q, const dynamics::SE3& H_IB, const TargetState& st) {
    if (!cm) return;
    dynamics::forward_kinematics(model, *cfk, dynamics::SE3::Identity(), q);
    collision::compute_distances(*cm, *cdata, *cfk, H_IB, st.H_IT, false);
    for (size_t k = 0; k < cm->pairs().size(); ++k) {
      const collision::CollisionPair& pr = cm->pairs()[k];
      if (pr.near_grasp_allowed) continue;
      const double d = cdata->pairs[k].distance, bound = 0.5 * pr.margin;
      const CollisionClearance c{pr.name, collision::group_name(pr.group), t, d, bound};
      if (d - bound < least_clearance) {
        least_clearance = d - bound;
        res.closest_pair = c;
      }
      if (d < bound && !collided) {
        collided = true;
        res.first_collision = c;
      }
    }
  };

  auto record = [&](double t, const Eigen::VectorXd& q, const Point& p, const TargetState& st) {
    check_collisions(t, q, p.H_IB, st);
    times.push_back(t);
    qs.push_back(q);
    qds.push_back(p.qd);
    res.H_IB.push_back(p.H_IB);
    res.H_IE.push_back(p.H_IE);
    res.H_IG.push_back(p.H_IG);
    btw.push_back(p.base_twist);
    etw.push_back(p.ee_twist);
    gtw.push_back(p.grasp_twist);
    sig.push_back(p.sigma_min);
    // Executed relative motion in the conventions of sampled_reference.hpp.
    const Eigen::Matrix3d& R_IG = p.H_IG.R;
    const Eigen::Vector3d d = p.H_IE.p - p.H_IG.p;
    const Eigen::Vector3d v_G = p.grasp_twist.head<3>(), w_G = p.grasp_twist.tail<3>();
    const Eigen::Matrix3d R_ge = R_IG.transpose() * p.H_IE.R;
    const Eigen::Vector3d r_ge = R_IG.transpose() * d;
    Vec6 tw;
    tw.head<3>() = R_IG.transpose() * (p.ee_twist.head<3>() - v_G - w_G.cross(d));
    tw.tail<3>() = R_IG.transpose() * (p.ee_twist.tail<3>() - w_G);
    Eigen::Vector4d qw = dynamics::quaternion_wxyz(R_ge);
    if (!quats.empty() && quats.back().dot(qw) < 0.0) qw = -qw;  // sign-continuous
    quats.push_back(qw);
    rel_p.push_back(r_ge);
    rel_tw.push_back(tw);
    perr.push_back((r_ge - p.r_cmd).norm());
    oerr.push_back(so3::log(R_ge).norm());
    // Limits, joint order, position before velocity.
    for (int j = 0; j < n; ++j) {
      auto check = [&](LimitKind kind, double value, double excess, double limit) {
        if (!(excess > 0.0)) return;
        res.max_violation = std::max(res.max_violation, excess);
        if (res.first_violation.kind == LimitKind::None) {
          res.first_violation.kind = kind;
          res.first_violation.joint = j;
          res.first_violation.joint_name = model.joint_names[static_cast<size_t>(j)];
          res.first_violation.time = t;
          res.first_violation.value = value;
          res.first_violation.limit = limit;
        }
      };
      if (q[j] < q_lo[j]) check(LimitKind::Position, q[j], q_lo[j] - q[j], q_lo[j]);
      if (q[j] > q_hi[j]) check(LimitKind::Position, q[j], q[j] - q_hi[j], q_hi[j]);
      if (std::abs(p.qd[j]) > qd_max[j])
        check(LimitKind::Velocity, p.qd[j], std::abs(p.qd[j]) - qd_max[j], std::copysign(qd_max[j], p.qd[j]));
    }
    res.final_state.target = st;
  };

  Eigen::Matrix3d R = start.H_IB.R;
  Eigen::VectorXd q = start.q;
  Point p1, p2, p3, p4;
  Eigen::VectorXd q_stage(n);
  double t = t1;
  for (const Piece& pc : pieces) {
    if (failed) break;
    const double h_main = (pc.t_end - pc.t_begin - (pc.lead_step ? kDoubledNodeGap : 0.0)) / pc.steps;
    const int total = pc.steps + (pc.lead_step ? 1 : 0);
    // The first stage of a piece's first step: the law changes between pieces, so the last node's
    // sample of the previous piece cannot be reused.
    if (!tr.eval(t, tgt, pc.homing, R, q, p1)) {
      failed = true;
      break;
    }
    if (pc.homing) {
      record(t, q, p1, tgt);
      homing_last = 0;
      res.start_velocity_step = (p1.qd - start.qd).cwiseAbs().maxCoeff();
    }
    for (int k = 0; k < total; ++k) {
      // Node times from the piece's start so they do not accumulate rounding; the last is exact.
      double t_next;
      if (k == total - 1) t_next = pc.t_end;
      else if (pc.lead_step) t_next = pc.t_begin + kDoubledNodeGap + k * h_main;
      else t_next = pc.t_begin + (k + 1) * h_main;
      const double h = t_next - t;
      const TargetState tgt_mid = dynamics::propagate_target(m.target, tgt, 0.5 * h);
      const TargetState tgt_next = dynamics::propagate_target(m.target, tgt_mid, 0.5 * h);
      // RKMK4 on SO(3) x R^n (header); p1 is the law at the current node.
      const Eigen::Vector3d k1 = p1.w_B;
      Eigen::Vector3d th = 0.5 * h * k1;
      q_stage = q + 0.5 * h * p1.qd;
      bool ok = tr.eval(t + 0.5 * h, tgt_mid, pc.homing, R * so3::exp(th), q_stage, p2);
      const Eigen::Vector3d k2 = so3::right_jacobian_inverse(th) * p2.w_B;
      th = 0.5 * h * k2;
      q_stage = q + 0.5 * h * p2.qd;
      ok = ok && tr.eval(t + 0.5 * h, tgt_mid, pc.homing, R * so3::exp(th), q_stage, p3);
      const Eigen::Vector3d k3 = so3::right_jacobian_inverse(th) * p3.w_B;
      th = h * k3;
      q_stage = q + h * p3.qd;
      ok = ok && tr.eval(t + h, tgt_next, pc.homing, R * so3::exp(th), q_stage, p4);
      const Eigen::Vector3d k4 = so3::right_jacobian_inverse(th) * p4.w_B;
      if (!ok) {
        failed = true;
        break;
      }
      const Eigen::Vector3d th_end = h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
      q += h / 6.0 * (p1.qd + 2.0 * p2.qd + 2.0 * p3.qd + p4.qd);
      R = R * so3::exp(th_end);
      t = t_next;
      tgt = tgt_next;
      ++res.iterations;
      // The node's sample with this piece's law (at ts: the homing law, i.e. the left limit); it is
      // also the first stage of the next step.
      if (!tr.eval(t, tgt, pc.homing, R, q, p1)) {
        failed = true;
        break;
      }
      record(t, q, p1, tgt);
      if (pc.homing) homing_last = static_cast<int>(times.size()) - 1;
    }
  }

  const int K = static_cast<int>(times.size());
  res.status = failed ? TrackingStatus::NumericalFailure
                : res.first_violation.kind != LimitKind::None ? TrackingStatus::LimitViolated
                : collided                                    ? TrackingStatus::CollisionViolated
                                                              : TrackingStatus::Ok;
  res.times = Eigen::Map<const Eigen::VectorXd>(times.data(), K);
  res.q.resize(n, K);
  res.qd.resize(n, K);
  res.base_twist.resize(6, K);
  res.ee_twist.resize(6, K);
  res.grasp_twist.resize(6, K);
  res.position_error.resize(K);
  res.orientation_error.resize(K);
  synthesizer::SampledReference& ref = res.reference;
  ref.t = res.times;
  ref.position_ge.resize(3, K);
  ref.quaternion_ge_wxyz.resize(4, K);
  ref.twist_ge.resize(6, K);
  res.min_singular_value = K > 0 ? std::numeric_limits<double>::infinity() : 0.0;
  for (int i = 0; i < K; ++i) {
    res.q.col(i) = qs[static_cast<size_t>(i)];
    res.qd.col(i) = qds[static_cast<size_t>(i)];
    res.base_twist.col(i) = btw[static_cast<size_t>(i)];
    res.ee_twist.col(i) = etw[static_cast<size_t>(i)];
    res.grasp_twist.col(i) = gtw[static_cast<size_t>(i)];
    res.position_error[i] = perr[static_cast<size_t>(i)];
    res.orientation_error[i] = oerr[static_cast<size_t>(i)];
    ref.position_ge.col(i) = rel_p[static_cast<size_t>(i)];
    ref.quaternion_ge_wxyz.col(i) = quats[static_cast<size_t>(i)];
    ref.twist_ge.col(i) = rel_tw[static_cast<size_t>(i)];
    res.min_singular_value = std::min(res.min_singular_value, sig[static_cast<size_t>(i)]);
  }
  ref.q = res.q;
  ref.qd = res.qd;
  if (K > 0) {
    res.max_position_error = res.position_error.maxCoeff();
    res.max_orientation_error = res.orientation_error.maxCoeff();
    TrackingFinalState& f = res.final_state;
    f.t = times.back();
    f.H_IB = res.H_IB.back();
    f.q = res.q.col(K - 1);
    f.qd = res.qd.col(K - 1);
    f.base_twist = res.base_twist.col(K - 1);
  }

  // Torques (informational): qdd by differences within each smooth piece.
  Eigen::MatrixXd qdd(n, K);
  differentiate(res.times, res.qd, 0, std::min(homing_last, K - 1), qdd);
  if (homing_last + 1 <= K - 1) differentiate(res.times, res.qd, homing_last + 1, K - 1, qdd);
  res.tau.resize(n, K);
  for (int i = 0; i < K; ++i) {
    res.tau.col(i) = tr.torque(res.q.col(i), res.qd.col(i), qdd.col(i));
    for (int j = 0; j < n; ++j)
      if (model.tau_max[j] > 0.0)
        res.max_torque_fraction = std::max(res.max_torque_fraction, std::abs(res.tau(j, i)) / model.tau_max[j]);
  }
  return res;
}

}  // namespace tumblegrasp::planner
