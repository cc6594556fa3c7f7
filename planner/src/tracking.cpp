#include "tumblegrasp/planner/tracking.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <sstream>
#include <vector>

#include "tracking_law.hpp"
#include "tracking_steps.hpp"
#include "tumblegrasp/core/error.hpp"
#include "tumblegrasp/core/so3_integrate.hpp"
#include "tumblegrasp/dynamics/algorithms.hpp"

namespace tumblegrasp::planner {

using dynamics::SE3;
using dynamics::TargetState;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;

RelativeReference homing_reference(const PlannerSettings& ps, double tau) {
  const double s = ps.pregrasp_standoff, Th = ps.homing_duration;
  const double u = std::clamp(tau / Th, 0.0, 1.0);
  RelativeReference ref;
  ref.r.z() = -s * (1.0 - detail::homing_profile(u));
  ref.v.z() = s * detail::homing_profile_rate(u) / Th;
  return ref;
}

SE3 pregrasp_frame(const PlannerSettings& ps, const SE3& H_IG) {
  return SE3(H_IG.R, H_IG.p + H_IG.R * homing_reference(ps, 0.0).r);
}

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

synthesizer::FailureRecord tracking_failure(const TrackingResult& r) {
  using FK = synthesizer::FailureKind;
  synthesizer::FailureRecord f;
  if (r.status == TrackingStatus::Ok) return f;
  f.phase = synthesizer::FailurePhase::Tracking;
  if (r.status == TrackingStatus::LimitViolated) {
    const LimitViolation& v = r.first_violation;
    f.kind = v.kind == LimitKind::Position ? FK::JointPosition : FK::JointVelocity;
    f.index = v.joint;
    f.t = v.time;
    f.value = v.value;
    f.bound = v.limit;
    f.constraint = v.joint_name;
  } else if (r.status == TrackingStatus::CollisionViolated) {
    const CollisionClearance& c = r.first_collision;
    f.kind = FK::Collision;
    f.index = c.pair_index;
    f.t = c.time;
    f.value = c.distance;
    f.bound = c.bound;
    f.constraint = c.pair;
  } else {
    f.kind = FK::Numerical;
    if (r.times.size() > 0) f.t = r.times[r.times.size() - 1];
  }
  return f;
}

namespace {

using detail::JointBounds;
using detail::node_time;
using detail::Piece;
using detail::Point;
using detail::step_plan;
using detail::step_to;
using detail::StepState;
using detail::Tracker;

std::string num(double v) {
  std::ostringstream s;
  s.precision(17);
  s << v;
  return s.str();
}

void require(bool ok, const std::string& message) {
  if (!ok) throw Error("track: " + message, ErrorKind::Usage);
}

void validate(const Scenario& sc, const ScenarioModels& m, const Eigen::Vector3d& omega_T0, const TrackingStart& start,
              const Eigen::VectorXd& q_pref, const TrackingOptions& o) {
  const int n = m.chaser.n_joints;
  const PlannerSettings& ps = sc.planner;
  require(n >= 1, "model '" + m.chaser.name + "' has no joints");
  require(m.end_effector_frame >= 0 && m.end_effector_frame < static_cast<int>(m.chaser.frames.size()),
          "models.end_effector_frame " + std::to_string(m.end_effector_frame) + " is not a frame of '" + m.chaser.name +
              "'");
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
          "start.H_IB.R: is not a rotation (|R^T R - 1| = " + num(orth) + ", det = " + num(start.H_IB.R.determinant()) +
              "), expected |R^T R - 1| <= 1e-9 and det > 0");
  require(std::isfinite(sc.t_approach) && sc.t_approach >= 0.0,
          "scenario t_approach (t_f1) = " + num(sc.t_approach) + " s, expected finite and >= 0");
  require(std::isfinite(sc.t_tracking) && sc.t_tracking > 0.0,
          "scenario t_tracking = " + num(sc.t_tracking) + " s, expected > 0");
  require(std::isfinite(ps.tracking_step) && ps.tracking_step > 0.0,
          "planner.tracking_step = " + num(ps.tracking_step) + " s, expected > 0");
  require(sc.t_tracking / ps.tracking_step <= 1e6, "planner.tracking_step = " + num(ps.tracking_step) +
                                                       " s gives more than 1e6 steps over " + num(sc.t_tracking) +
                                                       " s");
  require(std::isfinite(ps.homing_duration) && ps.homing_duration > 0.0 && ps.homing_duration <= sc.t_tracking,
          "planner.homing_duration = " + num(ps.homing_duration) +
              " s, expected in (0, t_tracking = " + num(sc.t_tracking) + "]");
  require(std::isfinite(ps.pregrasp_standoff) && ps.pregrasp_standoff >= 0.0,
          "planner.pregrasp_standoff = " + num(ps.pregrasp_standoff) + " m, expected finite and >= 0");
  require(std::isfinite(ps.position_margin) && ps.position_margin >= 0.0,
          "planner.position_margin = " + num(ps.position_margin) + " rad, expected >= 0");
  require(std::isfinite(ps.velocity_fraction) && ps.velocity_fraction > 0.0,
          "planner.velocity_fraction = " + num(ps.velocity_fraction) + ", expected > 0");
  require(std::isfinite(o.task_gain) && o.task_gain >= 0.0,
          "options.task_gain = " + num(o.task_gain) + " 1/s, expected finite and >= 0");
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

// The samples of the tracking phase as the stepping produces them: each node's state, the executed
// relative motion (in the conventions of sampled_reference.hpp), the limit and collision checks;
// finish() turns them into the TrackingResult.
class Recorder {
 public:
  Recorder(const dynamics::Model& model, const collision::CollisionModel* cm, const JointBounds& checked,
           TrackingResult& res)
      : model_(model), n_(model.n_joints), cm_(cm), b_(checked), res_(res) {
    if (cm_) {
      cdata_.emplace(*cm_);
      cfk_.emplace(model_);
      for (const collision::CollisionPair& p : cm_->pairs()) checked_.push_back(p.near_grasp_allowed ? 0 : 1);
    }
  }

  void add(double t, const Eigen::VectorXd& q, const Point& p, const TargetState& st) {
    check_collisions(t, q, p.H_IB, st);
    times_.push_back(t);
    qs_.push_back(q);
    qds_.push_back(p.qd);
    res_.H_IB.push_back(p.H_IB);
    res_.H_IE.push_back(p.H_IE);
    res_.H_IG.push_back(p.H_IG);
    btw_.push_back(p.base_twist);
    etw_.push_back(p.ee_twist);
    gtw_.push_back(p.grasp_twist);
    sig_.push_back(p.sigma_min);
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
    if (!quats_.empty() && quats_.back().dot(qw) < 0.0) qw = -qw;  // sign-continuous
    quats_.push_back(qw);
    rel_p_.push_back(r_ge);
    rel_tw_.push_back(tw);
    perr_.push_back((r_ge - p.r_cmd).norm());
    oerr_.push_back(so3::log(R_ge).norm());
    check_limits(t, q, p.qd);
    res_.final_state.target = st;
  }

  int size() const { return static_cast<int>(times_.size()); }

  // Status, sample matrices, stored reference, final state and (informational) torques; the
  // samples up to homing_last are the homing piece (differentiated apart from the dwell piece).
  void finish(bool failed, int homing_last, Tracker& tr) {
    const int K = size();
    res_.status = failed                                         ? TrackingStatus::NumericalFailure
                  : res_.first_violation.kind != LimitKind::None ? TrackingStatus::LimitViolated
                  : collided_                                    ? TrackingStatus::CollisionViolated
                                                                 : TrackingStatus::Ok;
    res_.times = Eigen::Map<const Eigen::VectorXd>(times_.data(), K);
    res_.q.resize(n_, K);
    res_.qd.resize(n_, K);
    res_.base_twist.resize(6, K);
    res_.ee_twist.resize(6, K);
    res_.grasp_twist.resize(6, K);
    res_.position_error.resize(K);
    res_.orientation_error.resize(K);
    synthesizer::SampledReference& ref = res_.reference;
    ref.t = res_.times;
    ref.position_ge.resize(3, K);
    ref.quaternion_ge_wxyz.resize(4, K);
    ref.twist_ge.resize(6, K);
    res_.min_singular_value = K > 0 ? std::numeric_limits<double>::infinity() : 0.0;
    for (int i = 0; i < K; ++i) {
      const auto k = static_cast<size_t>(i);
      res_.q.col(i) = qs_[k];
      res_.qd.col(i) = qds_[k];
      res_.base_twist.col(i) = btw_[k];
      res_.ee_twist.col(i) = etw_[k];
      res_.grasp_twist.col(i) = gtw_[k];
      res_.position_error[i] = perr_[k];
      res_.orientation_error[i] = oerr_[k];
      ref.position_ge.col(i) = rel_p_[k];
      ref.quaternion_ge_wxyz.col(i) = quats_[k];
      ref.twist_ge.col(i) = rel_tw_[k];
      res_.min_singular_value = std::min(res_.min_singular_value, sig_[k]);
    }
    ref.q = res_.q;
    ref.qd = res_.qd;
    if (K > 0) {
      res_.max_position_error = res_.position_error.maxCoeff();
      res_.max_orientation_error = res_.orientation_error.maxCoeff();
      TrackingFinalState& f = res_.final_state;
      f.t = times_.back();
      f.H_IB = res_.H_IB.back();
      f.q = res_.q.col(K - 1);
      f.qd = res_.qd.col(K - 1);
      f.base_twist = res_.base_twist.col(K - 1);
    }

    // Torques (informational): qdd by differences within each smooth piece.
    Eigen::MatrixXd qdd(n_, K);
    differentiate(res_.times, res_.qd, 0, std::min(homing_last, K - 1), qdd);
    if (homing_last + 1 <= K - 1) differentiate(res_.times, res_.qd, homing_last + 1, K - 1, qdd);
    res_.tau.resize(n_, K);
    for (int i = 0; i < K; ++i) {
      res_.tau.col(i) = tr.torque(res_.q.col(i), res_.qd.col(i), qdd.col(i));
      for (int j = 0; j < n_; ++j)
        if (model_.tau_max[j] > 0.0)
          res_.max_torque_fraction = std::max(res_.max_torque_fraction, std::abs(res_.tau(j, i)) / model_.tau_max[j]);
    }
  }

 private:
  // Collision checks at every node (pairs allowed near the grasp excepted), against half the margin.
  void check_collisions(double t, const Eigen::VectorXd& q, const dynamics::SE3& H_IB, const TargetState& st) {
    if (!cm_) return;
    dynamics::forward_kinematics(model_, *cfk_, dynamics::SE3::Identity(), q);
    // Only the pairs that can come closer than the least clearance so far (or collide) are computed.
    collision::distances_below(*cm_, *cdata_, *cfk_, H_IB, st.H_IT, 0.5, std::max(least_clearance_, 0.0), checked_);
    for (size_t k = 0; k < cm_->pairs().size(); ++k) {
      const collision::CollisionPair& pr = cm_->pairs()[k];
      if (!cdata_->computed[k]) continue;
      const double d = cdata_->pairs[k].distance, bound = 0.5 * pr.margin;
      const CollisionClearance c{pr.name, collision::group_name(pr.group), t, d, bound, static_cast<int>(k)};
      if (d - bound < least_clearance_) {
        least_clearance_ = d - bound;
        res_.closest_pair = c;
      }
      if (d < bound && !collided_) {
        collided_ = true;
        res_.first_collision = c;
      }
    }
  }

  // Limits, joint order, position before velocity; the first violation is kept.
  void check_limits(double t, const Eigen::VectorXd& q, const Eigen::VectorXd& qd) {
    for (int j = 0; j < n_; ++j) {
      auto check = [&](LimitKind kind, double value, double excess, double limit) {
        if (!(excess > 0.0)) return;
        res_.max_violation = std::max(res_.max_violation, excess);
        if (res_.first_violation.kind == LimitKind::None) {
          res_.first_violation.kind = kind;
          res_.first_violation.joint = j;
          res_.first_violation.joint_name = model_.joint_names[static_cast<size_t>(j)];
          res_.first_violation.time = t;
          res_.first_violation.value = value;
          res_.first_violation.limit = limit;
        }
      };
      if (q[j] < b_.q_lo[j]) check(LimitKind::Position, q[j], b_.q_lo[j] - q[j], b_.q_lo[j]);
      if (q[j] > b_.q_hi[j]) check(LimitKind::Position, q[j], q[j] - b_.q_hi[j], b_.q_hi[j]);
      if (std::abs(qd[j]) > b_.qd_max[j])
        check(LimitKind::Velocity, qd[j], std::abs(qd[j]) - b_.qd_max[j], std::copysign(b_.qd_max[j], qd[j]));
    }
  }

  const dynamics::Model& model_;
  int n_;
  const collision::CollisionModel* cm_;
  const JointBounds& b_;
  TrackingResult& res_;
  std::optional<collision::CollisionData> cdata_;
  std::optional<dynamics::Data> cfk_;
  std::vector<char> checked_;  // the pairs checked (not allowed near the grasp)
  bool collided_ = false;
  double least_clearance_ = std::numeric_limits<double>::infinity();
  std::vector<double> times_;
  std::vector<Eigen::VectorXd> qs_, qds_;
  std::vector<Vec6> btw_, etw_, gtw_;
  std::vector<double> perr_, oerr_, sig_;
  std::vector<Eigen::Vector4d> quats_;
  std::vector<Eigen::Vector3d> rel_p_;
  std::vector<Vec6> rel_tw_;
};

// The chaser's CoM in I at the start state (m); it stays there (zero linear momentum).
Eigen::Vector3d start_com(const dynamics::Model& model, const TrackingStart& start) {
  dynamics::Data d(model);
  dynamics::forward_kinematics(model, d, start.H_IB, start.q);
  dynamics::center_of_mass(model, d);
  return d.com;
}

// Integrates piece pc from s, recording every node (the homing piece's start too, and the velocity
// step from qd_start there); false if the law or a step fails. Counts the steps in res.iterations.
bool run_piece(StepState& s, const Piece& pc, const Eigen::VectorXd& qd_start, const dynamics::TargetModel& target,
               Tracker& tr, Recorder& rec, TrackingResult& res) {
  const double h_main = detail::regular_step(pc);
  const int total = detail::piece_nodes(pc);
  // The first stage of a piece's first step: the law changes between pieces, so the last node's
  // sample of the previous piece cannot be reused.
  if (!tr.eval(s.t, s.tgt, pc.homing, s.R, s.q, s.p1)) return false;
  if (pc.homing) {
    rec.add(s.t, s.q, s.p1, s.tgt);
    s.homing_last = 0;
    res.start_velocity_step = (s.p1.qd - qd_start).cwiseAbs().maxCoeff();
  }
  for (int k = 0; k < total; ++k) {
    if (!step_to(s, pc, node_time(pc, k, total, h_main), target, tr)) return false;
    ++res.iterations;
    // The node's sample with this piece's law (at ts: the homing law, i.e. the left limit); it is
    // also the first stage of the next step.
    if (!tr.eval(s.t, s.tgt, pc.homing, s.R, s.q, s.p1)) return false;
    rec.add(s.t, s.q, s.p1, s.tgt);
    if (pc.homing) s.homing_last = rec.size() - 1;
  }
  return true;
}

}  // namespace

TrackingResult track(const Scenario& sc, const ScenarioModels& m, const Eigen::Vector3d& omega_T0,
                     const TrackingStart& start, const Eigen::VectorXd& q_preferred, const TrackingOptions& options) {
  validate(sc, m, omega_T0, start, q_preferred, options);
  const dynamics::Model& model = m.chaser;
  const PlannerSettings& ps = sc.planner;
  const double t1 = sc.t_approach, t2 = sc.t_approach + sc.t_tracking;
  const Eigen::Vector3d c0 = start_com(model, start);
  // The law keeps the planner's limits (the rigidization NLP starts from the grasp state and holds
  // them from its first via point); the status checks those or the nominal ones.
  const JointBounds planner_bounds = planner_joint_limits(model, ps);
  const JointBounds checked = options.nominal_limits ? joint_limits(model, 0.0, 1.0, 1.0) : planner_bounds;
  const std::vector<Piece> pieces = step_plan(ps, t1, t2);

  StepState s;
  s.t = t1;
  s.tgt = dynamics::propagate_target(m.target, target_initial_state(sc, omega_T0),
                                     t1);  // as ApproachProblem::pregrasp_pose(t_f1)
  s.R = start.H_IB.R;
  s.q = start.q;
  Tracker tr(sc, m, options, q_preferred, start.qd, c0, planner_bounds);
  TrackingResult res;
  Recorder rec(model, m.collision.get(), checked, res);
  bool failed = false;
  for (const Piece& pc : pieces)
    if (!run_piece(s, pc, start.qd, m.target, tr, rec, res)) {
      failed = true;
      break;
    }
  rec.finish(failed, s.homing_last, tr);
  return res;
}

}  // namespace tumblegrasp::planner
