#pragma once
/// \file
/// The Target as a torque-free rigid body: Euler's equations, attitude propagation, and the pose
/// and twist of its frames (e.g. the grasp frame G) at any time from an initial tumble state.
///
/// Frame T is at the Target's centre of mass with axes along its principal axes. The tumble state
/// is the body angular velocity `omega_T` (expressed in T, rad/s), the attitude, and the CoM motion.

#include <string>
#include <vector>

#include "tumblegrasp/dynamics/model.hpp"

namespace tumblegrasp::dynamics {

struct TargetModel {
  std::string name;
  double mass = 0.0;                                            ///< kg
  Eigen::Vector3d principal_inertia = Eigen::Vector3d::Zero();  ///< Ix, Iy, Iz about the CoM (kg m^2)
  std::vector<Frame> frames;  ///< frames fixed in T (body index 0), placements H_T(frame)
  /// The URDF's `<collision>` elements, placements in T (body 0).
  std::vector<CollisionGeometry> collisions;

  /// Index of a frame by name; throws `Error` listing the frames it has.
  int frame_id(const std::string& frame_name) const;
  /// The Target as a payload for attach_payload (CoM at T's origin, diagonal inertia).
  BodyInertia body() const;
};

/// Builds a TargetModel from a loaded URDF model: the Target must be one rigid body (fixed joints
/// only) whose frame (the URDF root link) is at its CoM with principal axes, i.e. the merged
/// inertia has zero CoM offset and a diagonal tensor. Throws `Error` naming `source` otherwise.
TargetModel target_from_model(const Model& model, const std::string& source);

/// Loads a Target URDF file (see target_from_model).
TargetModel load_target_urdf(const std::string& path);

/// State of the Target at one instant.
struct TargetState {
  SE3 H_IT;                                           ///< pose of T in I
  Eigen::Vector3d omega_T = Eigen::Vector3d::Zero();  ///< angular velocity in T (rad/s)
  Eigen::Vector3d v_com = Eigen::Vector3d::Zero();    ///< CoM velocity in I (m/s)
};

/// Euler's equations for a torque-free body: d(omega_T)/dt = I^-1 (-(omega_T x I omega_T)).
Eigen::Vector3d euler_rhs(const Eigen::Vector3d& principal_inertia, const Eigen::Vector3d& omega_T);

/// The scaled parameters of Eq. 20: p = ((Iy-Iz)/Ix, (Iz-Ix)/Iy, (Ix-Iy)/Iz), so that
/// d(omega)/dt = [p_x w_y w_z; p_y w_x w_z; p_z w_x w_y].
Eigen::Vector3d scaled_euler_parameters(const Eigen::Vector3d& principal_inertia);

/// Eq. 20's right-hand side from the scaled parameters `p`.
Eigen::Vector3d scaled_euler_rhs(const Eigen::Vector3d& p, const Eigen::Vector3d& omega_T);

/// Propagates the Target from `initial` by `t` seconds (t >= 0): classical RK4 on (attitude
/// quaternion, omega_T) with steps of at most `max_step` s, translation in closed form (constant
/// CoM velocity; orbital relative motion is neglected over the < 30 s maneuver, paper Ass. 1).
TargetState propagate_target(const TargetModel& target, const TargetState& initial, double t, double max_step = 2e-3);

/// Pose of frame `frame_id` in I and its twist [v of its origin; w], both in I, for a state.
void target_frame_motion(const TargetModel& target, const TargetState& state, int frame_id, SE3& H_I_frame,
                         Eigen::Matrix<double, 6, 1>& twist_I);

/// Angular momentum of the Target about its CoM, in I (kg m^2/s).
Eigen::Vector3d target_angular_momentum(const TargetModel& target, const TargetState& state);

/// Rotational kinetic energy (J).
double target_rotational_energy(const TargetModel& target, const TargetState& state);

}  // namespace tumblegrasp::dynamics
