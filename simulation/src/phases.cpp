#include "phases.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

namespace tumblegrasp::simulation::detail {

synthesizer::RigidizationConfig rigidization_config(const dynamics::Model& chaser, const ClosedLoopConfig& cfg) {
  synthesizer::RigidizationConfig rc;
  rc.num_joints = chaser.n_joints;
  rc.limits.q_min = chaser.q_min;
  rc.limits.q_max = chaser.q_max;
  rc.limits.qd_max = chaser.qd_max;
  rc.clamp_to_limits = cfg.rigidization_clamp;
  rc.clamp_margin = cfg.rigidization_clamp_margin;
  return rc;
}

ManeuverPhases::ManeuverPhases(const Scene& scene, const synthesizer::Table& table, const ClosedLoopConfig& cfg,
                               const ControllerModels& models, double h)
    : scene_(scene),
      table_(table),
      cfg_(cfg),
      models_(models),
      n_(scene.chaser.n_joints),
      servo_(cfg.servo),
      impedance_(models.chaser, models.ee, cfg.impedance),
      imp_in_(control::make_impedance_input(n_)),
      imp_out_(impedance_.make_output()),
      ref_a_(synthesizer::make_reference_sample(n_)),
      ref_b_(synthesizer::make_reference_sample(n_)),
      sel_(table.make_selection()),
      pd_ref_(control::make_joint_reference(n_)),
      ms_(control::make_measured_state(n_)),
      tau_(Eigen::VectorXd::Zero(n_)) {
  sv_in_.dt = h;
  sv_in_.reference = synthesizer::make_reference_sample(n_);
}

const Eigen::VectorXd& ManeuverPhases::q_ref(const Eigen::VectorXd& q_plant) const noexcept {
  return phase_ == 3 ? pd_ref_.q : (phase_ > 0 ? sv_in_.reference.q : q_plant);
}

bool ManeuverPhases::step(double t, const StepTruth& truth, bool ekf_ready, bool new_sample,
                          const control::TargetEstimate& est, Plant& plant, RunLog& log) {
  if (cfg_.refine.run && !refine_done_ && t >= -cfg_.refine.lead_s - 1e-9 && !refine(t, ekf_ready, est, log))
    return false;
  if (!entry_ && t >= -1e-9 && !lookup(t, ekf_ready, est, truth.H_IE, log)) return false;
  phase_ = 0;
  tau_.setZero();
  saturated_ = false;
  if (entry_ && t < t_f2_ - 1e-9) {
    if (!approach_step(t, truth, new_sample, est, plant, log)) return false;
  } else if (entry_ && !grasped_) {
    if (!grasp_check(t, truth, log) || !start_rigidization(t, est, plant, log)) return false;
  }
  return !grasped_ || rigidization_step(t, plant, log);
}

bool ManeuverPhases::refine(double t, bool ekf_ready, const control::TargetEstimate& est, RunLog& log) {
  refine_done_ = true;
  std::string note;  // "refined[: detail]" or "fallback: why"
  if (!ekf_ready) {
    note = "fallback: no camera frame reached the EKF before the refinement";
  } else {
    const Eigen::Vector3d estimate = key_for(t, est.omega_T, "refine", log);
    const synthesizer::Result r = table_.select(estimate, sel_);
    if (synthesizer::Result::Ok != r && synthesizer::Result::OutsideCoverage != r) {
      note = std::string("fallback: lookup ") + synthesizer::to_string(r) + " for the estimated key";
    } else {
      synthesizer::Entry refined;
      std::string detail;
      if (cfg_.refine.run(*sel_.entry, estimate, refined, detail)) {
        refined_ = std::move(refined);
        note = detail.empty() ? "refined" : "refined: " + detail;
      } else {
        note = "fallback: " + detail;
      }
    }
  }
  log.outcome().refine = refined_ ? "refined" : note;
  log.event(t, "refine", note);
  return true;
}

Eigen::Vector3d ManeuverPhases::key_for(double t, const Eigen::Vector3d& omega, const char* kind, RunLog& log) const {
  const double limit = table_.options().max_key_norm, norm = omega.norm();
  // A norm the table itself serves (within its slack) is looked up as it is.
  if (!(norm > limit * (1.0 + synthesizer::TableOptions::kMaxKeyNormSlack)) ||
      !(norm <= limit * (1.0 + cfg_.limit_tolerance)))
    return omega;
  log.event(t, kind,
            "estimate " + fmt(norm * 180.0 / M_PI) + " deg/s beyond the tumble-rate limit " +
                fmt(limit * 180.0 / M_PI) + " deg/s: looked up scaled onto the limit");
  return omega * (limit / norm);
}

bool ManeuverPhases::lookup(double t, bool ekf_ready, const control::TargetEstimate& est, const dynamics::SE3& H_IE,
                            RunLog& log) {
  RunOutcome& out = log.outcome();
  out.key_true = scene_.target0.omega_T;
  if (!ekf_ready) {
    log.fail(t, "no_estimate", "no camera frame reached the EKF before t = 0");
    return false;
  }
  out.key_estimate = est.omega_T;
  std::string what;
  if (refined_) {
    entry_ = &*refined_;
    out.key_distance = (out.key_estimate - Eigen::Vector3d(entry_->key)).norm();
    what = "refined entry for the estimate at t = -" + fmt(cfg_.refine.lead_s) + " s";
  } else {
    const synthesizer::Result r = table_.select(key_for(t, out.key_estimate, "lookup", log), sel_);
    if (synthesizer::Result::Ok != r && synthesizer::Result::OutsideCoverage != r) {
      log.fail(t, "lookup", std::string(synthesizer::to_string(r)) + " for the estimated key");
      return false;
    }
    entry_ = sel_.entry;
    out.key_distance = sel_.distance;
    what = std::string(synthesizer::to_string(r)) + ", grid index " + std::to_string(entry_->grid_index);
  }
  out.key_selected = entry_->key;
  log.event(t, "lookup", what + ", distance " + fmt(out.key_distance));
  t_f2_ = entry_->phases.t_f2;
  t_end_ = t_f2_ + entry_->phases.t_f3 + cfg_.settle_s;
  servo_.reset(H_IE);
  return true;
}

void ManeuverPhases::feed_forward(double t) {
  const double lo = phase_ == 1 ? 0.0 : entry_->phases.t_f1, hi = phase_ == 1 ? entry_->phases.t_f1 - 1e-9 : t_f2_;
  const double ta = std::max(lo, t - 1e-3), tb = std::min(hi, t + 1e-3);
  entry_->reference(ta, ref_a_);
  entry_->reference(tb, ref_b_);
  imp_in_.qdd_ff = (ref_b_.qd - ref_a_.qd) / std::max(tb - ta, 1e-9);
}

bool ManeuverPhases::approach_step(double t, const StepTruth& truth, bool new_sample,
                                   const control::TargetEstimate& est, const Plant& plant, RunLog& log) {
  phase_ = t < entry_->phases.t_f1 ? 1 : 2;
  if (entry_->reference(t, sv_in_.reference) != synthesizer::Result::Ok) {
    log.fail(t, "reference", "entry reference not available at t");
    return false;
  }
  feed_forward(t);
  control::grasp_frame_from_estimate(est, models_.H_TG, sv_in_.H_IG, sv_in_.twist_G);
  sv_in_.H_IE = truth.H_IE;
  sv_in_.new_sample = new_sample;
  servo_.update(sv_in_, sv_out_);
  imp_in_.state.H_IB = plant.base_pose();
  imp_in_.state.q = plant.q();
  imp_in_.state.qd = plant.qd();
  imp_in_.state.momentum.setZero();
  imp_in_.H_desired = sv_out_.H_virtual;
  imp_in_.twist_desired = sv_out_.twist_virtual;
  imp_in_.q_ref = sv_in_.reference.q;
  imp_in_.qd_ref = sv_in_.reference.qd;
  if (impedance_.update(imp_in_, imp_out_) != control::Result::Ok) {
    log.fail(t, "controller", "impedance update failed (singular J_g or bad input)");
    return false;
  }
  tau_ = imp_out_.tau;
  saturated_ = imp_out_.saturated;
  tracking_error(truth, log.outcome());
  return true;
}

void ManeuverPhases::tracking_error(const StepTruth& truth, RunOutcome& out) {
  const Eigen::Vector4d& qw = sv_in_.reference.quaternion_ge_wxyz;
  const dynamics::SE3 H_des_true =
      truth.H_IG * dynamics::SE3(Eigen::Quaterniond(qw[0], qw[1], qw[2], qw[3]).normalized().toRotationMatrix(),
                                 sv_in_.reference.position_ge);
  des_p_ = (H_des_true.p - truth.H_IE.p).norm();
  des_a_ = angle_of(H_des_true.R.transpose() * truth.H_IE.R);
  out.max_tracking_position_error = std::max(out.max_tracking_position_error, des_p_);
  out.max_tracking_angle_error = std::max(out.max_tracking_angle_error, des_a_);
}

bool ManeuverPhases::grasp_check(double t, const StepTruth& truth, RunLog& log) {
  RunOutcome& out = log.outcome();
  const dynamics::SE3 H_EG = truth.H_IE.inverse() * truth.H_IG;
  out.grasp_position_error = H_EG.p.norm();
  out.grasp_angle_error = angle_of(H_EG.R);
  out.grasp_relative_speed = (truth.tw_G.head<3>() - truth.tw_E.head<3>()).norm();
  out.grasp_relative_rate = (truth.tw_G.tail<3>() - truth.tw_E.tail<3>()).norm();
  log.event(t, "grasp_check",
            "position " + fmt(out.grasp_position_error) + " m, angle " + fmt(out.grasp_angle_error / kDeg) +
                " deg, speed " + fmt(out.grasp_relative_speed) + " m/s, rate " + fmt(out.grasp_relative_rate / kDeg) +
                " deg/s");
  const GraspCriteria& g = cfg_.grasp;
  if (out.grasp_position_error > g.position_m) {
    log.fail(t, "grasp_position", fmt(out.grasp_position_error) + " m");
    return false;
  }
  if (out.grasp_angle_error > g.angle_deg * kDeg) {
    log.fail(t, "grasp_angle", fmt(out.grasp_angle_error / kDeg) + " deg");
    return false;
  }
  if (out.grasp_relative_speed > g.relative_speed_m_s) {
    log.fail(t, "grasp_speed", fmt(out.grasp_relative_speed) + " m/s");
    return false;
  }
  if (out.grasp_relative_rate > g.relative_rate_deg_s * kDeg) {
    log.fail(t, "grasp_rate", fmt(out.grasp_relative_rate / kDeg) + " deg/s");
    return false;
  }
  return true;
}

dynamics::TargetGrasp ManeuverPhases::compound_from_estimate(const control::TargetEstimate& est,
                                                             const Plant& plant) const {
  const Eigen::Vector4d& qw = est.quaternion_wxyz;
  const Eigen::Quaterniond qe(qw[0], qw[1], qw[2], qw[3]);
  dynamics::Data data(models_.chaser);
  dynamics::forward_kinematics(models_.chaser, data, plant.base_pose(), plant.q());
  const dynamics::SE3 H_IE_c = data.frame_pose[models_.ee];
  dynamics::TargetState ts_est;
  ts_est.H_IT = dynamics::SE3(qe.normalized().toRotationMatrix(), est.position);
  ts_est.omega_T = est.omega_T;
  ts_est.v_com = est.velocity;
  return dynamics::grasp_target(models_.chaser, models_.ee, H_IE_c, models_.target, ts_est);
}

void ManeuverPhases::measure_compound(const Plant& plant) {
  ms_.H_IB = plant.base_pose();
  ms_.q = plant.q();
  ms_.qd = plant.qd();
  ms_.momentum << p_compound_, L_O_ - ms_.H_IB.p.cross(p_compound_);
}

bool ManeuverPhases::start_rigidization(double t, const control::TargetEstimate& est, Plant& plant, RunLog& log) {
  plant.grasp();
  grasped_ = true;
  const dynamics::TargetGrasp g = compound_from_estimate(est, plant);
  // Momentum the compound keeps: the chaser's (zero before the grasp) plus the estimated Target's.
  p_compound_ = g.P;
  L_O_ = g.L_O;
  pd_ = std::make_unique<control::JointPdPlus>(g.compound, models_.ee, cfg_.pd);
  pd_out_ = pd_->make_output();
  syn_ = std::make_unique<synthesizer::RigidizationSynthesizer>(rigidization_config(models_.chaser, cfg_));
  rig_ref_ = syn_->make_output();
  const synthesizer::Result sr = syn_->start(sel_.plan(), plant.q().data(), plant.qd().data(), t);
  log.event(t, "rigidization_start",
            std::string(synthesizer::to_string(sr)) +
                (syn_->num_clamped() > 0
                     ? ", " + std::to_string(syn_->num_clamped()) + " control points clamped into the joint limits"
                     : std::string()));
  if (static_cast<int>(sr) < 0 && sr != synthesizer::Result::ErrorLimitViolation) {
    log.fail(t, "rigidization", std::string("Eq. 16 start: ") + synthesizer::to_string(sr));
    return false;
  }
  measure_compound(plant);
  pd_->set_gains(ms_);
  return true;
}

bool ManeuverPhases::rigidization_step(double t, const Plant& plant, RunLog& log) {
  phase_ = 3;
  syn_->evaluate(t, rig_ref_);
  pd_ref_.q = rig_ref_.q;
  pd_ref_.qd = rig_ref_.qd;
  pd_ref_.qdd = rig_ref_.qdd;
  measure_compound(plant);
  if (pd_->update(ms_, pd_ref_, pd_out_) != control::Result::Ok) {
    log.fail(t, "controller", "PD+ update failed");
    return false;
  }
  tau_ = pd_out_.tau;
  saturated_ = pd_out_.saturated;
  return true;
}

}  // namespace tumblegrasp::simulation::detail
