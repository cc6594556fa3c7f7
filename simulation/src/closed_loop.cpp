#include "tumblegrasp/simulation/closed_loop.hpp"

#include <algorithm>
#include <cmath>

#include "camera.hpp"
#include "limit_monitor.hpp"
#include "phases.hpp"
#include "recorder.hpp"
#include "run_log.hpp"
#include "tumblegrasp/core/error.hpp"
#include "tumblegrasp/simulation/plant.hpp"

namespace tumblegrasp::simulation {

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

void validate(const Scene& scene, const ClosedLoopConfig& cfg) {
  const int n = scene.chaser.n_joints;
  if (scene.q0.size() != n)
    throw Error("Scene.q0: expected " + std::to_string(n) + " joint positions, got " + std::to_string(scene.q0.size()));
  if (!(cfg.control_rate_hz > 0) || !(cfg.camera.rate_hz > 0) || !(cfg.camera.latency_s >= 0) ||
      !(cfg.observation_s > 0))
    throw Error(
        "ClosedLoopConfig: control_rate_hz, camera.rate_hz and observation_s must be > 0, camera.latency_s >= 0");
  if (cfg.refine.run && !(cfg.refine.lead_s > 0 && cfg.refine.lead_s < cfg.observation_s))
    throw Error("ClosedLoopConfig: refine.lead_s = " + std::to_string(cfg.refine.lead_s) +
                ", expected > 0 and < observation_s = " + std::to_string(cfg.observation_s));
  if (!(cfg.limit_tolerance >= 0.0) || !std::isfinite(cfg.limit_tolerance))
    throw Error("ClosedLoopConfig: limit_tolerance = " + std::to_string(cfg.limit_tolerance) +
                ", expected a finite value >= 0");
  if (cfg.rigidization_clamp) {  // the synthesizer's own checks, now rather than at the grasp
    const dynamics::Model& c = cfg.controller_chaser.n_joints > 0 ? cfg.controller_chaser : scene.chaser;
    try {
      const synthesizer::RigidizationSynthesizer check(detail::rigidization_config(c, cfg));
    } catch (const Error& e) {
      throw Error("ClosedLoopConfig: rigidization_clamp_margin = " + std::to_string(cfg.rigidization_clamp_margin) +
                  " rad for the controller's chaser: " + e.what());
    }
  }
}

namespace {

using namespace detail;

// The controllers' models: the config's where it gives them, else the plant's. Throws Error when
// the controller's chaser has another joint count or a frame is missing.
ControllerModels controller_models(const Scene& scene, const ClosedLoopConfig& cfg) {
  const dynamics::Model& cm = cfg.controller_chaser.n_joints > 0 ? cfg.controller_chaser : scene.chaser;
  const dynamics::TargetModel& ct = cfg.controller_target.mass > 0 ? cfg.controller_target : scene.target;
  if (cm.n_joints != scene.chaser.n_joints)
    throw Error("ClosedLoopConfig.controller_chaser: joint count differs from the plant's");
  const int cee = cm.frame_id(scene.ee_frame);
  return {cm, ct, cee, ct.frames[ct.frame_id(scene.grasp_frame)].placement};
}

// The EKF's configuration: the config's, with the controller's Target inertia.
control::TargetEkfConfig ekf_config(const ClosedLoopConfig& cfg, const dynamics::TargetModel& target) {
  control::TargetEkfConfig c = cfg.ekf;
  c.principal_inertia = target.principal_inertia;
  return c;
}

// One run: the plant from -observation_s (maneuver time t = plant time - observation_s), the
// camera and EKF, the phases and their controllers, the limit monitor and the record.
class ClosedLoop {
 public:
  ClosedLoop(const Scene& scene, const synthesizer::Table& table, const ClosedLoopConfig& cfg, int ee, int gid,
             const ControllerModels& models, RunRecord& rec)
      : cfg_(cfg),
        models_(models),
        gid_(gid),
        h_(1.0 / cfg.control_rate_hz),
        t0_(-cfg.observation_s),
        log_(rec),
        plant_(scene.chaser, ee, scene.target),
        ekf_(ekf_config(cfg, models.target)),
        phases_(scene, table, cfg, models, h_),
        camera_(cfg.camera, models.H_TG, t0_, cfg.ekf.reinitialize_after),
        monitor_(scene.chaser),
        recorder_(t0_, cfg.record_rate_hz, rec.rows) {
    const int n = scene.chaser.n_joints;
    plant_.reset(scene.H_IB0, scene.q0, Eigen::VectorXd::Zero(n),
                 propagate_target_backwards(scene.target, scene.target0, cfg.observation_s));
  }

  // Steps the loop until the run ends, then judges it.
  void run() {
    for (long step = 0;; ++step) {
      const double t = t0_ + step * h_;
      if (phases_.finished(t) || !step_at(t)) break;
    }
    finish();
  }

 private:
  // One control step at t (maneuver time, s); false when the run fails in it.
  bool step_at(double t) {
    StepTruth truth;
    plant_.ee_motion(truth.H_IE, truth.tw_E);
    plant_.target_frame_motion(gid_, truth.H_IG, truth.tw_G);
    camera_.capture(t, truth.H_IE, truth.H_IG, log_);
    const bool new_sample = camera_.deliver(t, ekf_, log_);
    if (ekf_.initialized()) ekf_.predict(t, est_);
    if (!phases_.step(t, truth, ekf_.initialized(), new_sample, est_, plant_, log_)) return false;
    monitor_.torques(t, phases_.tau(), phases_.saturated(), phases_.grasped() ? "PD+" : "impedance", log_);
    // Joint limits of the plant's arm hold throughout (the post-grasp check of issue 14 too).
    if (!monitor_.joints(t, phases_.phase(), plant_.q(), phases_.q_ref(plant_.q()), log_)) return false;
    if (!monitor_.rates(t, phases_.phase(), plant_.qd(), log_)) return false;
    if (recorder_.due(t))
      recorder_.append(t, {phases_, truth, plant_.q(), plant_.qd(), plant_.target_state().omega_T, est_,
                           ekf_.initialized(), models_.H_TG, camera_.last_vision_error(), camera_.last_chi2()});
    plant_.step(h_, phases_.tau());
    return true;
  }

  // The EKF's counts, the end state, and the verdict when no step failed.
  void finish() {
    RunOutcome& out = log_.outcome();
    out.applied = ekf_.applied();
    out.rejected_outliers = ekf_.rejected_outliers();
    out.ekf_reinitializations = ekf_.reinitializations();
    out.final_joint_rate = plant_.qd().cwiseAbs().maxCoeff();
    const double t_end = plant_.time() + t0_;
    if (out.failure.empty()) {
      if (!phases_.grasped())
        log_.fail(t_end, "not_grasped", "the run ended before the grasp");
      else if (out.final_joint_rate > cfg_.rest_joint_rate)
        log_.fail(t_end, "not_at_rest", "max |qd| " + fmt(out.final_joint_rate) + " rad/s at the end");
    }
    out.success = out.failure.empty();
    log_.event(t_end, out.success ? "success" : "end", out.success ? "grasped and at rest" : out.failure);
  }

  const ClosedLoopConfig& cfg_;
  ControllerModels models_;
  const int gid_;
  const double h_, t0_;
  RunLog log_;
  Plant plant_;
  control::TargetEkf ekf_;
  control::TargetEstimate est_;
  ManeuverPhases phases_;
  Camera camera_;
  LimitMonitor monitor_;
  Recorder recorder_;
};

}  // namespace

RunRecord run_closed_loop(const Scene& scene, const synthesizer::Table& table, const ClosedLoopConfig& cfg) {
  const int ee = scene.chaser.frame_id(scene.ee_frame);
  const int gid = scene.target.frame_id(scene.grasp_frame);
  validate(scene, cfg);
  const ControllerModels models = controller_models(scene, cfg);
  RunRecord rec;
  ClosedLoop loop(scene, table, cfg, ee, gid, models, rec);
  loop.run();
  return rec;
}

}  // namespace tumblegrasp::simulation
