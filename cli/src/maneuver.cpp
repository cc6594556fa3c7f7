#include "maneuver.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <memory>

#include "tumblegrasp/core/error.hpp"
#include "tumblegrasp/core/so3_integrate.hpp"
#include "tumblegrasp/dynamics/free_floating.hpp"
#include "tumblegrasp/dynamics/payload.hpp"
#include "tumblegrasp/dynamics/target.hpp"
#include "tumblegrasp/synthesizer/bspline.hpp"

namespace tumblegrasp::cli {

namespace sy = synthesizer;
using Vector6d = Eigen::Matrix<double, 6, 1>;

const char* to_string(Phase p) {
  switch (p) {
    case Phase::Approach: return "approach";
    case Phase::Tracking: return "tracking";
    case Phase::Rigidization: return "rigidization";
  }
  return "?";
}

namespace {

// Joint state of one phase at time t (maneuver time).
class JointMotion {
 public:
  explicit JointMotion(const sy::Entry& e)
      : e_(e), sample_(sy::make_reference_sample(e.num_joints())), t_f2_(e.phases.t_f2) {
    Eigen::MatrixXd cp;
    const auto& p = e.rigidization;
    sy::control_points_from_parameters(p.parameters, p.q_start, p.qd_start, p.duration, sy::EndCondition::Rest, cp);
    spline_.emplace_back(cp, p.duration);
  }
  void eval(Phase phase, double t, Eigen::VectorXd& q, Eigen::VectorXd& qd) {
    if (phase == Phase::Rigidization) {
      spline_[0].evaluate(std::clamp(t - t_f2_, 0.0, spline_[0].duration()), &q, &qd, nullptr);
      return;
    }
    const sy::SampledReference& ref = phase == Phase::Approach ? e_.approach : e_.tracking;
    const sy::Result r = ref.evaluate(std::clamp(t, ref.t_begin(), ref.t_end()), sample_);
    if (!sy::is_ok(r)) throw Error("entry " + std::to_string(e_.grid_index) + ": reference evaluation failed", ErrorKind::Data);
    q = sample_.q;
    qd = sample_.qd;
  }

 private:
  const sy::Entry& e_;
  sy::ReferenceSample sample_;
  double t_f2_;
  std::vector<sy::JointSpline> spline_;
};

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

}  // namespace

std::vector<ManeuverSample> replay_maneuver(const planner::Scenario& sc, const planner::ScenarioModels& models,
                                            const sy::Entry& e, double rate_hz, double max_step) {
  if (!(rate_hz > 0.0) || !std::isfinite(rate_hz))
    throw Error("--rate: expected a positive sampling rate in Hz", ErrorKind::Usage);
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
  const int nj = e.num_joints();
  const double t_f1 = e.phases.t_f1, t_f2 = e.phases.t_f2, t_end = t_f2 + e.phases.t_f3;

  std::vector<double> times;
  for (long k = 0;; ++k) {
    const double t = static_cast<double>(k) / rate_hz;
    if (t > t_end - 1e-12) break;
    times.push_back(t);
  }
  times.push_back(t_end);

  JointMotion joints(e);
  const dynamics::TargetModel& target = models.target;
  dynamics::TargetState ts = planner::target_initial_state(sc, e.key);
  double target_time = 0.0;

  FloatingSystem chaser(models.chaser);
  Eigen::VectorXd q(nj), qd(nj);
  joints.eval(Phase::Approach, 0.0, q, qd);
  chaser.set_center_of_mass(sc.H_IB0, q);
  const int ee = models.end_effector_frame;

  std::unique_ptr<dynamics::Model> compound_model;
  std::unique_ptr<FloatingSystem> compound;
  dynamics::SE3 H_ET;  // Target in E after the grasp

  Eigen::Matrix3d att = sc.H_IB0.R;
  double t = 0.0;
  Phase phase = Phase::Approach;
  auto phase_at = [&](double time) {
    return time < t_f1 ? Phase::Approach : (time <= t_f2 ? Phase::Tracking : Phase::Rigidization);
  };
  auto system = [&]() -> FloatingSystem& { return phase == Phase::Rigidization ? *compound : chaser; };

  // RKMK4 on the attitude over [t, t1] inside one phase (the joints are given, no vector part).
  Eigen::VectorXd none;
  so3::Rkmk4Workspace<Eigen::VectorXd> ws;
  auto integrate_to = [&](double t1) {
    const int n = std::max(1, static_cast<int>(std::ceil((t1 - t) / max_step - 1e-9)));
    const double h = (t1 - t) / n;
    FloatingSystem& s = system();
    for (int i = 0; i < n; ++i) {
      const double t0 = t + i * h;
      auto field = [&](int stage, const Eigen::Matrix3d& R, const Eigen::VectorXd&, Eigen::Vector3d& w,
                       Eigen::VectorXd&) {
        const double time = t0 + so3::kRkmk4Nodes[stage] * h;
        joints.eval(phase, time, q, qd);
        w = R.transpose() * s.configure(time, R, q, qd).tail<3>();  // the body rate
        return true;
      };
      so3::rkmk4_step(att, none, h, field, ws);
    }
    t = t1;
  };
  auto advance_target = [&](double time) {
    if (time > target_time) ts = dynamics::propagate_target(target, ts, time - target_time);
    target_time = time;
  };
  // The grasp: attach the Target where it is at t_f2; the compound keeps the total momentum.
  auto grasp = [&]() {
    advance_target(t_f2);
    joints.eval(Phase::Tracking, t_f2, q, qd);
    chaser.configure(t_f2, att, q, qd);
    dynamics::SE3 H_IE;
    Vector6d ee_twist;
    chaser.frame(ee, H_IE, ee_twist);
    dynamics::TargetGrasp g = dynamics::grasp_target(models.chaser, ee, H_IE, target, ts);
    H_ET = g.H_ET;
    compound_model = std::make_unique<dynamics::Model>(std::move(g.compound));
    compound = std::make_unique<FloatingSystem>(*compound_model);
    // The chaser's momentum is zero, so the compound keeps the Target's.
    compound->P = g.P;
    compound->L_O = g.L_O;
    compound->set_center_of_mass(chaser.H_IB, q);
    compound->t0 = t_f2;
  };

  std::vector<ManeuverSample> out;
  out.reserve(times.size());
  for (const double ts_k : times) {
    const Phase target_phase = phase_at(ts_k);
    // Integrate phase by phase so no RKMK4 step straddles a boundary (velocity steps, the grasp).
    while (phase != target_phase) {
      const double boundary = phase == Phase::Approach ? t_f1 : t_f2;
      integrate_to(boundary);
      if (phase == Phase::Tracking) grasp();
      phase = static_cast<Phase>(static_cast<int>(phase) + 1);
    }
    integrate_to(ts_k);

    ManeuverSample s;
    s.t = ts_k;
    s.phase = phase;
    joints.eval(phase, ts_k, q, qd);
    s.q = q;
    s.qd = qd;
    FloatingSystem& sys = system();
    s.base_twist = sys.configure(ts_k, att, q, qd);
    s.base = sys.H_IB;
    sys.frame(ee, s.ee, s.ee_twist);
    if (phase == Phase::Rigidization) {
      s.target = s.ee * H_ET;
      // T's CoM (T's origin) is rigid in E after the grasp.
      s.target_com_velocity = s.ee_twist.head<3>() + s.ee_twist.tail<3>().cross(s.target.p - s.ee.p);
    } else {
      advance_target(ts_k);
      s.target = ts.H_IT;
      s.target_com_velocity = ts.v_com;
    }
    s.camera = planner::camera_view<double>(s.ee.R, s.ee.p, Eigen::Vector3d(s.ee_twist.head<3>()),
                                            Eigen::Vector3d(s.ee_twist.tail<3>()), s.target.R, s.target.p,
                                            s.target_com_velocity);
    s.grasp = s.target * target.frames[static_cast<std::size_t>(models.grasp_frame)].placement;
    out.push_back(std::move(s));
  }
  return out;
}

}  // namespace tumblegrasp::cli
