#include "tumblegrasp/planner/maneuver.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <memory>

#include "tumblegrasp/core/error.hpp"
#include "tumblegrasp/core/so3.hpp"
#include "tumblegrasp/core/so3_integrate.hpp"
#include "tumblegrasp/dynamics/free_floating.hpp"
#include "tumblegrasp/dynamics/payload.hpp"
#include "tumblegrasp/dynamics/target.hpp"
#include "tumblegrasp/synthesizer/bspline.hpp"

namespace tumblegrasp::planner {

namespace sy = synthesizer;
using Vector6d = Eigen::Matrix<double, 6, 1>;
using Phase = ManeuverPhase;

const char* to_string(ManeuverPhase p) {
  switch (p) {
    case Phase::Approach: return "approach";
    case Phase::Tracking: return "tracking";
    case Phase::Rigidization: return "rigidization";
  }
  return "?";
}

namespace {

// The rigidization spline as planned (control points from the plan's parameters).
sy::JointSpline rigidization_spline(const sy::Entry& e) {
  Eigen::MatrixXd cp;
  const auto& p = e.rigidization;
  sy::control_points_from_parameters(p.parameters, p.q_start, p.qd_start, p.duration, sy::EndCondition::Rest, cp);
  return sy::JointSpline(cp, p.duration);
}

// Joint state of one phase at maneuver time t (clamped into the phase).
void phase_joints(const sy::Entry& e, const sy::JointSpline& spline, Phase phase, double t,
                  sy::ReferenceSample& scratch, Eigen::VectorXd& q, Eigen::VectorXd& qd) {
  if (phase == Phase::Rigidization) {
    spline.evaluate(std::clamp(t - e.phases.t_f2, 0.0, spline.duration()), &q, &qd, nullptr);
    return;
  }
  const sy::SampledReference& ref = phase == Phase::Approach ? e.approach : e.tracking;
  const sy::Result r = ref.evaluate(std::clamp(t, ref.t_begin(), ref.t_end()), scratch);
  if (!sy::is_ok(r))
    throw Error("entry " + std::to_string(e.grid_index) + ": reference evaluation failed", ErrorKind::Data);
  q = scratch.q;
  qd = scratch.qd;
}

void check_entry(const ScenarioModels& models, const sy::Entry& e) {
  if (!sy::is_usable(e.status))
    throw Error("entry " + std::to_string(e.grid_index) + " is not usable; it has no maneuver", ErrorKind::Data);
  if (e.key.size() != 3)
    throw Error("entry " + std::to_string(e.grid_index) +
                    ": poses need the default key (Target body angular velocity, 3 values)",
                ErrorKind::Data);
  if (e.num_joints() != models.chaser.n_joints)
    throw Error("entry " + std::to_string(e.grid_index) + ": has " + std::to_string(e.num_joints()) +
                    " joints, the scenario's chaser has " + std::to_string(models.chaser.n_joints),
                ErrorKind::Data);
}

// Free-floating system with a conserved momentum: total mass M, linear momentum P and angular
// momentum L_O about I's origin, CoM c(t) = c0 + P / M (t - t0). Evaluated with the dynamics' core
// (in the base frame B; the results are rotated into I here).
struct FloatingSystem {
  const dynamics::Model& model;
  dynamics::FreeFloatingData core;
  dynamics::FrameMotion frame_motion;
  Eigen::Vector3d P = Eigen::Vector3d::Zero(), L_O = Eigen::Vector3d::Zero(), c0 = Eigen::Vector3d::Zero();
  double mass = 0.0, t0 = 0.0;
  dynamics::SE3 H_IB;  // the base pose of the last configure()

  explicit FloatingSystem(const dynamics::Model& m) : model(m), core(m), frame_motion(m.n_joints) {}

  // The CoM (in I) and mass at base pose H and joints q: where c(t) starts.
  void set_center_of_mass(const dynamics::SE3& H, const Eigen::VectorXd& q) {
    dynamics::free_floating_kinematics(model, core, q);
    c0 = H.p + H.R * core.com;
    mass = core.mass;
  }
  // Runs the core at (t, R, q, qd): the base pose puts the CoM at c(t); returns the base twist
  // [v_b; w_b] (in I).
  Vector6d configure(double t, const Eigen::Matrix3d& R, const Eigen::VectorXd& q, const Eigen::VectorXd& qd) {
    dynamics::free_floating_kinematics(model, core, q);
    const Eigen::Vector3d p = c0 + P / mass * (t - t0) - R * core.com;
    H_IB = dynamics::SE3(R, p);
    Vector6d h;  // [p; L about the base origin] in B
    h << R.transpose() * P, R.transpose() * (L_O - p.cross(P));
    dynamics::free_floating_velocity(model, core, qd, h, false);
    Vector6d twist;
    twist << R * core.base_twist.head<3>(), R * core.base_twist.tail<3>();
    return twist;
  }
  // Pose and twist [v of the frame's origin; w] (in I) of a frame after configure().
  void frame(int frame_id, dynamics::SE3& pose, Vector6d& twist) {
    dynamics::free_floating_frame(model, core, frame_id, false, frame_motion);
    pose = H_IB * frame_motion.pose;
    twist << H_IB.R * frame_motion.twist.head<3>(), H_IB.R * frame_motion.twist.tail<3>();
  }
};

// The replay as a forward sweep: sample() must be called with non-decreasing (phase, t), t inside
// the phase ([0, t_f1] approach, [t_f1, t_f2] tracking, [t_f2, t_f2 + t_f3] rigidization). The
// attitude is integrated phase by phase, so no RKMK4 step straddles a boundary.
class Replayer {
 public:
  Replayer(const Scenario& sc, const ScenarioModels& models, const sy::Entry& e, double max_step)
      : models_(models),
        e_(e),
        max_step_(max_step),
        spline_(rigidization_spline(e)),
        scratch_(sy::make_reference_sample(e.num_joints())),
        ts_(target_initial_state(sc, e.key)),
        chaser_(models.chaser),
        att_(sc.H_IB0.R),
        q_(e.num_joints()),
        qd_(e.num_joints()) {
    joints(Phase::Approach, 0.0);
    chaser_.set_center_of_mass(sc.H_IB0, q_);
  }

  ManeuverSample sample(double time, Phase phase) {
    while (phase_ != phase) {
      integrate_to(phase_ == Phase::Approach ? e_.phases.t_f1 : e_.phases.t_f2);
      if (phase_ == Phase::Tracking) grasp();
      phase_ = static_cast<Phase>(static_cast<int>(phase_) + 1);
    }
    integrate_to(time);
    ManeuverSample s;
    s.t = time;
    s.phase = phase;
    joints(phase, time);
    s.q = q_;
    s.qd = qd_;
    FloatingSystem& sys = system();
    s.base_twist = sys.configure(time, att_, q_, qd_);
    s.base = sys.H_IB;
    sys.frame(models_.end_effector_frame, s.ee, s.ee_twist);
    if (phase == Phase::Rigidization) {
      s.target = s.ee * H_ET_;
      // T's CoM (T's origin) is rigid in E after the grasp.
      s.target_com_velocity = s.ee_twist.head<3>() + s.ee_twist.tail<3>().cross(s.target.p - s.ee.p);
      s.target_angular_velocity = s.ee_twist.tail<3>();
    } else {
      advance_target(time);
      s.target = ts_.H_IT;
      s.target_com_velocity = ts_.v_com;
      s.target_angular_velocity = ts_.H_IT.R * ts_.omega_T;
    }
    s.camera =
        camera_view<double>(s.ee.R, s.ee.p, Eigen::Vector3d(s.ee_twist.head<3>()),
                            Eigen::Vector3d(s.ee_twist.tail<3>()), s.target.R, s.target.p, s.target_com_velocity);
    s.grasp = s.target * models_.target.frames[static_cast<std::size_t>(models_.grasp_frame)].placement;
    return s;
  }

 private:
  void joints(Phase phase, double time) { phase_joints(e_, spline_, phase, time, scratch_, q_, qd_); }
  FloatingSystem& system() { return phase_ == Phase::Rigidization ? *compound_ : chaser_; }

  // RKMK4 on the attitude over [t_, t1] inside the current phase (the joints are given).
  void integrate_to(double t1) {
    const int n = std::max(1, static_cast<int>(std::ceil((t1 - t_) / max_step_ - 1e-9)));
    const double h = (t1 - t_) / n;
    FloatingSystem& s = system();
    for (int i = 0; i < n; ++i) {
      const double t0 = t_ + i * h;
      auto field = [&](int stage, const Eigen::Matrix3d& R, const Eigen::VectorXd&, Eigen::Vector3d& w,
                       Eigen::VectorXd&) {
        const double time = t0 + so3::kRkmk4Nodes[stage] * h;
        joints(phase_, time);
        w = R.transpose() * s.configure(time, R, q_, qd_).tail<3>();  // the body rate
        return true;
      };
      so3::rkmk4_step(att_, none_, h, field, ws_);
    }
    t_ = t1;
  }
  void advance_target(double time) {
    if (time > target_time_) ts_ = dynamics::propagate_target(models_.target, ts_, time - target_time_);
    target_time_ = time;
  }
  // The grasp: attach the Target where it is at t_f2; the compound keeps the total momentum.
  void grasp() {
    const double t_f2 = e_.phases.t_f2;
    advance_target(t_f2);
    joints(Phase::Tracking, t_f2);
    chaser_.configure(t_f2, att_, q_, qd_);
    dynamics::SE3 H_IE;
    Vector6d ee_twist;
    chaser_.frame(models_.end_effector_frame, H_IE, ee_twist);
    dynamics::TargetGrasp g =
        dynamics::grasp_target(models_.chaser, models_.end_effector_frame, H_IE, models_.target, ts_);
    H_ET_ = g.H_ET;
    compound_model_ = std::make_unique<dynamics::Model>(std::move(g.compound));
    compound_ = std::make_unique<FloatingSystem>(*compound_model_);
    // The chaser's momentum is zero, so the compound keeps the Target's.
    compound_->P = g.P;
    compound_->L_O = g.L_O;
    compound_->set_center_of_mass(chaser_.H_IB, q_);
    compound_->t0 = t_f2;
  }

  const ScenarioModels& models_;
  const sy::Entry& e_;
  double max_step_;
  sy::JointSpline spline_;
  sy::ReferenceSample scratch_;
  dynamics::TargetState ts_;
  double target_time_ = 0.0;
  FloatingSystem chaser_;
  std::unique_ptr<dynamics::Model> compound_model_;
  std::unique_ptr<FloatingSystem> compound_;
  dynamics::SE3 H_ET_;  // Target in E after the grasp
  Eigen::Matrix3d att_;
  double t_ = 0.0;
  Phase phase_ = Phase::Approach;
  Eigen::VectorXd q_, qd_, none_;
  so3::Rkmk4Workspace<Eigen::VectorXd> ws_;
};

// The cubic Hermite basis at s in [0, 1] (h) and its derivative in s (d), as the synthesizer's
// SampledReference::evaluate uses it.
struct Hermite {
  double h00, h10, h01, h11, d00, d10, d01, d11;
  explicit Hermite(double s) {
    const double s2 = s * s, s3 = s2 * s;
    h00 = 2 * s3 - 3 * s2 + 1, h10 = s3 - 2 * s2 + s, h01 = -2 * s3 + 3 * s2, h11 = s3 - s2;
    d00 = 6 * s2 - 6 * s, d10 = 3 * s2 - 4 * s + 1, d01 = -6 * s2 + 6 * s, d11 = 3 * s2 - 2 * s;
  }
};

}  // namespace

std::vector<ManeuverSample> replay_maneuver(const Scenario& sc, const ScenarioModels& models, const sy::Entry& e,
                                            double rate_hz, double max_step) {
  if (!(rate_hz > 0.0) || !std::isfinite(rate_hz))
    throw Error("--rate: expected a positive sampling rate in Hz", ErrorKind::Usage);
  check_entry(models, e);
  const double t_f1 = e.phases.t_f1, t_f2 = e.phases.t_f2, t_end = t_f2 + e.phases.t_f3;
  std::vector<double> times;
  for (long k = 0;; ++k) {
    const double t = static_cast<double>(k) / rate_hz;
    if (t > t_end - 1e-12) break;
    times.push_back(t);
  }
  times.push_back(t_end);
  Replayer replay(sc, models, e, max_step);
  std::vector<ManeuverSample> out;
  out.reserve(times.size());
  for (const double t : times)
    out.push_back(replay.sample(t, t < t_f1 ? Phase::Approach : (t <= t_f2 ? Phase::Tracking : Phase::Rigidization)));
  return out;
}

ManeuverTrajectory::ManeuverTrajectory(const Scenario& sc, const ScenarioModels& models, const sy::Entry& e,
                                       double step, double max_step)
    : entry_(e), phases_(e.phases), t_end_(e.phases.t_f2 + e.phases.t_f3) {
  if (!(step > 0.0) || !std::isfinite(step))
    throw Error("maneuver trajectory: step: expected a finite time > 0 in s, got " + std::to_string(step),
                ErrorKind::Usage);
  check_entry(models, e);
  rigidization_.push_back(rigidization_spline(e));
  H_TG_ = models.target.frames[static_cast<std::size_t>(models.grasp_frame)].placement;
  Replayer replay(sc, models, entry_, max_step);
  const double bounds[4] = {0.0, phases_.t_f1, phases_.t_f2, t_end_};
  for (int p = 0; p < 3; ++p) {
    const double a = bounds[p], b = bounds[p + 1];
    const auto n = static_cast<Eigen::Index>(std::max(1.0, std::ceil((b - a) / step - 1e-9))) + 1;
    PhaseGrid& g = grid_[p];
    g.t.resize(n);
    for (PoseTrack& track : g.body) {
      for (Eigen::Matrix3Xd* m : {&track.p, &track.v, &track.w}) m->resize(3, n);
      track.phi1.resize(3, n - 1);
      track.phid1.resize(3, n - 1);
      track.q.resize(static_cast<std::size_t>(n));
    }
    for (Eigen::Index k = 0; k < n; ++k) {
      const double t = k + 1 == n ? b : a + (b - a) * static_cast<double>(k) / static_cast<double>(n - 1);
      const ManeuverSample s = replay.sample(t, static_cast<Phase>(p));
      g.t(k) = t;
      const dynamics::SE3* poses[3] = {&s.base, &s.ee, &s.target};
      const Vector6d twists[3] = {s.base_twist, s.ee_twist,
                                  (Vector6d() << s.target_com_velocity, s.target_angular_velocity).finished()};
      for (int i = 0; i < 3; ++i) {
        PoseTrack& track = g.body[i];
        track.p.col(k) = poses[i]->p;
        track.v.col(k) = twists[i].head<3>();
        track.w.col(k) = twists[i].tail<3>();
        Eigen::Quaterniond q(poses[i]->R);
        q.normalize();
        const auto kk = static_cast<std::size_t>(k);
        if (k > 0 && q.dot(track.q[kk - 1]) < 0.0) q.coeffs() = -q.coeffs();  // sign-continuous samples
        track.q[kk] = q;
        if (k == 0) continue;
        // The segment ending here: R_k R_k-1^T as a spatial rotation vector and its rate at the end.
        track.phi1.col(k - 1) = so3::log(q * track.q[kk - 1].conjugate());
        track.phid1.col(k - 1) = so3::left_jacobian_inverse(track.phi1.col(k - 1)) * track.w.col(k);
      }
    }
  }
}

ManeuverSample ManeuverTrajectory::make_sample() const {
  ManeuverSample s;
  s.q = Eigen::VectorXd::Zero(num_joints());
  s.qd = Eigen::VectorXd::Zero(num_joints());
  return s;
}

sy::ReferenceSample ManeuverTrajectory::make_scratch() const {
  return sy::make_reference_sample(num_joints());
}

bool ManeuverTrajectory::sample(double t, ManeuverSample& out, sy::ReferenceSample& scratch) const {
  if (!(t >= 0.0 && t <= t_end_)) return false;
  const Phase phase = t < phases_.t_f1 ? Phase::Approach : (t <= phases_.t_f2 ? Phase::Tracking : Phase::Rigidization);
  const PhaseGrid& g = grid_[static_cast<int>(phase)];
  // Segment k with t_k <= t <= t_k+1 (the last segment includes its right end), as the synthesizer.
  const Eigen::Index n = g.t.size();
  const double time = std::clamp(t, g.t(0), g.t(n - 1));
  const Eigen::Index k =
      std::clamp<Eigen::Index>(std::upper_bound(g.t.data(), g.t.data() + n, time) - g.t.data() - 1, 0, n - 2);
  const double dt = g.t(k + 1) - g.t(k);
  const Hermite h((time - g.t(k)) / dt);
  dynamics::SE3* poses[3] = {&out.base, &out.ee, &out.target};
  Vector6d twists[3];
  for (int i = 0; i < 3; ++i) {
    const PoseTrack& b = g.body[i];
    const Eigen::Vector3d v0 = b.v.col(k) * dt, v1 = b.v.col(k + 1) * dt;
    poses[i]->p = h.h00 * b.p.col(k) + h.h10 * v0 + h.h01 * b.p.col(k + 1) + h.h11 * v1;
    twists[i].head<3>() = (h.d00 * b.p.col(k) + h.d10 * v0 + h.d01 * b.p.col(k + 1) + h.d11 * v1) / dt;
    const Eigen::Vector3d w0 = b.w.col(k) * dt, phid1 = b.phid1.col(k) * dt;
    const Eigen::Vector3d phi = h.h10 * w0 + h.h01 * b.phi1.col(k) + h.h11 * phid1;
    const Eigen::Vector3d phid = (h.d10 * w0 + h.d01 * b.phi1.col(k) + h.d11 * phid1) / dt;
    Eigen::Quaterniond r = so3::exp_quaternion(phi) * b.q[static_cast<std::size_t>(k)];
    r.normalize();
    poses[i]->R = r.toRotationMatrix();
    twists[i].tail<3>() = so3::left_jacobian(phi) * phid;
  }
  out.t = t;
  out.phase = phase;
  out.base_twist = twists[0];
  out.ee_twist = twists[1];
  out.target_com_velocity = twists[2].head<3>();
  out.target_angular_velocity = twists[2].tail<3>();
  out.grasp = out.target * H_TG_;
  if (phase == Phase::Rigidization) {
    phase_joints(entry_, rigidization_[0], phase, t, scratch, out.q, out.qd);
  } else {
    // q, qd as SampledReference::evaluate gives them (the same Hermite, term for term), without
    // its reference pose, which the replay does not need.
    const sy::SampledReference& ref = phase == Phase::Approach ? entry_.approach : entry_.tracking;
    const Eigen::Index m = ref.t.size();
    const double tr = std::clamp(t, ref.t(0), ref.t(m - 1));
    const Eigen::Index j =
        std::clamp<Eigen::Index>(std::upper_bound(ref.t.data(), ref.t.data() + m, tr) - ref.t.data() - 1, 0, m - 2);
    const double dtr = ref.t(j + 1) - ref.t(j);
    const Hermite hr((tr - ref.t(j)) / dtr);
    for (Eigen::Index i = 0; i < ref.q.rows(); ++i) {
      const double p0 = ref.q(i, j), p1 = ref.q(i, j + 1), v0 = ref.qd(i, j) * dtr, v1 = ref.qd(i, j + 1) * dtr;
      out.q(i) = hr.h00 * p0 + hr.h10 * v0 + hr.h01 * p1 + hr.h11 * v1;
      out.qd(i) = (hr.d00 * p0 + hr.d10 * v0 + hr.d01 * p1 + hr.d11 * v1) / dtr;
    }
  }
  out.camera =
      camera_view<double>(out.ee.R, out.ee.p, Eigen::Vector3d(out.ee_twist.head<3>()),
                          Eigen::Vector3d(out.ee_twist.tail<3>()), out.target.R, out.target.p, out.target_com_velocity);
  return true;
}

}  // namespace tumblegrasp::planner
