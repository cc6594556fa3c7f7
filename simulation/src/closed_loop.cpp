#include "tumblegrasp/simulation/closed_loop.hpp"

#include <cmath>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <memory>
#include <fstream>
#include <random>
#include <sstream>

#include <Eigen/Geometry>

#include "tumblegrasp/core/error.hpp"
#include "tumblegrasp/simulation/plant.hpp"
#include "tumblegrasp/synthesizer/rigidization.hpp"

namespace tumblegrasp::simulation {

namespace {

constexpr double kDeg = M_PI / 180.0;

double angle_of(const Eigen::Matrix3d& R) { return Eigen::AngleAxisd(R).angle(); }

std::string fmt(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.9g", v);
  return b;
}

}  // namespace

std::string limit_breach_json(const JointLimitBreach& b) {
  if (b.joint == 0) return "null";
  return "{\"joint\": " + std::to_string(b.joint) + ", \"phase\": " + std::to_string(b.phase) + ", \"t\": " + fmt(b.t) +
         ", \"q_rad\": " + fmt(b.q) + ", \"limit_rad\": " + fmt(b.limit) + ", \"excess_rad\": " + fmt(b.excess) +
         ", \"q_ref_rad\": " + fmt(b.q_ref) + ", \"ref_margin_rad\": " + fmt(b.ref_margin) + "}";
}

std::string limit_margins_json(const RunOutcome& o) {
  static const char* const name[] = {"approach", "tracking", "rigidization"};
  std::string s = "{";
  for (int p = 0; p < 3; ++p) {
    const JointLimitMargin& m = o.limit_margin[p];
    s += std::string(p ? ", " : "") + "\"" + name[p] + "\": ";
    s += m.joint == 0 ? std::string("null")
                      : "{\"joint\": " + std::to_string(m.joint) + ", \"margin_rad\": " + fmt(m.margin) + ", \"t\": " +
                            fmt(m.t) + "}";
  }
  return s + "}";
}

namespace {

struct Pending {
  double deliver = 0.0;
  control::TargetPoseMeasurement m;
  double position_error = 0.0;  // |p_meas - p_true| of G (m)
};

}  // namespace

dynamics::TargetState propagate_target_backwards(const dynamics::TargetModel& target, const dynamics::TargetState& s,
                                                 double t) {
  dynamics::TargetState r = s;
  r.omega_T = -s.omega_T;
  r = dynamics::propagate_target(target, r, t, 1e-3);
  r.omega_T = -r.omega_T;
  r.H_IT.p = s.H_IT.p - t * s.v_com;
  r.v_com = s.v_com;
  return r;
}

RunRecord run_closed_loop(const Scene& scene, const synthesizer::Table& table, const ClosedLoopConfig& cfg) {
  RunRecord rec;
  RunOutcome& out = rec.outcome;
  const int ee = scene.chaser.frame_id(scene.ee_frame);
  const int gid = scene.target.frame_id(scene.grasp_frame);
  const int n = scene.chaser.n_joints;
  if (scene.q0.size() != n)
    throw Error("Scene.q0: expected " + std::to_string(n) + " joint positions, got " + std::to_string(scene.q0.size()));
  if (!(cfg.control_rate_hz > 0) || !(cfg.camera.rate_hz > 0) || !(cfg.camera.latency_s >= 0) || !(cfg.observation_s > 0))
    throw Error("ClosedLoopConfig: control_rate_hz, camera.rate_hz and observation_s must be > 0, camera.latency_s >= 0");
  const dynamics::Model& cm = cfg.controller_chaser.n_joints > 0 ? cfg.controller_chaser : scene.chaser;
  const dynamics::TargetModel& ct = cfg.controller_target.mass > 0 ? cfg.controller_target : scene.target;
  if (cm.n_joints != n) throw Error("ClosedLoopConfig.controller_chaser: joint count differs from the plant's");
  const int cee = cm.frame_id(scene.ee_frame);
  const dynamics::SE3 H_TG_c = ct.frames[ct.frame_id(scene.grasp_frame)].placement;

  // Plant from -observation_s; maneuver time t = plant time - observation_s.
  Plant plant(scene.chaser, ee, scene.target);
  plant.reset(scene.H_IB0, scene.q0, Eigen::VectorXd::Zero(n),
              propagate_target_backwards(scene.target, scene.target0, cfg.observation_s));
  const double h = 1.0 / cfg.control_rate_hz;
  const double t0 = -cfg.observation_s;

  control::TargetEkfConfig ekf_cfg = cfg.ekf;
  ekf_cfg.principal_inertia = ct.principal_inertia;
  control::TargetEkf ekf(ekf_cfg);
  control::VisualServo servo(cfg.servo);
  control::CartesianImpedance impedance(cm, cee, cfg.impedance);
  control::CartesianImpedanceInput imp_in = control::make_impedance_input(n);
  control::CartesianImpedanceOutput imp_out = impedance.make_output();
  control::VisualServoInput sv_in;
  sv_in.dt = h;
  sv_in.reference = synthesizer::make_reference_sample(n);
  control::VisualServoOutput sv_out;
  synthesizer::ReferenceSample ref_a = synthesizer::make_reference_sample(n), ref_b = synthesizer::make_reference_sample(n);

  std::mt19937_64 rng(cfg.camera.seed);
  std::normal_distribution<double> nd(0.0, 1.0);
  std::uniform_real_distribution<double> ud(0.0, 1.0);
  std::deque<Pending> pending;
  long frame_index = 0;
  double last_chi2 = std::nan(""), last_vision_error = std::nan("");
  bool in_dropout = false;

  synthesizer::Selection sel = table.make_selection();
  const synthesizer::Entry* entry = nullptr;
  double t_f2 = 0.0, t_end = 0.0;
  bool grasped = false;
  std::unique_ptr<control::JointPdPlus> pd;
  std::unique_ptr<synthesizer::RigidizationSynthesizer> syn;
  synthesizer::JointState rig_ref;
  control::JointPdPlusOutput pd_out;
  control::JointReference pd_ref = control::make_joint_reference(n);
  control::MeasuredState ms = control::make_measured_state(n);
  Eigen::Vector3d p_compound = Eigen::Vector3d::Zero(), L_O = Eigen::Vector3d::Zero();
  Eigen::VectorXd tau = Eigen::VectorXd::Zero(n);
  control::TargetEstimate est;
  const double record_every = 1.0 / cfg.record_rate_hz;
  double next_record = t0;
  double cur_des_p = 0.0, cur_des_a = 0.0;

  bool step_saturated = false;
  double first_saturation = 0.0;
  auto fail = [&](double t, const std::string& why, const std::string& detail) {
    out.failure = why;
    std::string d = why + ": " + detail;
    if (out.torque_saturated_steps > 0)
      d += " (torques clipped to the effort limits in " + std::to_string(out.torque_saturated_steps) +
           " steps from t = " + fmt(first_saturation) + " s)";
    out.failure_detail = d;
    rec.events.push_back({t, "failure", d});
  };

  for (long step = 0;; ++step) {
    const double t = t0 + step * h;
    if (entry && t > t_end + 1e-9) break;
    dynamics::SE3 H_IE, H_IG;
    Vector6d tw_E, tw_G;
    plant.ee_motion(H_IE, tw_E);
    plant.target_frame_motion(gid, H_IG, tw_G);

    // Camera: capture, then delivery after the latency.
    if (t >= t0 + frame_index / cfg.camera.rate_hz - 1e-9) {
      ++frame_index;
      ++out.frames;
      const dynamics::SE3 H_EG = H_IE.inverse() * H_IG;
      const double range = H_EG.p.norm();
      if (range < cfg.camera.dropout_range_m) {
        ++out.dropped;
        if (!in_dropout) rec.events.push_back({t, "dropout_start", "range " + fmt(range) + " m"});
        in_dropout = true;
      } else {
        if (in_dropout) rec.events.push_back({t, "dropout_end", "range " + fmt(range) + " m"});
        in_dropout = false;
        const double grow = 1.0 + std::pow(cfg.camera.near_range_m / range, 2);
        const double sp = cfg.camera.position_sigma_m * grow, sa = cfg.camera.angle_sigma_deg * kDeg * grow;
        Eigen::Vector3d dp = Eigen::Vector3d::Zero(), da = Eigen::Vector3d::Zero();
        if (cfg.camera.noise) {
          for (int i = 0; i < 3; ++i) dp[i] = sp * nd(rng);
          for (int i = 0; i < 3; ++i) da[i] = sa * nd(rng);
          if (ud(rng) < cfg.camera.outlier_probability) {
            Eigen::Vector3d dir(nd(rng), nd(rng), nd(rng));
            dir.normalize();
            if (frame_index % 2) dp += cfg.camera.outlier_position_m * dir;
            else da += cfg.camera.outlier_angle_deg * kDeg * dir;
          }
        }
        const double ang = da.norm();
        const dynamics::SE3 H_EG_m(
            (ang > 0 ? Eigen::AngleAxisd(ang, da / ang).toRotationMatrix() : Eigen::Matrix3d::Identity()) * H_EG.R,
            H_EG.p + dp);
        const double sps = std::max(sp, cfg.camera.min_sigma_position_m);
        const double sas = std::max(sa, cfg.camera.min_sigma_angle_deg * kDeg);
        control::Matrix6d cov = control::Matrix6d::Zero();
        cov.diagonal() << Eigen::Vector3d::Constant(sps * sps), Eigen::Vector3d::Constant(sas * sas);
        Pending pm;
        pm.deliver = t + cfg.camera.latency_s;
        control::target_pose_from_camera(H_IE, H_EG_m, cov, H_TG_c, t, pm.m);
        pm.position_error = dp.norm();
        pending.push_back(pm);
      }
    }
    bool new_sample = false;
    while (!pending.empty() && pending.front().deliver <= t + 1e-9) {
      const Pending pm = pending.front();
      pending.pop_front();
      last_vision_error = pm.position_error;
      if (!ekf.initialized()) {
        ekf.initialize_from(pm.m);  // starts at the capture time; predict() below brings it to t
        rec.events.push_back({t, "ekf_initialized", "from the first frame"});
        continue;
      }
      control::EkfUpdateInfo info;
      const control::Result r = ekf.update(pm.m, &info);
      if (r == control::Result::Ok || r == control::Result::RejectedOutlier || r == control::Result::Reinitialized)
        last_chi2 = info.mahalanobis2;
      if (r == control::Result::Ok || r == control::Result::Reinitialized) new_sample = true;
      if (r == control::Result::RejectedOutlier)
        rec.events.push_back({t, "outlier_rejected", "d2 " + fmt(info.mahalanobis2)});
      else if (r == control::Result::Reinitialized)
        rec.events.push_back({t, "ekf_reinitialized", "after " + std::to_string(cfg.ekf.reinitialize_after) +
                                                          " rejected frames in a row (d2 " + fmt(info.mahalanobis2) + ")"});
    }
    if (ekf.initialized()) ekf.predict(t, est);

    // Lookup at t = 0 from the EKF's tumble estimate.
    if (!entry && t >= -1e-9) {
      out.key_true = scene.target0.omega_T;
      if (!ekf.initialized()) {
        fail(t, "no_estimate", "no camera frame reached the EKF before t = 0");
        break;
      }
      out.key_estimate = est.omega_T;
      const synthesizer::Result r = table.select(out.key_estimate, sel);
      if (synthesizer::Result::Ok != r && synthesizer::Result::OutsideCoverage != r) {
        fail(t, "lookup", std::string(synthesizer::to_string(r)) + " for the estimated key");
        break;
      }
      entry = sel.entry;
      out.key_selected = entry->key;
      out.key_distance = sel.distance;
      rec.events.push_back({t, "lookup", std::string(synthesizer::to_string(r)) + ", grid index " +
                                             std::to_string(entry->grid_index) + ", distance " + fmt(sel.distance)});
      t_f2 = entry->phases.t_f2;
      t_end = t_f2 + entry->phases.t_f3 + cfg.settle_s;
      servo.reset(H_IE);
    }

    int phase = 0;
    tau.setZero();
    if (entry && t < t_f2 - 1e-9) {
      phase = t < entry->phases.t_f1 ? 1 : 2;
      if (entry->reference(t, sv_in.reference) != synthesizer::Result::Ok) {
        fail(t, "reference", "entry reference not available at t");
        break;
      }
      // Joint acceleration feed-forward by central difference within the phase.
      const double lo = phase == 1 ? 0.0 : entry->phases.t_f1, hi = phase == 1 ? entry->phases.t_f1 - 1e-9 : t_f2;
      const double ta = std::max(lo, t - 1e-3), tb = std::min(hi, t + 1e-3);
      entry->reference(ta, ref_a);
      entry->reference(tb, ref_b);
      imp_in.qdd_ff = (ref_b.qd - ref_a.qd) / std::max(tb - ta, 1e-9);
      control::grasp_frame_from_estimate(est, H_TG_c, sv_in.H_IG, sv_in.twist_G);
      sv_in.H_IE = H_IE;
      sv_in.new_sample = new_sample;
      servo.update(sv_in, sv_out);
      imp_in.state.H_IB = plant.base_pose();
      imp_in.state.q = plant.q();
      imp_in.state.qd = plant.qd();
      imp_in.state.momentum.setZero();
      imp_in.H_desired = sv_out.H_virtual;
      imp_in.twist_desired = sv_out.twist_virtual;
      imp_in.q_ref = sv_in.reference.q;
      imp_in.qd_ref = sv_in.reference.qd;
      if (impedance.update(imp_in, imp_out) != control::Result::Ok) {
        fail(t, "controller", "impedance update failed (singular J_g or bad input)");
        break;
      }
      tau = imp_out.tau;
      step_saturated = imp_out.saturated;
      // Following the entry: E against the true G composed with the reference.
      const Eigen::Vector4d& qw = sv_in.reference.quaternion_ge_wxyz;
      const dynamics::SE3 H_des_true =
          H_IG * dynamics::SE3(Eigen::Quaterniond(qw[0], qw[1], qw[2], qw[3]).normalized().toRotationMatrix(),
                               sv_in.reference.position_ge);
      cur_des_p = (H_des_true.p - H_IE.p).norm();
      cur_des_a = angle_of(H_des_true.R.transpose() * H_IE.R);
      out.max_tracking_position_error = std::max(out.max_tracking_position_error, cur_des_p);
      out.max_tracking_angle_error = std::max(out.max_tracking_angle_error, cur_des_a);
    } else if (entry && !grasped) {
      // Gripper closing: the capture envelope against the truth.
      const dynamics::SE3 H_EG = H_IE.inverse() * H_IG;
      out.grasp_position_error = H_EG.p.norm();
      out.grasp_angle_error = angle_of(H_EG.R);
      out.grasp_relative_speed = (tw_G.head<3>() - tw_E.head<3>()).norm();
      out.grasp_relative_rate = (tw_G.tail<3>() - tw_E.tail<3>()).norm();
      rec.events.push_back({t, "grasp_check", "position " + fmt(out.grasp_position_error) + " m, angle " +
                                                  fmt(out.grasp_angle_error / kDeg) + " deg, speed " +
                                                  fmt(out.grasp_relative_speed) + " m/s, rate " +
                                                  fmt(out.grasp_relative_rate / kDeg) + " deg/s"});
      if (out.grasp_position_error > cfg.grasp.position_m) { fail(t, "grasp_position", fmt(out.grasp_position_error) + " m"); break; }
      if (out.grasp_angle_error > cfg.grasp.angle_deg * kDeg) { fail(t, "grasp_angle", fmt(out.grasp_angle_error / kDeg) + " deg"); break; }
      if (out.grasp_relative_speed > cfg.grasp.relative_speed_m_s) { fail(t, "grasp_speed", fmt(out.grasp_relative_speed) + " m/s"); break; }
      if (out.grasp_relative_rate > cfg.grasp.relative_rate_deg_s * kDeg) { fail(t, "grasp_rate", fmt(out.grasp_relative_rate / kDeg) + " deg/s"); break; }
      plant.grasp();
      grasped = true;
      // The controller's compound: its Target model attached where the EKF says T is.
      const Eigen::Quaterniond qe(est.quaternion_wxyz[0], est.quaternion_wxyz[1], est.quaternion_wxyz[2], est.quaternion_wxyz[3]);
      const dynamics::SE3 H_IT_est(qe.normalized().toRotationMatrix(), est.position);
      dynamics::Data dtmp(cm);
      dynamics::forward_kinematics(cm, dtmp, plant.base_pose(), plant.q());
      const dynamics::SE3 H_IE_c = dtmp.frame_pose[cee];
      dynamics::TargetState ts_est;
      ts_est.H_IT = H_IT_est;
      ts_est.omega_T = est.omega_T;
      ts_est.v_com = est.velocity;
      const dynamics::TargetGrasp g = dynamics::grasp_target(cm, cee, H_IE_c, ct, ts_est);
      const dynamics::Model& compound = g.compound;
      // Momentum the compound keeps: the chaser's (zero before the grasp) plus the estimated Target's.
      p_compound = g.P;
      L_O = g.L_O;
      pd = std::make_unique<control::JointPdPlus>(compound, cee, cfg.pd);
      pd_out = pd->make_output();
      synthesizer::RigidizationConfig rc;
      rc.num_joints = n;
      rc.limits.q_min = cm.q_min;
      rc.limits.q_max = cm.q_max;
      rc.limits.qd_max = cm.qd_max;
      syn = std::make_unique<synthesizer::RigidizationSynthesizer>(rc);
      rig_ref = syn->make_output();
      const synthesizer::Result sr = syn->start(sel.plan(), plant.q().data(), plant.qd().data(), t);
      rec.events.push_back({t, "rigidization_start", synthesizer::to_string(sr)});
      if (static_cast<int>(sr) < 0 && sr != synthesizer::Result::ErrorLimitViolation) {
        fail(t, "rigidization", std::string("Eq. 16 start: ") + synthesizer::to_string(sr));
        break;
      }
      ms.H_IB = plant.base_pose();
      ms.q = plant.q();
      ms.qd = plant.qd();
      ms.momentum << p_compound, L_O - ms.H_IB.p.cross(p_compound);
      pd->set_gains(ms);
    }
    if (grasped) {
      phase = 3;
      syn->evaluate(t, rig_ref);
      pd_ref.q = rig_ref.q;
      pd_ref.qd = rig_ref.qd;
      pd_ref.qdd = rig_ref.qdd;
      ms.H_IB = plant.base_pose();
      ms.q = plant.q();
      ms.qd = plant.qd();
      ms.momentum << p_compound, L_O - ms.H_IB.p.cross(p_compound);
      if (pd->update(ms, pd_ref, pd_out) != control::Result::Ok) {
        fail(t, "controller", "PD+ update failed");
        break;
      }
      tau = pd_out.tau;
      step_saturated = pd_out.saturated;
    }
    for (int i = 0; i < n; ++i) out.max_torque_ratio = std::max(out.max_torque_ratio, std::abs(tau[i]) / scene.chaser.tau_max[i]);
    // The controllers clip their torques to the effort limits; a clipped step is counted, the first
    // one is an event, and a run that then fails says so in its failure detail.
    if (step_saturated) {
      if (out.torque_saturated_steps == 0) {
        first_saturation = t;
        rec.events.push_back({t, "torque_saturation", std::string(grasped ? "PD+" : "impedance") +
                                                          " torques clipped to the effort limits"});
      }
      ++out.torque_saturated_steps;
    }
    step_saturated = false;
    // Joint limits of the plant's arm hold throughout (the post-grasp check of issue 14 too).
    int over = -1;
    for (int i = 0; i < n; ++i)
      if (plant.q()[i] < scene.chaser.q_min[i] - 1e-9 || plant.q()[i] > scene.chaser.q_max[i] + 1e-9) over = i;
    if (phase > 0) {
      JointLimitMargin& lm = out.limit_margin[phase - 1];
      for (int i = 0; i < n; ++i) {
        const double m = std::min(plant.q()[i] - scene.chaser.q_min[i], scene.chaser.q_max[i] - plant.q()[i]);
        if (lm.joint == 0 || m < lm.margin) lm = {i + 1, m, t};
      }
    }
    if (over >= 0) {
      // Which joint, in which phase, how far past the limit and how far the phase's reference was
      // from it: tells a controller that left the plan from a plan that already touched the limit.
      JointLimitBreach& b = out.limit_breach;
      const double qi = plant.q()[over];
      const bool upper = qi > scene.chaser.q_max[over];
      b.joint = over + 1;
      b.phase = phase;
      b.t = t;
      b.q = qi;
      b.limit = upper ? scene.chaser.q_max[over] : scene.chaser.q_min[over];
      b.excess = std::abs(qi - b.limit);
      b.q_ref = phase == 3 ? pd_ref.q[over] : (phase > 0 ? sv_in.reference.q[over] : qi);
      b.ref_margin = upper ? b.limit - b.q_ref : b.q_ref - b.limit;
      static const char* const phase_name[] = {"observation", "approach", "tracking", "rigidization"};
      fail(t, "joint_limit",
           "joint " + std::to_string(over + 1) + " at " + fmt(qi) + " rad in " + phase_name[phase] + ", " +
               fmt(b.excess * 180.0 / M_PI) + " deg beyond its " + (upper ? "upper" : "lower") + " limit " +
               fmt(b.limit) + " rad; reference " + fmt(b.q_ref) + " rad (" + fmt(b.ref_margin * 180.0 / M_PI) +
               " deg inside the limit), the plant " + fmt((qi - b.q_ref) * 180.0 / M_PI) + " deg from it");
      break;
    }

    if (t >= next_record - 1e-9) {
      next_record += record_every;
      RecordRow row;
      row.t = t;
      row.phase = phase;
      row.q = plant.q();
      row.q_ref = phase == 3 ? pd_ref.q : (phase > 0 ? sv_in.reference.q : plant.q());
      row.qd = plant.qd();
      row.tau = tau;
      row.H_IE = H_IE;
      row.H_IG_true = H_IG;
      Vector6d tmp;
      if (ekf.initialized()) control::grasp_frame_from_estimate(est, H_TG_c, row.H_IG_est, tmp);
      row.omega_true = plant.target_state().omega_T;
      row.omega_est = est.omega_T;
      row.vision_position_error = last_vision_error;
      row.ekf_position_error = (row.H_IG_est.p - H_IG.p).norm();
      row.chi2 = last_chi2;
      row.ee_error_position = phase == 1 || phase == 2 ? cur_des_p : 0.0;
      row.ee_error_angle = phase == 1 || phase == 2 ? cur_des_a : 0.0;
      rec.rows.push_back(std::move(row));
    }
    plant.step(h, tau);
  }
  out.applied = ekf.applied();
  out.rejected_outliers = ekf.rejected_outliers();
  out.ekf_reinitializations = ekf.reinitializations();
  out.final_joint_rate = plant.qd().cwiseAbs().maxCoeff();
  if (out.failure.empty()) {
    if (!grasped) fail(plant.time() + t0, "not_grasped", "the run ended before the grasp");
    else if (out.final_joint_rate > cfg.rest_joint_rate)
      fail(plant.time() + t0, "not_at_rest", "max |qd| " + fmt(out.final_joint_rate) + " rad/s at the end");
  }
  out.success = out.failure.empty();
  rec.events.push_back({plant.time() + t0, out.success ? "success" : "end", out.success ? "grasped and at rest" : out.failure});
  return rec;
}

void write_record(const RunRecord& rec, const ClosedLoopConfig& cfg, const std::string& dir) {
  std::filesystem::create_directories(dir);
  const std::string csv = dir + "/record.csv";
  std::ofstream f(csv);
  if (!f) throw Error(csv + ": cannot open for writing", ErrorKind::IO);
  const int n = rec.rows.empty() ? 0 : static_cast<int>(rec.rows[0].q.size());
  f << "t,phase";
  for (const char* name : {"q", "q_ref", "qd", "tau"})
    for (int i = 0; i < n; ++i) f << "," << name << i + 1;
  f << ",ee_x,ee_y,ee_z,g_x,g_y,g_z,g_est_x,g_est_y,g_est_z,omega_x,omega_y,omega_z,omega_est_x,omega_est_y,omega_est_z,"
       "vision_position_error,ekf_position_error,chi2,ee_error_position,ee_error_angle,"
       "ee_qw,ee_qx,ee_qy,ee_qz,g_qw,g_qx,g_qy,g_qz,g_est_qw,g_est_qx,g_est_qy,g_est_qz\n";
  for (const RecordRow& r : rec.rows) {
    f << fmt(r.t) << "," << r.phase;
    for (const Eigen::VectorXd* v : {&r.q, &r.q_ref, &r.qd, &r.tau})
      for (int i = 0; i < n; ++i) f << "," << fmt((*v)[i]);
    for (const Eigen::Vector3d* v : {&r.H_IE.p, &r.H_IG_true.p, &r.H_IG_est.p, &r.omega_true, &r.omega_est})
      for (int i = 0; i < 3; ++i) f << "," << fmt((*v)[i]);
    f << "," << fmt(r.vision_position_error) << "," << fmt(r.ekf_position_error) << "," << fmt(r.chi2) << ","
      << fmt(r.ee_error_position) << "," << fmt(r.ee_error_angle);
    for (const Eigen::Matrix3d* R : {&r.H_IE.R, &r.H_IG_true.R, &r.H_IG_est.R}) {
      const Eigen::Vector4d qw = dynamics::quaternion_wxyz(*R);
      for (int i = 0; i < 4; ++i) f << "," << fmt(qw[i]);
    }
    f << "\n";
  }
  if (!f) throw Error(csv + ": write failed", ErrorKind::IO);
  const std::string js = dir + "/summary.json";
  std::ofstream j(js);
  if (!j) throw Error(js + ": cannot open for writing", ErrorKind::IO);
  auto vec = [](const Eigen::VectorXd& v) {
    std::string s = "[";
    for (int i = 0; i < v.size(); ++i) s += (i ? ", " : "") + fmt(v[i]);
    return s + "]";
  };
  auto esc = [](const std::string& s) {
    std::string o;
    for (char c : s) o += (c == '"' || c == '\\') ? std::string("\\") + c : std::string(1, c);
    return o;
  };
  const RunOutcome& o = rec.outcome;
  j << "{\n  \"success\": " << (o.success ? "true" : "false") << ",\n  \"failure\": \"" << esc(o.failure) << "\",\n"
    << "  \"failure_detail\": \"" << esc(o.failure_detail) << "\",\n"
    << "  \"joint_limit_breach\": " << limit_breach_json(o.limit_breach) << ",\n"
    << "  \"joint_limit_margins\": " << limit_margins_json(o) << ",\n"
    << "  \"key_true_rad_s\": " << vec(o.key_true) << ",\n  \"key_estimate_rad_s\": " << vec(o.key_estimate)
    << ",\n  \"key_selected_rad_s\": " << vec(o.key_selected) << ",\n  \"key_distance\": " << fmt(o.key_distance)
    << ",\n  \"grasp_position_error_m\": " << fmt(o.grasp_position_error)
    << ",\n  \"grasp_angle_error_deg\": " << fmt(o.grasp_angle_error / kDeg)
    << ",\n  \"grasp_relative_speed_m_s\": " << fmt(o.grasp_relative_speed)
    << ",\n  \"grasp_relative_rate_deg_s\": " << fmt(o.grasp_relative_rate / kDeg)
    << ",\n  \"max_tracking_position_error_m\": " << fmt(o.max_tracking_position_error)
    << ",\n  \"max_tracking_angle_error_deg\": " << fmt(o.max_tracking_angle_error / kDeg)
    << ",\n  \"final_joint_rate_rad_s\": " << fmt(o.final_joint_rate) << ",\n  \"max_torque_ratio\": " << fmt(o.max_torque_ratio)
    << ",\n  \"torque_saturated_steps\": " << o.torque_saturated_steps
    << ",\n  \"camera_frames\": " << o.frames << ",\n  \"ekf_applied\": " << o.applied
    << ",\n  \"ekf_rejected_outliers\": " << o.rejected_outliers
    << ",\n  \"ekf_reinitializations\": " << o.ekf_reinitializations << ",\n  \"camera_dropped\": " << o.dropped
    << ",\n  \"config\": {\"control_rate_hz\": " << fmt(cfg.control_rate_hz) << ", \"camera_rate_hz\": " << fmt(cfg.camera.rate_hz)
    << ", \"camera_latency_s\": " << fmt(cfg.camera.latency_s) << ", \"camera_noise\": " << (cfg.camera.noise ? "true" : "false")
    << ", \"outlier_probability\": " << fmt(cfg.camera.outlier_probability) << ", \"capture_position_m\": " << fmt(cfg.grasp.position_m)
    << ", \"capture_angle_deg\": " << fmt(cfg.grasp.angle_deg) << ", \"observation_s\": " << fmt(cfg.observation_s) << "},\n"
    << "  \"events\": [\n";
  for (size_t k = 0; k < rec.events.size(); ++k)
    j << "    {\"t\": " << fmt(rec.events[k].t) << ", \"kind\": \"" << esc(rec.events[k].kind) << "\", \"detail\": \""
      << esc(rec.events[k].detail) << "\"}" << (k + 1 < rec.events.size() ? "," : "") << "\n";
  j << "  ]\n}\n";
  if (!j) throw Error(js + ": write failed", ErrorKind::IO);
}

}  // namespace tumblegrasp::simulation
