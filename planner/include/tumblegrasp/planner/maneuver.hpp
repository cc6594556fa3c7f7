#pragma once
/// \file
/// Replays a stored entry through the dynamics to get the poses of the base, the end-effector, the
/// Target and the grasp frame over all three phases (`db export --format json|csv`, the Python
/// module's Entry.sample, the 3D replay).
///
/// - Target: torque-free motion (dynamics::propagate_target) from the scenario's initial pose and
///   CoM velocity with the entry's key as the body angular velocity omega_T at t = 0.
/// - Joints: the approach/tracking references q_ref, qd_ref on [0, t_f2], then the planned
///   rigidization spline (q_start, qd_start, parameters) on [t_f2, t_f2 + t_f3].
/// - Base: momentum conservation. Before the grasp the total momentum is zero; at t_f2 the Target
///   is attached rigidly to E where it is (dynamics::attach_payload) and the compound keeps the
///   sum of the momenta (Eq. 32, no impact). The base twist follows from the momentum (the
///   dynamics' evaluation core, dynamics::free_floating_velocity); the attitude is integrated with
///   RKMK4 on SO(3) (so3::rkmk4_step, step <= max_step); the position follows from the system CoM,
///   which is fixed in I before the grasp and moves with constant velocity P / M after it.
/// - EE twist: the core's frame motion (dynamics::free_floating_frame) at that base twist.
/// - Camera: planner::camera_view of T's CoM from E (Eqs. 8-10); after the grasp T's CoM moves with E.
///
/// Frames: every pose is H_I(body) (position in m and orientation of the body in I); every twist
/// is [v of the frame's origin; w] in I (m/s, rad/s). Times are maneuver time (s from the start
/// of the approach). Phase of time t: approach for t < t_f1, tracking for t_f1 <= t <= t_f2,
/// rigidization after t_f2.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "tumblegrasp/dynamics/spatial.hpp"
#include "tumblegrasp/planner/camera.hpp"
#include "tumblegrasp/planner/scenario.hpp"
#include "tumblegrasp/synthesizer/bspline.hpp"
#include "tumblegrasp/synthesizer/entry.hpp"
#include "tumblegrasp/synthesizer/sampled_reference.hpp"

namespace tumblegrasp::planner {

enum class ManeuverPhase { Approach = 0, Tracking = 1, Rigidization = 2 };
/// "approach", "tracking", "rigidization".
const char* to_string(ManeuverPhase p);

struct ManeuverSample {
  double t = 0.0;  ///< maneuver time (s)
  ManeuverPhase phase = ManeuverPhase::Approach;
  Eigen::VectorXd q, qd;                                                         ///< rad, rad/s (n_joints)
  dynamics::SE3 base, ee, target, grasp;                                         ///< H_IB, H_IE, H_IT, H_IG
  Eigen::Matrix<double, 6, 1> base_twist = Eigen::Matrix<double, 6, 1>::Zero();  ///< [v_B; w_B] in I (m/s, rad/s)
  Eigen::Matrix<double, 6, 1> ee_twist = Eigen::Matrix<double, 6, 1>::Zero();    ///< [v_E; w_E] in I (m/s, rad/s)
  Eigen::Vector3d target_com_velocity = Eigen::Vector3d::Zero();                 ///< T's CoM velocity in I (m/s)
  Eigen::Vector3d target_angular_velocity = Eigen::Vector3d::Zero();             ///< w_T in I (rad/s)
  CameraView<double> camera{};  ///< pitch of R_TE (rad), depth (m), pixel velocities (1/s)
};

/// Samples at t = k / rate_hz for k = 0, 1, ... up to t_f2 + t_f3, plus the end time itself.
/// Throws Error(Data) if the entry is not usable, its key is not the default 3-D body rate or its
/// joint count is not the chaser's, Error(Usage) for rate_hz <= 0 or not finite.
std::vector<ManeuverSample> replay_maneuver(const Scenario& scenario, const ScenarioModels& models,
                                            const synthesizer::Entry& entry, double rate_hz, double max_step = 2e-3);

/// The replay of one entry kept for sampling at any time: the constructor replays the maneuver
/// once on a grid of `step` seconds per phase (each phase's grid includes both of its ends, so
/// the velocity step at t_f1 and the grasp at t_f2 are not smoothed over), and sample() returns
/// the joints exactly (the entry's references and rigidization spline) and the poses and twists
/// of the base, E and T interpolated between the grid's samples with the synthesizer's C1 scheme
/// (synthesizer::SampledReference's: cubic Hermite in position and in the rotation vector); G is T's
/// pose composed with the grasp frame's placement. At a grid time the result is the replay's
/// sample there. Construction allocates and costs one replay (not real-time); sample() does not
/// allocate once `out` is sized (make_sample()). Throws as replay_maneuver, and Error(Usage) for
/// a step that is not finite and > 0.
class ManeuverTrajectory {
 public:
  ManeuverTrajectory(const Scenario& scenario, const ScenarioModels& models, const synthesizer::Entry& entry,
                     double step = 0.01, double max_step = 2e-3);

  double t_end() const noexcept { return t_end_; }  ///< t_f2 + t_f3 (s)
  const synthesizer::PhaseTimes& phases() const noexcept { return phases_; }
  int num_joints() const noexcept { return entry_.num_joints(); }
  ManeuverSample make_sample() const;  ///< q, qd sized (allocates)
  /// Scratch of sample(): a reference sample with the entry's joint count (allocates).
  synthesizer::ReferenceSample make_scratch() const;
  /// The maneuver at time t in [0, t_end()] (phase as in the file comment) into `out` (from
  /// make_sample()), using `scratch` (from make_scratch()). Returns false (out unchanged) for t
  /// outside that interval or NaN. Thread-safe for distinct out/scratch.
  bool sample(double t, ManeuverSample& out, synthesizer::ReferenceSample& scratch) const;

 private:
  // One body's pose on a phase's grid: per sample position, velocity, orientation and angular
  // velocity (in I); per segment the rotation vector to the next sample and its rate there
  // (the synthesizer's Hermite data, computed once).
  struct PoseTrack {
    Eigen::Matrix3Xd p, v, w, phi1, phid1;
    std::vector<Eigen::Quaterniond> q;
  };
  struct PhaseGrid {
    Eigen::VectorXd t;
    PoseTrack body[3];  // base, E, T
  };

  synthesizer::Entry entry_;
  synthesizer::PhaseTimes phases_;
  double t_end_ = 0.0;
  dynamics::SE3 H_TG_;
  PhaseGrid grid_[3];
  std::vector<synthesizer::JointSpline> rigidization_;  // one spline on [0, t_f3]
};

}  // namespace tumblegrasp::planner
