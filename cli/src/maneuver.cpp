#include "maneuver.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <memory>

#include "tumblegrasp/core/error.hpp"
#include "tumblegrasp/dynamics/algorithms.hpp"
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
// momentum L_O about I's origin, CoM c(t) = c0 + P / M (t - t0).
struct FloatingSystem {
  const dynamics::Model& model;
  dynamics::Data data;
  Eigen::Vector3d P = Eigen::Vector3d::Zero(), L_O = Eigen::Vector3d::Zero(), c0 = Eigen::Vector3d::Zero();
  double mass = 0.0, t0 = 0.0;

  explicit FloatingSystem(const dynamics::Model& m) : model(m), data(m) {}

  // Base position for attitude R and joints q such that the CoM is at c(t).
  Eigen::Vector3d base_position(double t, const Eigen::Matrix3d& R, const Eigen::VectorXd& q) {
    dynamics::forward_kinematics(model, data, dynamics::SE3(R, Eigen::Vector3d::Zero()), q);
    dynamics::center_of_mass(model, data);
    return c0 + P / mass * (t - t0) - data.com;
  }
  // Configures data at (t, R, q) and returns the base twist [v_b; w_b] (in I).
  Vector6d base_twist(double t, const Eigen::Matrix3d& R, const Eigen::VectorXd& q, const Eigen::VectorXd& qd) {
    const Eigen::Vector3d p = base_position(t, R, q);
    dynamics::forward_kinematics(model, data, dynamics::SE3(R, p), q);
    dynamics::crba(model, data);
    Vector6d L;
    L << P, L_O - p.cross(P);  // angular momentum about the base origin
    Vector6d twist;
    dynamics::base_twist_from_momentum(model, data, L, qd, twist);
    return twist;
  }
  // Configures data at (t, R, q) and returns the base angular velocity (in I).
  Eigen::Vector3d base_rate(double t, const Eigen::Matrix3d& R, const Eigen::VectorXd& q, const Eigen::VectorXd& qd) {
    return base_twist(t, R, q, qd).tail<3>();
  }
};

Eigen::Quaterniond derivative(const Eigen::Quaterniond& q, const Eigen::Vector3d& w_I) {
  // dq/dt = [0, w] q / 2 for an angular velocity expressed in I.
  const Eigen::Quaterniond w(0.0, w_I.x(), w_I.y(), w_I.z());
  Eigen::Quaterniond d = w * q;
  d.coeffs() *= 0.5;
  return d;
}

Eigen::Quaterniond add(const Eigen::Quaterniond& q, const Eigen::Quaterniond& d, double h) {
  Eigen::Quaterniond r;
  r.coeffs() = q.coeffs() + h * d.coeffs();
  return r;
}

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
  dynamics::forward_kinematics(models.chaser, chaser.data, sc.H_IB0, q);
  dynamics::center_of_mass(models.chaser, chaser.data);
  chaser.c0 = chaser.data.com;
  chaser.mass = chaser.data.mass;
  const int ee = models.end_effector_frame;

  std::unique_ptr<dynamics::Model> compound_model;
  std::unique_ptr<FloatingSystem> compound;
  dynamics::SE3 H_ET;  // Target in E after the grasp

  Eigen::Quaterniond att(sc.H_IB0.R);
  double t = 0.0;
  Phase phase = Phase::Approach;
  auto phase_at = [&](double time) {
    return time < t_f1 ? Phase::Approach : (time <= t_f2 ? Phase::Tracking : Phase::Rigidization);
  };
  auto system = [&]() -> FloatingSystem& { return phase == Phase::Rigidization ? *compound : chaser; };

  // RK4 on the attitude over [t, t1] inside one phase.
  auto integrate_to = [&](double t1) {
    const int n = std::max(1, static_cast<int>(std::ceil((t1 - t) / max_step - 1e-9)));
    const double h = (t1 - t) / n;
    FloatingSystem& s = system();
    auto f = [&](double time, const Eigen::Quaterniond& a) {
      joints.eval(phase, time, q, qd);
      return derivative(a, s.base_rate(time, a.normalized().toRotationMatrix(), q, qd));
    };
    for (int i = 0; i < n; ++i) {
      const double t0 = t + i * h;
      const auto k1 = f(t0, att);
      const auto k2 = f(t0 + h / 2, add(att, k1, h / 2));
      const auto k3 = f(t0 + h / 2, add(att, k2, h / 2));
      const auto k4 = f(t0 + h, add(att, k3, h));
      Eigen::Quaterniond next;
      next.coeffs() = att.coeffs() + h / 6 * (k1.coeffs() + 2 * k2.coeffs() + 2 * k3.coeffs() + k4.coeffs());
      att = next.normalized();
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
    const Eigen::Matrix3d R = att.toRotationMatrix();
    const Eigen::Vector3d p = chaser.base_position(t_f2, R, q);
    dynamics::forward_kinematics(models.chaser, chaser.data, dynamics::SE3(R, p), q);
    const dynamics::SE3 H_IE = chaser.data.frame_pose[ee];
    H_ET = H_IE.inverse() * ts.H_IT;
    compound_model = std::make_unique<dynamics::Model>(
        dynamics::attach_payload(models.chaser, ee, target.body(), H_ET, {}, "target/"));
    compound = std::make_unique<FloatingSystem>(*compound_model);
    // Momentum of the Target: P = m v, L_O = r x P + L_com; the chaser's is zero.
    compound->P = target.mass * ts.v_com;
    compound->L_O = ts.H_IT.p.cross(compound->P) + dynamics::target_angular_momentum(target, ts);
    dynamics::forward_kinematics(*compound_model, compound->data, dynamics::SE3(R, p), q);
    dynamics::center_of_mass(*compound_model, compound->data);
    compound->c0 = compound->data.com;
    compound->mass = compound->data.mass;
    compound->t0 = t_f2;
  };

  std::vector<ManeuverSample> out;
  out.reserve(times.size());
  for (const double ts_k : times) {
    const Phase target_phase = phase_at(ts_k);
    // Integrate phase by phase so no RK4 step straddles a boundary (velocity steps, the grasp).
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
    const Eigen::Matrix3d R = att.toRotationMatrix();
    // base_twist leaves data configured at the sample (forward kinematics, crba).
    s.base_twist = sys.base_twist(ts_k, R, q, qd);
    s.base = sys.data.H_base;
    s.ee = sys.data.frame_pose[ee];
    dynamics::frame_jacobian(sys.model, sys.data, ee);
    Eigen::VectorXd nu(6 + nj);
    nu << s.base_twist, qd;
    s.ee_twist = sys.data.J * nu;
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
