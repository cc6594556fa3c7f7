#include "entry_recheck.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "tumblegrasp/database/database.hpp"
#include "tumblegrasp/dynamics/algorithms.hpp"
#include "tumblegrasp/dynamics/payload.hpp"
#include "tumblegrasp/dynamics/target.hpp"
#include "tumblegrasp/planner/camera.hpp"
#include "tumblegrasp/synthesizer/bspline.hpp"

namespace tumblegrasp::test {

namespace {

namespace sy = synthesizer;
namespace dyn = dynamics;
using Vec6 = Eigen::Matrix<double, 6, 1>;

class Checker {
 public:
  Checker(EntryRecheck& r, double tolerance) : r_(r), tol_(tolerance) {}

  // `limit`: a joint or camera limit, a candidate for `worst` (terminal and consistency checks are
  // pass/fail only: their "margin" to the lower bound 0 means nothing).
  void check(const std::string& phase, const std::string& what, double t, double value, double lo, double hi,
             bool limit = true) {
    const double excess = std::isfinite(value) ? std::max(lo - value, value - hi) : INFINITY;
    RecheckFinding f{phase, what, t, value, lo, hi, excess};
    if (limit && excess > r_.worst.excess) r_.worst = f;
    if (excess > tol_) {
      ++r_.violation_count;
      if (r_.violations.size() < 200) r_.violations.push_back(f);
    }
  }

  void joints(const std::string& phase, double t, const dyn::Model& m, const Eigen::VectorXd& q,
              const Eigen::VectorXd& qd, const Eigen::VectorXd& tau) {
    for (Eigen::Index j = 0; j < q.size(); ++j) {
      const std::string idx = "[" + std::to_string(j) + "]";
      check(phase, "q" + idx, t, q[j], m.q_min[j], m.q_max[j]);
      check(phase, "qd" + idx, t, qd[j], -m.qd_max[j], m.qd_max[j]);
      check(phase, "tau" + idx, t, tau[j], -m.tau_max[j], m.tau_max[j]);
    }
  }

 private:
  EntryRecheck& r_;
  double tol_;
};

// Free-floating motion of a chain for a given total momentum L = [p; L_O] (about I's origin, in I):
// base twist from momentum, joint torques with no wrench on the base.
class FreeFloating {
 public:
  explicit FreeFloating(const dyn::Model& m) : m_(m), d_(m), n_(m.n_joints) {}

  // Base pose with attitude R whose system CoM is at `com`; fills FK and CRBA.
  dyn::SE3 place(const Eigen::Matrix3d& R, const Eigen::VectorXd& q, const Eigen::Vector3d& com) {
    dyn::forward_kinematics(m_, d_, dyn::SE3(R, Eigen::Vector3d::Zero()), q);
    dyn::center_of_mass(m_, d_);
    const dyn::SE3 H(R, com - d_.com);
    dyn::forward_kinematics(m_, d_, H, q);
    dyn::crba(m_, d_);
    return H;
  }

  // After place(): base twist [v_b; w_b] in I for momentum P (linear) and L_O (about I's origin).
  Vec6 base_twist(const Eigen::VectorXd& qd, const Eigen::Vector3d& P, const Eigen::Vector3d& L_O) {
    Vec6 L;
    L << P, L_O - d_.H_base.p.cross(P);
    Vec6 tw;
    dyn::base_twist_from_momentum(m_, d_, L, qd, tw);
    return tw;
  }

  // After place(): joint torques (n) for the motion (tw, qd, qdd) with no wrench on the base.
  Eigen::VectorXd torque(const Vec6& tw, const Eigen::VectorXd& qd, const Eigen::VectorXd& qdd) {
    Eigen::VectorXd nu(6 + n_);
    nu << tw, qd;
    const Eigen::MatrixXd M = d_.M;  // nonlinear_effects leaves M alone, but keep our own copy
    dyn::nonlinear_effects(m_, d_, nu);
    const Vec6 rhs = d_.nle.head<6>() + M.block(0, 6, 6, n_) * qdd;
    const Vec6 a_b = -M.topLeftCorner<6, 6>().ldlt().solve(rhs);
    return M.block(0, 6, 6, n_).transpose() * a_b + M.bottomRightCorner(n_, n_) * qdd + d_.nle.tail(n_);
  }

  // After place(): pose and twist [v; w] in I of frame `f` for generalized velocity (tw, qd).
  void frame_motion(int f, const Vec6& tw, const Eigen::VectorXd& qd, dyn::SE3& H, Vec6& twist) {
    dyn::frame_jacobian(m_, d_, f);
    Eigen::VectorXd nu(6 + n_);
    nu << tw, qd;
    H = d_.frame_pose[static_cast<size_t>(f)];
    twist = d_.J * nu;
  }

  const dyn::Model& model() const { return m_; }

 private:
  const dyn::Model& m_;
  dyn::Data d_;
  int n_;
};

double angle_between(const Eigen::Matrix3d& A, const Eigen::Matrix3d& B) {
  return Eigen::AngleAxisd(A.transpose() * B).angle();
}

// Classical RK4 on the base attitude (quaternion, renormalized) from t0 to t1 in steps <= h.
template <typename Omega>
Eigen::Matrix3d integrate_attitude(const Eigen::Matrix3d& R0, double t0, double t1, double h_max, Omega&& omega) {
  Eigen::Quaterniond q(R0);
  const int steps = std::max(1, static_cast<int>(std::ceil((t1 - t0) / h_max - 1e-9)));
  const double h = (t1 - t0) / steps;
  auto rate = [&](double t, const Eigen::Quaterniond& x) {
    const Eigen::Vector3d w = omega(t, x.normalized().toRotationMatrix());
    return Eigen::Vector4d(0.5 * (Eigen::Quaterniond(0, w.x(), w.y(), w.z()) * x).coeffs());
  };
  auto add = [](const Eigen::Quaterniond& x, const Eigen::Vector4d& k, double s) {
    Eigen::Quaterniond y;
    y.coeffs() = x.coeffs() + s * k;
    return y;
  };
  for (int s = 0; s < steps; ++s) {
    const double t = t0 + s * h;
    const Eigen::Vector4d k1 = rate(t, q);
    const Eigen::Vector4d k2 = rate(t + h / 2, add(q, k1, h / 2));
    const Eigen::Vector4d k3 = rate(t + h / 2, add(q, k2, h / 2));
    const Eigen::Vector4d k4 = rate(s + 1 == steps ? t1 : t + h, add(q, k3, h));
    q.coeffs() += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
    q.normalize();
  }
  return q.toRotationMatrix();
}

// Two stored samples closer than this are a deliberate discontinuity of the reference (the
// tracking law's doubled node at the end of homing, 1e-6 s apart): the motion is checked on each
// side, the velocity step between them is reported, never differentiated.
constexpr double kDoubledNode = 1e-4;

// The doubled nodes of a reference: intervals [t_k, t_k+1] shorter than kDoubledNode.
std::vector<std::pair<double, double>> doubled_nodes(const sy::SampledReference& ref) {
  std::vector<std::pair<double, double>> g;
  for (Eigen::Index k = 0; k + 1 < ref.num_samples(); ++k)
    if (ref.t[k + 1] - ref.t[k] < kDoubledNode) g.emplace_back(ref.t[k], ref.t[k + 1]);
  return g;
}

// Times of one sampled phase: `points` per stored interval, plus a uniform grid of `uniform`
// intervals over the phase, sorted and unique, none strictly inside a doubled node.
std::vector<double> phase_times(const sy::SampledReference& ref, int points, int uniform) {
  std::vector<double> t;
  const Eigen::Index n = ref.num_samples();
  for (Eigen::Index k = 0; k + 1 < n; ++k)
    for (int i = 0; i < points; ++i) t.push_back(ref.t[k] + (ref.t[k + 1] - ref.t[k]) * i / points);
  if (n > 0) t.push_back(ref.t[n - 1]);
  if (n > 1)
    for (int i = 0; i <= uniform; ++i) t.push_back(ref.t[0] + (ref.t[n - 1] - ref.t[0]) * i / uniform);
  std::sort(t.begin(), t.end());
  t.erase(std::unique(t.begin(), t.end(), [](double a, double b) { return std::abs(a - b) < 1e-12; }), t.end());
  const auto gaps = doubled_nodes(ref);
  t.erase(std::remove_if(t.begin(), t.end(),
                         [&](double x) {
                           return std::any_of(gaps.begin(), gaps.end(),
                                              [&](const auto& g) { return x > g.first && x < g.second; });
                         }),
          t.end());
  return t;
}

double min_spacing(const std::vector<double>& t) {
  double s = INFINITY;
  for (size_t i = 1; i < t.size(); ++i)
    if (t[i] - t[i - 1] >= kDoubledNode) s = std::min(s, t[i] - t[i - 1]);
  return s;
}

}  // namespace

std::string EntryRecheck::summary() const {
  std::ostringstream os;
  os << samples << " samples, " << violation_count << " violations";
  for (size_t i = 0; i < violations.size() && i < 20; ++i) {
    const auto& v = violations[i];
    os << "\n  " << v.phase << " t=" << v.t << " s " << v.what << " = " << v.value << " outside [" << v.lo << ", "
       << v.hi << "] by " << v.excess;
  }
  os << "\n  worst: " << worst.phase << " t=" << worst.t << " s " << worst.what << " = " << worst.value << " ["
     << worst.lo << ", " << worst.hi << "], excess " << worst.excess;
  os << "\n  pre-grasp " << pregrasp_position_error << " m / " << pregrasp_angle_error << " rad, grasp "
     << grasp_position_error << " m / " << grasp_angle_error << " rad, stored H_GE vs dynamics "
     << reference_position_error << " m / " << reference_angle_error << " rad";
  if (max_velocity_step > 0.0)
    os << "\n  velocity step of " << max_velocity_step << " rad/s at the doubled node t=" << velocity_step_time << " s";
  return os.str();
}

bool EntryRecheck::caught(const std::string& phase, const std::string& what) const {
  return std::any_of(violations.begin(), violations.end(),
                     [&](const RecheckFinding& f) { return f.phase == phase && f.what == what; });
}

EntryRecheck recheck_entry(const planner::Scenario& sc, const planner::ScenarioModels& models, const sy::Entry& e,
                           const RecheckOptions& o) {
  EntryRecheck r;
  Checker check(r, o.limit_tolerance);
  const dyn::Model& chaser = models.chaser;
  const int n = chaser.n_joints;
  const int ee = models.end_effector_frame;
  const double t_f1 = e.phases.t_f1, t_f2 = e.phases.t_f2;
  const planner::PlannerSettings& ps = sc.planner;
  if (!sy::is_usable(e.status)) throw std::invalid_argument("recheck_entry: the entry is not usable");
  if (e.num_joints() != n) throw std::invalid_argument("recheck_entry: joint count differs from the model");

  // The Target from the key (body angular velocity at t = 0, in T), propagated step by step.
  dyn::TargetState target;
  target.H_IT = sc.H_IT0;
  target.omega_T = e.key;
  target.v_com = sc.target_velocity;
  double target_t = 0.0;
  auto target_at = [&](double t) {
    if (t > target_t) {
      target = dyn::propagate_target(models.target, target, t - target_t);
      target_t = t;
    }
    return target;
  };
  auto grasp_pose = [&](const dyn::TargetState& s, dyn::SE3& H, Vec6& tw) {
    dyn::target_frame_motion(models.target, s, models.grasp_frame, H, tw);
  };

  // --- approach and tracking: zero momentum, the system CoM fixed in I.
  FreeFloating ff(chaser);
  sy::ReferenceSample ref = sy::make_reference_sample(n), ref_a = sy::make_reference_sample(n),
                      ref_b = sy::make_reference_sample(n);
  auto phase_ref = [&](double t, bool approach) -> const sy::SampledReference& {
    (void)t;
    return approach ? e.approach : e.tracking;
  };
  auto eval = [&](const sy::SampledReference& p, double t, sy::ReferenceSample& out) {
    if (p.evaluate(t, out) != sy::Result::Ok) throw std::runtime_error("recheck: reference evaluation failed");
  };
  const Eigen::Vector3d zero = Eigen::Vector3d::Zero();
  eval(e.approach, 0.0, ref);
  const Eigen::Vector3d c0 = [&] {
    dyn::Data d(chaser);
    dyn::forward_kinematics(chaser, d, sc.H_IB0, ref.q);
    dyn::center_of_mass(chaser, d);
    return Eigen::Vector3d(d.com);
  }();
  auto omega_pre = [&](bool approach) {
    return [&, approach](double t, const Eigen::Matrix3d& R) {
      eval(phase_ref(t, approach), t, ref_a);
      ff.place(R, ref_a.q, c0);
      return Eigen::Vector3d(ff.base_twist(ref_a.qd, zero, zero).tail<3>());
    };
  };

  Eigen::Matrix3d R_IB = sc.H_IB0.R;
  dyn::SE3 H_IE_f2;
  Eigen::VectorXd q_f2, qd_f2;
  Eigen::Matrix3d R_IB_f2;
  double spacing = INFINITY;
  for (int phase = 0; phase < 2; ++phase) {
    const bool approach = phase == 0;
    const sy::SampledReference& p = approach ? e.approach : e.tracking;
    const char* name = approach ? "approach" : "tracking";
    const int uniform = approach ? o.via_density * ps.approach.via_points : 1;
    const std::vector<double> times = phase_times(p, o.points_per_stored_interval, uniform);
    const auto gaps = doubled_nodes(p);
    for (const auto& g : gaps) {
      eval(p, g.first, ref_a);
      eval(p, g.second, ref_b);
      const double step = (ref_b.qd - ref_a.qd).cwiseAbs().maxCoeff();
      if (step > r.max_velocity_step) {
        r.max_velocity_step = step;
        r.velocity_step_time = g.first;
      }
    }
    spacing = std::min(spacing, min_spacing(times));
    double t_prev = times.front();
    const double t_lo = p.t[0], t_hi = p.t[p.num_samples() - 1];
    for (double t : times) {
      if (t > t_prev) R_IB = integrate_attitude(R_IB, t_prev, t, o.max_step, omega_pre(approach));
      t_prev = t;
      eval(p, t, ref);
      // qdd: differences of the interpolated rate, inside this phase and on one side of a doubled node.
      const double h = 1e-7;
      double ta = std::max(t_lo, t - h), tb = std::min(t_hi, t + h);
      for (const auto& g : gaps) {
        if (t <= g.first) tb = std::min(tb, g.first);
        if (t >= g.second) ta = std::max(ta, g.second);
      }
      eval(p, ta, ref_a);
      eval(p, tb, ref_b);
      const Eigen::VectorXd qdd = (ref_b.qd - ref_a.qd) / (tb - ta);
      ff.place(R_IB, ref.q, c0);
      const Vec6 tw = ff.base_twist(ref.qd, zero, zero);
      check.joints(name, t, chaser, ref.q, ref.qd, ff.torque(tw, ref.qd, qdd));
      dyn::SE3 H_IE;
      Vec6 ee_tw;
      ff.frame_motion(ee, tw, ref.qd, H_IE, ee_tw);
      const dyn::TargetState tgt = target_at(t);
      dyn::SE3 H_IG;
      Vec6 g_tw;
      grasp_pose(tgt, H_IG, g_tw);
      if (o.check_poses) {  // the stored H_GE against the motion its joint trajectory produces
        const dyn::SE3 H_GE = H_IG.inverse() * H_IE;
        const dyn::SE3 stored = dyn::se3_from_position_quaternion_wxyz(ref.position_ge, ref.quaternion_ge_wxyz);
        r.reference_position_error = std::max(r.reference_position_error, (H_GE.p - stored.p).norm());
        r.reference_angle_error = std::max(r.reference_angle_error, angle_between(H_GE.R, stored.R));
      }
      if (approach && o.check_camera && t > 0.0) {
        const Eigen::Vector3d vE = ee_tw.head<3>(), wE = ee_tw.tail<3>();
        const planner::CameraView<double> c =
            planner::camera_view<double>(H_IE.R, H_IE.p, vE, wE, tgt.H_IT.R, tgt.H_IT.p, tgt.v_com);
        check.check(name, "fov_pitch", t, c.pitch, ps.pitch_mid - ps.pitch_delta, ps.pitch_mid + ps.pitch_delta);
        check.check(name, "depth", t, c.depth, planner::kMinDepth, INFINITY);
        check.check(name, "pixel_velocity_x", t, c.pixel_vx, -ps.pixel_velocity_max_x, ps.pixel_velocity_max_x);
        check.check(name, "pixel_velocity_y", t, c.pixel_vy, -ps.pixel_velocity_max_y, ps.pixel_velocity_max_y);
      }
      if (approach && t == t_hi) {  // E at the pre-grasp pose: standoff behind G along -z_G
        const dyn::SE3 P(H_IG.R, H_IG.p - ps.pregrasp_standoff * H_IG.R.col(2));
        r.pregrasp_position_error = (H_IE.p - P.p).norm();
        r.pregrasp_angle_error = angle_between(H_IE.R, P.R);
      }
      if (!approach && t == t_hi) {
        r.grasp_position_error = (H_IE.p - H_IG.p).norm();
        r.grasp_angle_error = angle_between(H_IE.R, H_IG.R);
        H_IE_f2 = H_IE;
        q_f2 = ref.q;
        qd_f2 = ref.qd;
        R_IB_f2 = R_IB;
      }
      ++r.samples;
    }
    if (approach && std::abs(t_hi - t_f1) > 1e-9)
      throw std::runtime_error("recheck: the approach does not end at t_f1");
  }
  if (std::abs(e.tracking.t[e.tracking.num_samples() - 1] - t_f2) > 1e-9)
    throw std::runtime_error("recheck: the tracking does not end at t_f2");

  // --- rigidization: the compound (Target attached at the actual E-relative pose at t_f2) keeps
  // the Target's momentum; its CoM moves with constant velocity.
  const sy::RigidizationPlan& plan = e.rigidization;
  r.rigidization_start_error =
      std::max((plan.q_start - q_f2).cwiseAbs().maxCoeff(), (plan.qd_start - qd_f2).cwiseAbs().maxCoeff());
  const dyn::TargetState tgt_f2 = target_at(t_f2);
  const dyn::SE3 H_ET = H_IE_f2.inverse() * tgt_f2.H_IT;
  const dyn::Model compound = dyn::attach_payload(chaser, ee, models.target.body(), H_ET);
  const Eigen::Vector3d P = models.target.mass * tgt_f2.v_com;
  const Eigen::Vector3d L_O = dyn::target_angular_momentum(models.target, tgt_f2) + tgt_f2.H_IT.p.cross(P);
  const double M_total = [&] {
    dyn::Data d(compound);
    dyn::forward_kinematics(compound, d, dyn::SE3(R_IB_f2, Eigen::Vector3d::Zero()), q_f2);
    dyn::center_of_mass(compound, d);
    return d.mass;
  }();
  // The compound's CoM at the grasp, from the chaser's base pose there (its CoM is still c0).
  FreeFloating fc(compound);
  Eigen::Vector3d c_grasp;
  {
    const dyn::SE3 H_IB = ff.place(R_IB_f2, q_f2, c0);
    dyn::Data d(compound);
    dyn::forward_kinematics(compound, d, H_IB, q_f2);
    dyn::center_of_mass(compound, d);
    c_grasp = d.com;
  }
  Eigen::MatrixXd C;
  sy::control_points_from_parameters(plan.parameters, plan.q_start, plan.qd_start, plan.duration,
                                     sy::EndCondition::Rest, C);
  const sy::JointSpline spline(C, plan.duration);
  Eigen::VectorXd q(n), qd(n), qdd(n);
  auto com_at = [&](double s) { return Eigen::Vector3d(c_grasp + P / M_total * s); };
  auto omega_rigid = [&](double s, const Eigen::Matrix3d& R) {
    spline.evaluate(s, &q, &qd, nullptr);
    fc.place(R, q, com_at(s));
    return Eigen::Vector3d(fc.base_twist(qd, P, L_O).tail<3>());
  };
  const int intervals = o.via_density * ps.rigidization.via_points;
  spacing = std::min(spacing, plan.duration / intervals);
  Eigen::Matrix3d R = R_IB_f2;
  for (int i = 0; i <= intervals; ++i) {
    const double s = plan.duration * i / intervals;
    if (i > 0) R = integrate_attitude(R, plan.duration * (i - 1) / intervals, s, o.max_step, omega_rigid);
    spline.evaluate(s, &q, &qd, &qdd);
    fc.place(R, q, com_at(s));
    const Vec6 tw = fc.base_twist(qd, P, L_O);
    check.joints("rigidization", t_f2 + s, chaser, q, qd, fc.torque(tw, qd, qdd));
    if (i == intervals) r.rigidization_end_speed = qd.cwiseAbs().maxCoeff();
    ++r.samples;
  }
  r.min_sample_spacing = spacing;

  // The Target the entry says it was planned for is the one the scenario describes.
  check.check("consistency", "target_mass", 0.0, e.target.mass - models.target.mass, -1e-12 * models.target.mass,
              1e-12 * models.target.mass, false);
  for (int k = 0; k < 3; ++k) {
    const double I = models.target.principal_inertia[k];
    check.check("consistency", "target_inertia[" + std::to_string(k) + "]", 0.0, e.target.principal_inertia[k] - I,
                -1e-12 * I, 1e-12 * I, false);
  }
  if (o.check_poses) {
    check.check("terminal", "pregrasp_position", t_f1, r.pregrasp_position_error, 0.0, o.position_tolerance, false);
    check.check("terminal", "pregrasp_angle", t_f1, r.pregrasp_angle_error, 0.0, o.angle_tolerance, false);
    check.check("terminal", "grasp_position", t_f2, r.grasp_position_error, 0.0, o.grasp_position_tolerance, false);
    check.check("terminal", "grasp_angle", t_f2, r.grasp_angle_error, 0.0, o.grasp_angle_tolerance, false);
    check.check("consistency", "stored_H_GE_position", 0.0, r.reference_position_error, 0.0,
                o.reference_position_tolerance, false);
    check.check("consistency", "stored_H_GE_angle", 0.0, r.reference_angle_error, 0.0, o.reference_angle_tolerance,
                false);
    check.check("consistency", "rigidization_start", t_f2, r.rigidization_start_error, 0.0, 1e-9, false);
    check.check("consistency", "rigidization_end_speed", t_f2 + plan.duration, r.rigidization_end_speed, 0.0, 1e-9,
                false);
  }
  return r;
}

void write_single_entry_database(const std::string& path, const planner::Scenario& sc, const sy::Entry& entry) {
  database::Metadata meta;
  meta.scenario.text = sc.text;
  meta.scenario.source = sc.source;
  meta.scenario.files = sc.files;
  meta.scenario.signature = planner::scenario_signature(sc);
  meta.grid.lower = {entry.key[0], entry.key[1], entry.key[2]};
  meta.grid.upper = meta.grid.lower;
  meta.grid.counts = {1, 1, 1};
  meta.global_seed = sc.planner.seed;
  sy::Entry e = entry;
  e.grid_index = 0;
  database::Writer(path, meta).write(e);
}

EntryRecheck recheck_stored_entry(const std::string& path, std::int64_t grid_index, const RecheckOptions& options) {
  const database::Reader reader(path);
  const auto entry = reader.read_entry(grid_index);
  if (!entry) throw std::runtime_error(path + ": no entry at grid index " + std::to_string(grid_index));
  const auto& bundle = reader.metadata().scenario;
  const planner::Scenario sc = planner::scenario_from_bundle(bundle.text, bundle.source, bundle.files);
  const planner::ScenarioModels models = planner::load_models(sc);
  return recheck_entry(sc, models, *entry, options);
}

}  // namespace tumblegrasp::test
