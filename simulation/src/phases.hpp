#pragma once
// Internal to the closed loop: the maneuver's phases (lookup, approach and tracking, grasp,
// rigidization) and the controllers that run in them.
#include <memory>
#include <optional>

#include "run_log.hpp"
#include "tumblegrasp/control/impedance.hpp"
#include "tumblegrasp/control/joint_pd_plus.hpp"
#include "tumblegrasp/control/target_ekf.hpp"
#include "tumblegrasp/simulation/closed_loop.hpp"
#include "tumblegrasp/simulation/plant.hpp"
#include "tumblegrasp/synthesizer/rigidization.hpp"

namespace tumblegrasp::simulation::detail {

/// The true motion of E and G at one control step (poses in I, twists [v; w] in I).
struct StepTruth {
  dynamics::SE3 H_IE, H_IG;
  Vector6d tw_E, tw_G;
};

/// What the controllers believe: the chaser and Target models (the plant's unless the config
/// gives its own), E's frame in that chaser and G in that Target (H_TG).
struct ControllerModels {
  const dynamics::Model& chaser;
  const dynamics::TargetModel& target;
  int ee = 0;
  dynamics::SE3 H_TG;
};

/// The Eq. 16 synthesizer's configuration for the controllers' `chaser`: its URDF limits and the
/// clamp of `cfg` (rigidization_clamp, rigidization_clamp_margin).
synthesizer::RigidizationConfig rigidization_config(const dynamics::Model& chaser, const ClosedLoopConfig& cfg);

/// The phase state machine of one run: at t = 0 the lookup keyed by the EKF's estimate; in
/// [0, t_f1) approach (phase 1) and [t_f1, t_f2) tracking (phase 2) with the visual servo and the
/// Cartesian impedance; at t_f2 the grasp check against the truth, the grasp and the start of the
/// Eq. 16 rigidization; then the PD+ tracks it (phase 3) until settle_s after t_f2 + t_f3.
class ManeuverPhases {
 public:
  /// h: the control period (s). Throws Error as the servo and impedance constructors do.
  ManeuverPhases(const Scene& scene, const synthesizer::Table& table, const ClosedLoopConfig& cfg,
                 const ControllerModels& models, double h);

  /// Whether the run is over at t (maneuver time, s): settle_s past the end of rigidization.
  bool finished(double t) const noexcept { return entry_ && t > t_end_ + 1e-9; }
  /// One control step at t: the lookup when t reaches 0, then the torques of the phase (zero
  /// before the lookup). `ekf_ready`: the EKF has an estimate, `est` (predicted to t);
  /// `new_sample`: a frame updated it in this step. Returns false after a failure (logged).
  bool step(double t, const StepTruth& truth, bool ekf_ready, bool new_sample, const control::TargetEstimate& est,
            Plant& plant, RunLog& log);

  int phase() const noexcept { return phase_; }  ///< as RecordRow::phase, of the last step
  bool grasped() const noexcept { return grasped_; }
  const Eigen::VectorXd& tau() const noexcept { return tau_; }  ///< torques of the last step (N m)
  bool saturated() const noexcept { return saturated_; }        ///< the last step's torques were clipped
  /// The last step's joint reference (rad): the entry's in phases 1-2, Eq. 16's in phase 3, else
  /// `q_plant`.
  const Eigen::VectorXd& q_ref(const Eigen::VectorXd& q_plant) const noexcept;
  /// |H_IE - H_e,des| of the last step in phases 1-2 (m, rad); 0 in the others.
  double ee_error_position() const noexcept { return tracking_phase() ? des_p_ : 0.0; }
  double ee_error_angle() const noexcept { return tracking_phase() ? des_a_ : 0.0; }

 private:
  bool tracking_phase() const noexcept { return phase_ == 1 || phase_ == 2; }
  // With cfg.refine: at t = -lead_s the lookup for the EKF's estimate then, refined by
  // cfg.refine.run; the refined entry, if any, is flown from t = 0. False after a failure.
  bool refine(double t, bool ekf_ready, const control::TargetEstimate& est, RunLog& log);
  // The key to look up for the EKF's estimate `omega`: `omega` itself, or scaled onto the table's
  // tumble-rate limit when it lies beyond it by at most cfg.limit_tolerance (logged as event `kind`).
  Eigen::Vector3d key_for(double t, const Eigen::Vector3d& omega, const char* kind, RunLog& log) const;
  // The lookup at t = 0 from the EKF's tumble estimate (or the refined entry); false after a failure.
  bool lookup(double t, bool ekf_ready, const control::TargetEstimate& est, const dynamics::SE3& H_IE, RunLog& log);
  // Phases 1-2: servo + impedance torques; false after a failure.
  bool approach_step(double t, const StepTruth& truth, bool new_sample, const control::TargetEstimate& est,
                     const Plant& plant, RunLog& log);
  // Joint acceleration feed-forward (rad/s^2) by central difference of the entry within the phase.
  void feed_forward(double t);
  // E against the true G composed with the entry's reference: the tracking errors of the step.
  void tracking_error(const StepTruth& truth, RunOutcome& out);
  // At t_f2: the capture envelope against the truth; false (failure grasp_*) outside it.
  bool grasp_check(double t, const StepTruth& truth, RunLog& log);
  // The grasp: the plant attaches the Target, the PD+ gets the compound the EKF's estimate
  // implies and Eq. 16 starts from the measured joint state; false after a failure.
  bool start_rigidization(double t, const control::TargetEstimate& est, Plant& plant, RunLog& log);
  // The controller's compound: its Target model attached where the EKF says T is.
  dynamics::TargetGrasp compound_from_estimate(const control::TargetEstimate& est, const Plant& plant) const;
  // Phase 3: Eq. 16 reference and PD+ torques; false after a failure.
  bool rigidization_step(double t, const Plant& plant, RunLog& log);
  // ms_ from the plant, with the compound's momentum (p, L about the origin of I).
  void measure_compound(const Plant& plant);

  const Scene& scene_;
  const synthesizer::Table& table_;
  const ClosedLoopConfig& cfg_;
  ControllerModels models_;
  const int n_;

  control::VisualServo servo_;
  control::CartesianImpedance impedance_;
  control::CartesianImpedanceInput imp_in_;
  control::CartesianImpedanceOutput imp_out_;
  control::VisualServoInput sv_in_;
  control::VisualServoOutput sv_out_;
  synthesizer::ReferenceSample ref_a_, ref_b_;

  synthesizer::Selection sel_;
  const synthesizer::Entry* entry_ = nullptr;
  bool refine_done_ = false;
  std::optional<synthesizer::Entry> refined_;  ///< the entry cfg.refine.run returned
  double t_f2_ = 0.0, t_end_ = 0.0;
  bool grasped_ = false;
  std::unique_ptr<control::JointPdPlus> pd_;
  std::unique_ptr<synthesizer::RigidizationSynthesizer> syn_;
  synthesizer::JointState rig_ref_;
  control::JointPdPlusOutput pd_out_;
  control::JointReference pd_ref_;
  control::MeasuredState ms_;
  Eigen::Vector3d p_compound_ = Eigen::Vector3d::Zero(), L_O_ = Eigen::Vector3d::Zero();

  int phase_ = 0;
  Eigen::VectorXd tau_;
  bool saturated_ = false;
  double des_p_ = 0.0, des_a_ = 0.0;
};

}  // namespace tumblegrasp::simulation::detail
