#pragma once
// A dynamically consistent entry without the planner: the chaser is driven along a smooth joint
// motion on the plant (PD+ on a quintic, zero momentum), E's motion is recorded, and the Target is
// placed so that its grasp frame G coincides with E at t_f2 (its torque-free motion propagated
// backwards from there). The entry's references are the recorded relative motion H_ge(t) and the
// recorded joints; the key is the Target's body rate at t = 0. A closed loop with exact models that
// starts where the recording started must reproduce the recording.
#include <cmath>
#include <string>
#include <vector>

#include "tumblegrasp/control/joint_pd_plus.hpp"
#include "tumblegrasp/simulation/closed_loop.hpp"
#include "tumblegrasp/simulation/plant.hpp"
#include "tumblegrasp/synthesizer/entry.hpp"

namespace tumblegrasp::simulation::testing {

inline std::string source_path(const std::string& rel) {
  return std::string(TUMBLEGRASP_SOURCE_DIR) + "/" + rel;
}

inline const dynamics::Model& chaser() {
  static const dynamics::Model m = dynamics::load_urdf_file(source_path("models/chaser.urdf"));
  return m;
}
inline const dynamics::TargetModel& target() {
  static const dynamics::TargetModel t = dynamics::load_target_urdf(source_path("models/target.urdf"));
  return t;
}

struct SyntheticCase {
  Scene scene;
  synthesizer::Entry entry;
};

/// `omega_tf2`: the Target's body rate at t_f2 (rad/s); the key is what it was at t = 0.
inline SyntheticCase make_synthetic_case(const Eigen::Vector3d& omega_tf2) {
  SyntheticCase c;
  const int n = 7;
  const synthesizer::PhaseTimes ph{15.0, 18.5, 5.0};
  Eigen::VectorXd qa(n), dq(n);
  qa << 0.3, 0.6, -0.2, -1.2, 0.4, 0.8, 0.1;
  dq << 0.15, -0.1, 0.1, 0.2, -0.1, 0.1, 0.1;
  const int ee = chaser().frame_id("camera");
  const int gid = target().frame_id("grasp");
  const dynamics::SE3 H_TG = target().frames[gid].placement;

  // 1. Record the chaser along q(t) = qa + dq s(t / t_f2), s the quintic rest-to-rest blend.
  Plant p(chaser(), ee, target());
  dynamics::TargetState far;
  far.H_IT.p << 50, 0, 0;
  p.reset(dynamics::SE3::Identity(), qa, Eigen::VectorXd::Zero(n), far);
  control::JointPdPlus pd(chaser(), ee, control::JointPdPlusConfig{});
  control::MeasuredState ms = control::make_measured_state(n);
  control::JointReference ref = control::make_joint_reference(n);
  control::JointPdPlusOutput out = pd.make_output();
  ms.q = qa;
  pd.set_gains(ms);
  const double h = 1e-3, T = ph.t_f2;
  struct Sample {
    double t;
    Eigen::VectorXd q, qd;
    dynamics::SE3 H_IE;
    Vector6d tw;
  };
  std::vector<Sample> rec;
  const int steps = static_cast<int>(std::lround(T / h));
  for (int k = 0; k <= steps; ++k) {
    const double t = k * h, u = t / T;
    const double s = u * u * u * (10 - 15 * u + 6 * u * u), ds = 30 * u * u * (1 - u) * (1 - u) / T,
                 dds = 60 * u * (1 - u) * (1 - 2 * u) / (T * T);
    ref.q = qa + dq * s;
    ref.qd = dq * ds;
    ref.qdd = dq * dds;
    if (k % 20 == 0) {
      Sample sm;
      sm.t = t;
      sm.q = p.q();
      sm.qd = p.qd();
      p.ee_motion(sm.H_IE, sm.tw);
      rec.push_back(sm);
    }
    if (k == steps) break;
    ms.H_IB = p.base_pose();
    ms.q = p.q();
    ms.qd = p.qd();
    ms.momentum = p.chaser_momentum();
    pd.update(ms, ref, out);
    p.step(h, out.tau);
  }

  // 2. The Target: G on E at t_f2, then backwards to t = 0.
  dynamics::TargetState at_tf2;
  at_tf2.H_IT = rec.back().H_IE * H_TG.inverse();
  at_tf2.omega_T = omega_tf2;
  const dynamics::TargetState at0 = propagate_target_backwards(target(), at_tf2, T);

  // 3. References relative to G, sampled every 20 ms, each phase on its own samples.
  auto phase = [&](double t0, double t1) {
    synthesizer::SampledReference r;
    std::vector<const Sample*> sel;
    for (const Sample& sm : rec)
      if (sm.t >= t0 - 1e-9 && sm.t <= t1 + 1e-9) sel.push_back(&sm);
    const int m = static_cast<int>(sel.size());
    r.t.resize(m);
    r.position_ge.resize(3, m);
    r.quaternion_ge_wxyz.resize(4, m);
    r.twist_ge.resize(6, m);
    r.q.resize(n, m);
    r.qd.resize(n, m);
    Eigen::Vector4d prev(1, 0, 0, 0);
    for (int i = 0; i < m; ++i) {
      const Sample& sm = *sel[i];
      const dynamics::TargetState ts = dynamics::propagate_target(target(), at0, sm.t, 1e-3);
      dynamics::SE3 H_IG;
      Vector6d tw_G;
      dynamics::target_frame_motion(target(), ts, gid, H_IG, tw_G);
      const dynamics::SE3 H_GE = H_IG.inverse() * sm.H_IE;
      r.t[i] = sm.t;
      r.position_ge.col(i) = H_GE.p;
      Eigen::Vector4d qw = dynamics::quaternion_wxyz(H_GE.R);
      if (i > 0 && qw.dot(prev) < 0) qw = -qw;
      prev = qw;
      r.quaternion_ge_wxyz.col(i) = qw;
      const Eigen::Vector3d d = sm.H_IE.p - H_IG.p;
      r.twist_ge.col(i).head<3>() = H_IG.R.transpose() * (sm.tw.head<3>() - tw_G.head<3>() - tw_G.tail<3>().cross(d));
      r.twist_ge.col(i).tail<3>() = H_IG.R.transpose() * (sm.tw.tail<3>() - tw_G.tail<3>());
      r.q.col(i) = sm.q;
      r.qd.col(i) = sm.qd;
    }
    return r;
  };
  synthesizer::Entry& e = c.entry;
  e.grid_index = 0;
  e.key = at0.omega_T;
  e.status = synthesizer::EntryStatus::Optimal;
  e.phases = ph;
  e.approach = phase(0.0, ph.t_f1);
  e.tracking = phase(ph.t_f1, ph.t_f2);
  e.target = {target().mass, target().principal_inertia};
  synthesizer::RigidizationPlan& rp = e.rigidization;
  rp.duration = ph.t_f3;
  rp.q_start = rec.back().q;
  rp.qd_start = rec.back().qd;
  rp.parameters.resize(n, 6);
  Eigen::VectorXd off(n);
  off << 0.05, -0.05, 0.03, 0.05, -0.03, 0.05, 0.03;
  for (int i = 1; i <= 6; ++i) rp.parameters.col(i - 1) = rp.q_start + off * (i / 6.0);
  e.cost = 1.0;
  e.max_constraint_violation = 0.0;

  Scene& sc = c.scene;
  sc.chaser = chaser();
  sc.target = target();
  sc.H_IB0 = dynamics::SE3::Identity();
  sc.q0 = qa;
  sc.target0 = at0;
  return c;
}

}  // namespace tumblegrasp::simulation::testing
