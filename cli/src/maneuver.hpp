#pragma once
// Replays a stored entry through the dynamics to get the poses of the base, the end-effector, the
// Target and the grasp frame over all three phases (for `db export --format json|csv`).
//
// - Target: torque-free motion (dynamics::propagate_target) from the scenario's initial pose and
//   CoM velocity with the entry's key as the body angular velocity omega_T at t = 0.
// - Joints: the approach/tracking references q_ref, qd_ref on [0, t_f2], then the planned
//   rigidization spline (q_start, qd_start, parameters) on [t_f2, t_f2 + t_f3].
// - Base: momentum conservation. Before the grasp the total momentum is zero; at t_f2 the Target
//   is attached rigidly to E where it is (dynamics::attach_payload) and the compound keeps the
//   sum of the momenta (Eq. 32, no impact). The base twist follows from the momentum (the
//   dynamics' evaluation core, dynamics::free_floating_velocity); the attitude is integrated with
//   RKMK4 on SO(3) (so3::rkmk4_step, step <= max_step); the position follows from the system CoM,
//   which is fixed in I before the grasp and moves with constant velocity P / M after it.
// - EE twist: the core's frame motion (dynamics::free_floating_frame) at that base twist.
// - Camera: planner::camera_view of T's CoM from E (Eqs. 8-10); after the grasp T's CoM moves with E.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "tumblegrasp/dynamics/spatial.hpp"
#include "tumblegrasp/planner/camera.hpp"
#include "tumblegrasp/planner/scenario.hpp"
#include "tumblegrasp/synthesizer/entry.hpp"

namespace tumblegrasp::cli {

enum class Phase { Approach = 0, Tracking = 1, Rigidization = 2 };
const char* to_string(Phase p);

struct ManeuverSample {
  double t = 0.0;  ///< maneuver time (s)
  Phase phase = Phase::Approach;
  Eigen::VectorXd q, qd;             ///< rad, rad/s
  dynamics::SE3 base, ee, target, grasp;  ///< H_IB, H_IE, H_IT, H_IG
  Eigen::Matrix<double, 6, 1> base_twist = Eigen::Matrix<double, 6, 1>::Zero();  ///< [v_B; w_B] in I (m/s, rad/s)
  Eigen::Matrix<double, 6, 1> ee_twist = Eigen::Matrix<double, 6, 1>::Zero();    ///< [v_E; w_E] in I (m/s, rad/s)
  Eigen::Vector3d target_com_velocity = Eigen::Vector3d::Zero();                 ///< T's CoM velocity in I (m/s)
  planner::CameraView<double> camera{};  ///< pitch of R_TE (rad), depth (m), pixel velocities (1/s)
};

/// Samples at t = k / rate_hz for k = 0, 1, ... up to t_f2 + t_f3, plus the end time itself.
/// Throws Error(Data) if the entry is not usable or its key is not the default 3-D body rate,
/// Error(Usage) for rate_hz <= 0.
std::vector<ManeuverSample> replay_maneuver(const planner::Scenario& scenario, const planner::ScenarioModels& models,
                                            const synthesizer::Entry& entry, double rate_hz,
                                            double max_step = 2e-3);

}  // namespace tumblegrasp::cli
