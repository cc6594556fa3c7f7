#pragma once
/// \file
/// Approach and tracking phases (paper Sec. II-C): a position-based visual servo (Eq. 27) in
/// cascade with a Cartesian PD+ impedance law on the free-floating arm's generalized Jacobian
/// (Eqs. 28-30).
///
/// Visual servo. From the estimated grasp frame (TargetEkf -> grasp_frame_from_estimate) and the
/// entry's reference H_ge,ref(t), xdot_ge,ref(t):
///   H_e,des = H^_IG H_ge,ref            (= (H_e H^_eg) H_ge,ref of the paper)
///   v_ff    = twist of H_e,des in I: w = w_G + R_IG w_ge,  v = v_G + w_G x (R_IG r_ge) + R_IG v_ge
///   xdot_ev = K_1 e_pose(H_e,des, H_ev) + v_ff,   integrated into the virtual frame H_ev
/// with e_pose(H_1, H_2) = [p_1 - p_2; psi(R_1 R_2^T)], psi(R) = (R - R^T)^vee / 2 (the rotation
/// part in I). With VisualServoConfig::reset_on_sample, H_ev is reset to the measured H_e whenever
/// a new camera sample reached the EKF (paper: "initialized as H_e,v(n) = H_e(n)").
///
/// Impedance (PD+ in Cartesian space with the joint-space feed-forward of the entry):
///   e = e_pose(H_ev, H_e), e_dot = xdot_ev - xdot_e  (in I; xdot_e = J [v_b; w_b; qd])
///   F = K sat(e) + D e_dot   (sat: position and angle parts clipped to max_position_error,
///                             max_angle_error; an anti-windup that is inactive on a followed plan)
///   tau = J_g^T F + M_hat qdd_ff + h_tilde + (1 - J_g^T J_g*^T) Gamma,
///   Gamma = -K_PN (q - q_ref) - K_DN (qd - qd_ref) + Gamma_lim
/// with J_g* the dynamically consistent pseudo-inverse (dynamics::dynamically_consistent_pinv).
/// Gamma_lim is a joint-limit repulsion (Khatib 1986/1987's potential-field limit avoidance,
/// projected into the task's null space as in Ott's Cartesian impedance with null-space posture,
/// Ott 2008, Sec. 3.4): for a joint at distance d from a limit, inside the activation distance a,
///   Gamma_lim,i = -+ (k_L (a - d)^2 / a + d_L s max(0, +-qd_i)),   s = (a - d) / a,
/// pushing away from the limit, C1 at d = a, and damping only the motion toward it. In the null
/// space it cannot disturb the Cartesian task (with exact models); it can only use the arm's
/// self-motion (one dimension for 7 joints and a 6-D task), which hardly moves the elbow (joint 4
/// of the iiwa sets the shoulder-wrist distance).
///
/// Limit priority (the task yields; the torque-level counterpart of Flacco et al. 2012's
/// saturation in the null space, and of the joint-limit constraints placed above the task in
/// Sentis and Khatib 2005's prioritized whole-body control): a joint closer than
/// limit_priority_distance to a limit gets a weight w rising smoothly to 1 at limit_hold_distance,
/// and the torque other than h_tilde is
///   tau_task <- (1 - w e_i x^T / x_i) tau_task + w e_i a_i / x_i,   x = M_hat^-1 e_i,
///   a_i = -w_L^2 (q_i - q_hold) - 2 w_L qd_i    (q_hold: limit_hold_distance inside the limit;
///         clipped so that it only brakes or pushes away from the limit),
/// so that joint i accelerates as (1 - w) (what the task asks) + w a_i: the Cartesian task no longer
/// drives the joint into its limit once w = 1 (E gives way there instead of the joint). Several
/// joints in the zone are held together (the set A: tau_A += ((M_hat^-1)_AA)^-1 W (a_A -
/// (M_hat^-1 tau)_A), the single-joint formula above for |A| = 1).
/// The feed-forward M_hat qdd_ff + h_tilde is the free-floating inverse dynamics at the entry's
/// joint acceleration (Eq. 28's Lambda xdd + mu xd mapped to joints): with exact models and the
/// reference met it is exactly the torque the plan needs.
///
/// Real time: noexcept, allocation-free update calls returning a Result.
#include <Eigen/Core>

#include "tumblegrasp/control/free_floating.hpp"
#include "tumblegrasp/control/result.hpp"
#include "tumblegrasp/dynamics/data.hpp"
#include "tumblegrasp/dynamics/model.hpp"
#include "tumblegrasp/synthesizer/sampled_reference.hpp"

namespace tumblegrasp::control {

/// e_pose(H_1, H_2) = [p_1 - p_2; psi(R_1 R_2^T)] (6, in I).
Vector6d pose_error(const dynamics::SE3& H_1, const dynamics::SE3& H_2) noexcept;

struct VisualServoConfig {
  Vector6d gain = Vector6d::Constant(2.0);  ///< K_1 (1/s), > 0, [linear; angular]
  /// Reset H_ev to the measured H_e on every new camera sample (the paper's initialization of the
  /// virtual frame). Off by default: the EKF's output is continuous at the control rate, so the
  /// virtual frame needs no re-anchoring, and the reset discards the impedance's lag every frame
  /// (measured on the planned entry at rest: 0.18 deg approach error with the reset, 0.02 deg
  /// without; docs/control.md).
  bool reset_on_sample = false;
};

struct VisualServoInput {
  double dt = 1e-3;                        ///< control period (s), > 0
  dynamics::SE3 H_IG;                      ///< estimated grasp frame in I
  Vector6d twist_G = Vector6d::Zero();     ///< its twist [v; w] in I (m/s, rad/s)
  synthesizer::ReferenceSample reference;  ///< the entry's H_ge,ref, xdot_ge,ref at t
  dynamics::SE3 H_IE;                      ///< measured EE pose (for the reset)
  bool new_sample = false;                 ///< a camera sample was applied since the last call
};

struct VisualServoOutput {
  dynamics::SE3 H_desired;                        ///< H_e,des in I
  Vector6d twist_feedforward = Vector6d::Zero();  ///< v_ff, in I
  dynamics::SE3 H_virtual;                        ///< H_ev after this step: the impedance's set point
  Vector6d twist_virtual = Vector6d::Zero();      ///< xdot_ev, in I
};

class VisualServo {
 public:
  /// Throws Error for a gain that is not finite and > 0.
  explicit VisualServo(const VisualServoConfig& config);
  /// Starts the virtual frame at `H_IE`.
  void reset(const dynamics::SE3& H_IE) noexcept;
  /// One step: ErrorInvalidInput for NaN or dt <= 0, else Ok. Allocation-free.
  Result update(const VisualServoInput& in, VisualServoOutput& out) noexcept;

 private:
  VisualServoConfig config_;
  dynamics::SE3 H_ev_;
  bool started_ = false;
};

struct CartesianImpedanceConfig {
  /// K (N/m, N m/rad) and D (N s/m, N m s/rad), diagonal, > 0. The defaults suit the default
  /// chaser before the grasp (operational-space inertia about 1-5 kg and 0.01-0.05 kg m^2):
  /// D h / Lambda stays well below 2 at 1 kHz (docs/control.md).
  Vector6d stiffness = (Vector6d() << 500, 500, 500, 100, 100, 100).finished();
  Vector6d damping = (Vector6d() << 60, 60, 60, 3, 3, 3).finished();
  double nullspace_stiffness = 5.0;  ///< K_PN (N m/rad), >= 0
  double nullspace_damping = 5.0;    ///< K_DN (N m s/rad), >= 0 (docs/control.md, "Self-motion damping")
  /// Joint-limit repulsion in the null space (Gamma_lim above); limit_stiffness = 0 switches it off.
  double limit_activation =
      10.0 * 3.14159265358979323846 / 180.0;  ///< a (rad), > 0: distance from a limit where it starts
  double limit_stiffness = 50.0;              ///< k_L (N m/rad), >= 0: the torque at the limit is k_L a
  double limit_damping = 5.0;                 ///< d_L (N m s/rad), >= 0, on the velocity toward the limit, scaled by s
  /// Limit priority (header): starts limit_priority_distance (rad) from a limit, full at
  /// limit_hold_distance (rad, < limit_priority_distance), where it holds the joint with a
  /// critically damped a_i of bandwidth limit_priority_bandwidth (rad/s, > 0).
  /// limit_priority_distance = 0 switches it off.
  double limit_priority_distance = 1.5 * 3.14159265358979323846 / 180.0;
  double limit_hold_distance = 0.5 * 3.14159265358979323846 / 180.0;
  double limit_priority_bandwidth = 10.0;
  /// The distance used by the limit priority is d - lookahead max(0, velocity toward the limit):
  /// a joint running at the limit starts braking earlier (s, >= 0).
  double limit_priority_lookahead = 0.1;
  /// Anti-windup of the spring: the pose error e is clipped to these norms (m, rad; > 0) before
  /// F = K e + D e_dot. While the task yields at a limit, the servo's set point runs on; an
  /// unclipped spring would snap E back when the joint leaves the limit.
  double max_position_error = 0.03;
  double max_angle_error = 3.0 * 3.14159265358979323846 / 180.0;
  Eigen::VectorXd q_min, q_max;  ///< limits (rad); empty = the model's q_min, q_max
  Eigen::VectorXd tau_max;       ///< per joint (N m); empty = the model's tau_max
};

struct CartesianImpedanceInput {
  MeasuredState state;                        ///< measured base pose, joints, momentum
  dynamics::SE3 H_desired;                    ///< set point (the servo's H_ev), in I
  Vector6d twist_desired = Vector6d::Zero();  ///< its twist (the servo's xdot_ev), in I
  Eigen::VectorXd q_ref, qd_ref;              ///< joint reference of the entry (null space), rad, rad/s
  Eigen::VectorXd qdd_ff;                     ///< joint acceleration feed-forward (rad/s^2)
};
CartesianImpedanceInput make_impedance_input(int num_joints);

struct CartesianImpedanceOutput {
  Eigen::VectorXd tau;                     ///< N m
  Vector6d pose_error = Vector6d::Zero();  ///< e (m, rad), in I
  Vector6d ee_twist = Vector6d::Zero();    ///< measured xdot_e (m/s, rad/s), in I
  dynamics::SE3 H_IE;                      ///< measured EE pose
  bool saturated = false;
  int limits_active = 0;  ///< joints inside the limit repulsion's activation distance
  int limits_held = 0;    ///< joints inside limit_priority_distance (the task yields there)
};

class CartesianImpedance {
 public:
  /// Throws Error naming the field for non-positive gains or a wrong tau_max size.
  CartesianImpedance(const dynamics::Model& model, int ee_frame, const CartesianImpedanceConfig& config);
  CartesianImpedanceOutput make_output() const;
  /// One step: Ok, ErrorInvalidInput (sizes, NaN), ErrorNumerical (J_g rank-deficient).
  Result update(const CartesianImpedanceInput& in, CartesianImpedanceOutput& out) noexcept;
  const dynamics::Model& model() const noexcept { return model_; }

 private:
  dynamics::Model model_;
  int ee_frame_;
  CartesianImpedanceConfig config_;
  FreeFloatingTerms terms_;
  // dynamically_consistent_pinv's workspace: its M_hat and J_g (in I) are copied from terms_, it
  // adds M_hat_llt, J_g_pinv and Lambda (the core does not compute them).
  dynamics::Data data_;
  Eigen::VectorXd gamma_, tmp_;
  Eigen::MatrixXd X_, B_;  // limit priority: M_hat^-1 columns of the held joints, their block
  Eigen::VectorXd rhs_, weight_, accel_;
  Eigen::VectorXi active_;
};

}  // namespace tumblegrasp::control
