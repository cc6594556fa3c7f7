#pragma once
/// \file
/// The closed-loop software-in-the-loop run of one maneuver (paper Fig. 3): the plant (plant.hpp),
/// a camera model, the Target EKF, the lookup of the entry for the EKF's tumble estimate, the
/// visual servo + impedance for approach and tracking, the grasp check, and the Eq. 16 + PD+
/// rigidization. Offline code (allocates, throws Error at configuration time); the controllers it
/// calls are the real-time ones of control/.
///
/// Timeline (maneuver time, s): [-observation_s, 0) the chaser waits at rest and the EKF observes
/// the Target; at 0 the EKF's body-rate estimate keys the lookup; [0, t_f2) approach and tracking;
/// at t_f2 the grasp check, then the plant attaches the Target where it is and the PD+ tracks the
/// Eq. 16 reference started from the measured joint state; the run ends settle_s after t_f2 + t_f3.
#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "tumblegrasp/control/impedance.hpp"
#include "tumblegrasp/control/joint_pd_plus.hpp"
#include "tumblegrasp/control/target_ekf.hpp"
#include "tumblegrasp/dynamics/dynamics.hpp"
#include "tumblegrasp/synthesizer/table.hpp"

namespace tumblegrasp::simulation {

/// The physical situation at maneuver time 0 (what a scenario describes).
struct Scene {
  dynamics::Model chaser;  ///< the plant's chaser
  std::string ee_frame = "camera";
  dynamics::TargetModel target;  ///< the plant's Target
  std::string grasp_frame = "grasp";
  dynamics::SE3 H_IB0;            ///< base pose at t = 0
  Eigen::VectorXd q0;             ///< joint positions at t = 0 (rad), at rest
  dynamics::TargetState target0;  ///< the Target at t = 0 (omega_T = the true tumble state)
};

/// The camera on E measuring H_EG (paper Sec. II-D, Fig. 8).
struct CameraConfig {
  double rate_hz = 20.0;    ///< frames per second (10-25 Hz)
  double latency_s = 0.07;  ///< capture to delivery (50-100 ms)
  bool noise = true;        ///< false: exact poses (the stated covariance still applies)
  /// Noise standard deviations at long range; they grow as sigma (1 + (near_range_m / range)^2).
  double position_sigma_m = 2e-3;
  double angle_sigma_deg = 0.3;
  double near_range_m = 0.1;
  double dropout_range_m = 0.03;     ///< no measurement when |r_EG| is below this (occlusion, Fig. 8)
  double outlier_probability = 0.0;  ///< per frame
  double outlier_position_m = 0.10;  ///< outlier size (position or angle, alternating)
  double outlier_angle_deg = 10.0;
  double min_sigma_position_m = 1e-4;  ///< floor of the covariance stated to the EKF
  double min_sigma_angle_deg = 0.01;
  std::uint64_t seed = 1;
};

/// Capture envelope checked at gripper closing (t_f2).
struct GraspCriteria {
  double position_m = 0.02;          ///< |r_EG|
  double angle_deg = 5.0;            ///< rotation angle of R_EG
  double relative_speed_m_s = 0.02;  ///< |v_G - v_E|
  double relative_rate_deg_s = 2.0;  ///< |w_G - w_E|
};

/// Online refinement of the looked-up entry (optional; the CLI builds `run` on online::refine, so
/// the simulation itself stays planner-free). At maneuver time -lead_s the entry looked up for the
/// EKF's estimate then is handed to `run` with that estimate; an entry `run` returns (usable,
/// planned for the estimate, ready within lead_s) is flown from t = 0 instead of the lookup at 0.
struct Refinement {
  /// Returns true with the entry to fly in `out`, or false (the lookup at t = 0 stands); `note`
  /// says what happened (the "refine" event and RunOutcome::refine). May throw Error.
  std::function<bool(const synthesizer::Entry& looked_up, const Eigen::Vector3d& estimate, synthesizer::Entry& out,
                     std::string& note)>
      run;
  double lead_s = 2.0;  ///< s before t = 0, the time the refinement has (> 0, < observation_s)
};

struct ClosedLoopConfig {
  double control_rate_hz = 1000.0;
  double observation_s = 10.0;  ///< EKF observation before the approach
  /// Simulated time after the end of rigidization before "at rest" is judged: the PD+ law's own
  /// settling (critically damped at JointPdPlusConfig::bandwidth w = 4 rad/s: a joint-rate
  /// transient w^2 e0 t e^(-w t) from a tracking error e0 at the reference's end drops below
  /// 1e-3 rad/s for e0 up to 1e-2 rad within 2 s).
  double settle_s = 2.0;
  double record_rate_hz = 100.0;  ///< rows of the time-series record
  double rest_joint_rate = 1e-3;  ///< "at rest": max |qd| (rad/s) at the end
  /// An estimated tumble rate beyond the table's tumble-rate limit (TableOptions::max_key_norm) by at
  /// most this fraction of it is looked up scaled onto the limit: the Target does not tumble faster
  /// than the limit the database was planned for, so the excess is the estimate's error (event
  /// `lookup` or `refine` says so). Farther beyond, the lookup fails (`ErrorBeyondTumbleLimit`).
  /// >= 0; 0 refuses every estimate beyond the limit.
  double limit_tolerance = 0.05;
  /// The Eq. 16 reference of the rigidization is kept inside the joint position limits, this far
  /// from them where the measured grasp state allows (synthesizer::RigidizationConfig::
  /// clamp_to_limits and clamp_margin; rad, >= 0, docs/control.md "Rigidization near a limit").
  /// False: Eq. 16 as derived, which can leave a limit when the grasp comes close to it. The margin
  /// is checked (validate()) only while the clamp is on.
  bool rigidization_clamp = true;
  double rigidization_clamp_margin = 0.5 * 3.14159265358979323846 / 180.0;
  CameraConfig camera;
  GraspCriteria grasp;
  control::TargetEkfConfig ekf;  ///< principal_inertia: the controller's Target model
  control::VisualServoConfig servo;
  control::CartesianImpedanceConfig impedance;
  control::JointPdPlusConfig pd;
  /// The controllers' models (what the chaser believes); empty name = the plant's (exact models).
  dynamics::Model controller_chaser;
  dynamics::TargetModel controller_target;
  Refinement refine;  ///< off unless refine.run is set
};

/// One row of the record (every 1 / record_rate_hz).
struct RecordRow {
  double t = 0.0;
  int phase = 0;  ///< 0 observation, 1 approach, 2 tracking, 3 rigidization
  Eigen::VectorXd q, q_ref, qd, tau;
  dynamics::SE3 H_IE, H_IG_true, H_IG_est;
  Eigen::Vector3d omega_true = Eigen::Vector3d::Zero(), omega_est = Eigen::Vector3d::Zero();
  double vision_position_error = std::nan("");  ///< |p_meas - p_true| of the latest delivered frame (m)
  double ekf_position_error = 0.0;              ///< |p_est - p_true| of G (m)
  double chi2 = std::nan("");                   ///< d^2 of the latest delivered frame
  double ee_error_position = 0.0;               ///< |H_IE - H_e,des| position (m)
  double ee_error_angle = 0.0;                  ///< rad
};

struct Event {
  double t = 0.0;
  std::string kind, detail;
};

/// The first step at which a joint of the plant left its URDF limits (failure `joint_limit`).
struct JointLimitBreach {
  int joint = 0;            ///< 1-based; 0 = no breach
  int phase = 0;            ///< as RecordRow::phase: 1 approach (servo), 2 tracking, 3 rigidization (PD+)
  double t = 0.0;           ///< maneuver time (s)
  double q = 0.0;           ///< the plant's joint position (rad)
  double limit = 0.0;       ///< the URDF limit it crossed (rad)
  double excess = 0.0;      ///< |q - limit| (rad), > 0
  double q_ref = 0.0;       ///< the phase's joint reference at t (rad): the entry's q_ref or Eq. 16's q_r
  double ref_margin = 0.0;  ///< distance of q_ref from that limit (rad; negative: the reference is beyond it)
};

/// The smallest distance of a joint from its URDF limits over a phase (rad; negative = beyond).
struct JointLimitMargin {
  int joint = 0;  ///< 1-based; 0 = phase not reached
  double margin = 0.0;
  double t = 0.0;
};

struct RunOutcome {
  bool success = false;
  std::string failure;  ///< empty on success: "lookup", "grasp_position", "grasp_angle", ..., "joint_limit",
                        ///< "joint_rate", "not_at_rest"
  /// The failure event's text for people (the reason, the figures, and the torque-clipping note);
  /// empty on success. The structured fields below carry the same figures as data.
  std::string failure_detail;
  JointLimitBreach limit_breach;  ///< set when failure == "joint_limit"
  /// Closest approach to the URDF limits per phase (index 0 approach, 1 tracking, 2 rigidization).
  JointLimitMargin limit_margin[3];
  Eigen::Vector3d key_estimate = Eigen::Vector3d::Zero();  ///< EKF's omega_T at t = 0 (rad/s)
  Eigen::Vector3d key_true = Eigen::Vector3d::Zero();
  Eigen::VectorXd key_selected;
  /// Distance of key_selected from the key looked up: key_estimate, or key_estimate scaled onto the
  /// tumble-rate limit (ClosedLoopConfig::limit_tolerance); from key_estimate for a refined entry.
  double key_distance = 0.0;
  /// With ClosedLoopConfig::refine: "refined" (the refined entry was flown) or "fallback: <why>"
  /// (the lookup at t = 0 was); empty without refinement.
  std::string refine;
  double grasp_position_error = 0.0, grasp_angle_error = 0.0;                ///< m, rad at t_f2
  double grasp_relative_speed = 0.0, grasp_relative_rate = 0.0;              ///< m/s, rad/s
  double max_tracking_position_error = 0.0, max_tracking_angle_error = 0.0;  ///< last 1 s of tracking
  double final_joint_rate = 0.0;                                             ///< max |qd| at the end (rad/s)
  double max_torque_ratio = 0.0;                                             ///< max |tau_i| / tau_max_i over the run
  /// max |qd_i| / qd_max_i (the URDF velocity limits) over the run; beyond 1 the run fails
  /// (`joint_rate`: a real arm's drives stop there).
  double max_joint_rate_ratio = 0.0;
  /// Control steps in which a controller clipped its torques to the effort limits (the first is an
  /// event "torque_saturation"; a failing run names it in its failure detail).
  long torque_saturated_steps = 0;
  long frames = 0, applied = 0, rejected_outliers = 0, dropped = 0;
  long ekf_reinitializations = 0;  ///< restarts of the EKF after it lost the track (TargetEkf)
};

struct RunRecord {
  std::vector<RecordRow> rows;
  std::vector<Event> events;
  RunOutcome outcome;
};

/// Throws Error naming the field when `config` cannot run on `scene`: q0's size, rates and times out
/// of range, a negative lookup tolerance, a rigidization clamp margin beyond half of a joint's range.
/// run_closed_loop() and run_monte_carlo() call it first.
void validate(const Scene& scene, const ClosedLoopConfig& config);

/// Runs one maneuver. Throws Error if the scene's frames do not exist or sizes disagree.
RunRecord run_closed_loop(const Scene& scene, const synthesizer::Table& table, const ClosedLoopConfig& config);

/// Writes the record: `dir/record.csv` (one row per RecordRow) and `dir/summary.json` (outcome,
/// events, configuration figures). Throws Error(IO) on failure.
void write_record(const RunRecord& record, const ClosedLoopConfig& config, const std::string& dir);

/// JSON of a breach (`null` when joint == 0) and of the per-phase margins, as summary.json and
/// monte_carlo.json write them.
std::string limit_breach_json(const JointLimitBreach& breach);
std::string limit_margins_json(const RunOutcome& outcome);

/// The Target state `t` seconds before `s` (torque-free motion backwards: propagate (R, -w) and
/// negate the rate back; the CoM moves linearly).
dynamics::TargetState propagate_target_backwards(const dynamics::TargetModel& target, const dynamics::TargetState& s,
                                                 double t);

}  // namespace tumblegrasp::simulation
