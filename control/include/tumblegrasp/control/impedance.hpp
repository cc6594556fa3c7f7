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
///   F = K e + D e_dot
///   tau = J_g^T F + M_hat qdd_ff + h_tilde + (1 - J_g^T J_g*^T) Gamma,
///   Gamma = -K_PN (q - q_ref) - K_DN (qd - qd_ref)
/// with J_g* the dynamically consistent pseudo-inverse (dynamics::dynamically_consistent_pinv).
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
  double dt = 1e-3;                                 ///< control period (s), > 0
  dynamics::SE3 H_IG;                               ///< estimated grasp frame in I
  Vector6d twist_G = Vector6d::Zero();              ///< its twist [v; w] in I (m/s, rad/s)
  synthesizer::ReferenceSample reference;           ///< the entry's H_ge,ref, xdot_ge,ref at t
  dynamics::SE3 H_IE;                               ///< measured EE pose (for the reset)
  bool new_sample = false;                          ///< a camera sample was applied since the last call
};

struct VisualServoOutput {
  dynamics::SE3 H_desired;                      ///< H_e,des in I
  Vector6d twist_feedforward = Vector6d::Zero();  ///< v_ff, in I
  dynamics::SE3 H_virtual;                      ///< H_ev after this step: the impedance's set point
  Vector6d twist_virtual = Vector6d::Zero();    ///< xdot_ev, in I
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
  double nullspace_damping = 0.5;    ///< K_DN (N m s/rad), >= 0
  Eigen::VectorXd tau_max;           ///< per joint (N m); empty = the model's tau_max
};

struct CartesianImpedanceInput {
  MeasuredState state;                       ///< measured base pose, joints, momentum
  dynamics::SE3 H_desired;                   ///< set point (the servo's H_ev), in I
  Vector6d twist_desired = Vector6d::Zero(); ///< its twist (the servo's xdot_ev), in I
  Eigen::VectorXd q_ref, qd_ref;             ///< joint reference of the entry (null space), rad, rad/s
  Eigen::VectorXd qdd_ff;                    ///< joint acceleration feed-forward (rad/s^2)
};
CartesianImpedanceInput make_impedance_input(int num_joints);

struct CartesianImpedanceOutput {
  Eigen::VectorXd tau;                     ///< N m
  Vector6d pose_error = Vector6d::Zero();  ///< e (m, rad), in I
  Vector6d ee_twist = Vector6d::Zero();    ///< measured xdot_e (m/s, rad/s), in I
  dynamics::SE3 H_IE;                      ///< measured EE pose
  bool saturated = false;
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
  dynamics::Data data_;
  Eigen::VectorXd nu_, h_, gamma_, tmp_;
};

}  // namespace tumblegrasp::control
