#pragma once
/// \file
/// The closed-loop simulation's plant: the free-floating chaser (joint torques as input, zero
/// gravity, no external wrench on the base) and the Target (torque-free rigid body), integrated
/// together with a fixed-step classical RK4; at the grasp the Target becomes rigidly attached to
/// the end-effector where it actually is (dynamics::attach_payload) and the compound keeps the
/// total momentum.
///
/// State before the grasp (all in I): the base pose (position p_b of B's origin, attitude as a unit
/// quaternion, renormalized after every step), the joint positions q, the generalized velocity
/// nu = [v_b; w_b; qd] (dynamics/model.hpp), and the Target's attitude quaternion (body rate
/// omega_T in T), CoM position and CoM velocity. After the grasp only the compound's state remains;
/// the Target's pose and twist follow from the compound's frame "target/T".
///
/// Grasp (paper Sec. III, Eq. 33, "no impact"): the joint rates are kept and the base twist is the
/// one that gives the compound the total momentum [p; L] the chaser and the Target had just before
/// (dynamics::base_twist_from_momentum on the attached model). The Target's own velocity is then
/// replaced by the velocity of the point it is attached to; the difference is the relative motion
/// the capture envelope of the grasp check bounds.
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "tumblegrasp/dynamics/dynamics.hpp"

namespace tumblegrasp::simulation {

using Vector6d = Eigen::Matrix<double, 6, 1>;

class Plant {
 public:
  /// `chaser`: the free-floating chaser model; `ee_frame`: index of frame E in it; `target`: the
  /// Target model (its frames are placements in T). Throws Error if `ee_frame` is out of range.
  Plant(const dynamics::Model& chaser, int ee_frame, const dynamics::TargetModel& target);

  /// Sets the initial state: base pose `H_IB`, joint positions `q` (rad) and rates `qd` (rad/s);
  /// the base twist is the one of zero total chaser momentum (Eq. 32 with L = 0); the Target in
  /// `target` (dynamics::TargetState). Time and work are reset to 0, the Target is released.
  void reset(const dynamics::SE3& H_IB, const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
             const dynamics::TargetState& target);

  /// Advances by `h` seconds (one RK4 step) with the joint torques `tau` (N m, n_joints) held
  /// constant over the step. Allocation-free.
  void step(double h, const Eigen::VectorXd& tau);

  /// Attaches the Target rigidly to E at the current relative pose, keeping the total momentum.
  /// Throws Error if already grasped. Allocates (builds the compound model).
  void grasp();

  bool grasped() const noexcept { return grasped_; }
  double time() const noexcept { return t_; }
  /// Work done by the joint torques since reset (J): the integral of tau^T qd, integrated with the
  /// state (so it is as accurate as the state).
  double work() const noexcept { return work_; }

  const dynamics::Model& model() const noexcept { return grasped_ ? compound_ : chaser_; }
  int ee_frame() const noexcept { return ee_frame_; }
  const dynamics::TargetModel& target_model() const noexcept { return target_; }

  dynamics::SE3 base_pose() const;                                 ///< H_IB
  const Eigen::VectorXd& q() const noexcept { return q_; }         ///< rad
  const Eigen::VectorXd& nu() const noexcept { return nu_; }       ///< [v_b; w_b; qd] in I
  Eigen::VectorXd qd() const { return nu_.tail(nu_.size() - 6); }  ///< rad/s
  /// H_IE, the end-effector pose, and its twist [v; w] in I.
  void ee_motion(dynamics::SE3& H_IE, Vector6d& twist_I);
  /// The Target's state (before the grasp its own, after it that of the compound's frame T).
  dynamics::TargetState target_state();
  /// Pose of frame `frame_id` of the Target (TargetModel::frame_id) in I and its twist in I.
  void target_frame_motion(int frame_id, dynamics::SE3& H_I_frame, Vector6d& twist_I);

  /// Total momentum of chaser + Target, [p (kg m/s); L about I's origin (kg m^2/s)], in I.
  Vector6d total_momentum();
  /// Total kinetic energy (J) of chaser + Target.
  double kinetic_energy();
  /// Momentum of the chaser (or compound) alone as dynamics::momentum gives it: [p; L about B's
  /// origin] in I, the L of Eq. 32.
  Vector6d chaser_momentum();

 private:
  struct State {
    Eigen::Vector3d p_b;
    Eigen::Vector4d quat_b;  // [w x y z]
    Eigen::VectorXd q;
    Eigen::VectorXd nu;
    double work = 0.0;
    Eigen::Vector4d quat_t;  // Target attitude [w x y z] (before the grasp)
    Eigen::Vector3d omega_t, c_t, v_t;
  };
  void derivative(const State& x, const Eigen::VectorXd& tau, State& dx);
  void axpy(const State& x, double a, const State& dx, State& out) const;
  void kinematics(const State& x);

  dynamics::Model chaser_;
  dynamics::Model compound_;
  int ee_frame_;
  dynamics::TargetModel target_;
  int compound_target_frame_ = -1;
  bool grasped_ = false;
  dynamics::Data data_chaser_;
  dynamics::Data data_compound_;  // re-created at the grasp
  double t_ = 0.0, work_ = 0.0;
  Eigen::VectorXd q_, nu_, gen_force_;
  Eigen::Vector3d p_b_;
  Eigen::Vector4d quat_b_;
  dynamics::TargetState target_state_;
  State x_, k1_, k2_, k3_, k4_, tmp_;
  dynamics::Data& data() noexcept { return grasped_ ? data_compound_ : data_chaser_; }
};

}  // namespace tumblegrasp::simulation
