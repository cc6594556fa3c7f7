#pragma once
/// \file
/// Joint-space PD+ for the rigidization phase (paper Sec. II-E, Eq. 31; Paden and Panja 1988):
///   tau = M_hat(q) qdd_r + h_tilde(q, qd, L) + K_p (q_r - q) + K_d (qd_r - qd)
/// on the compound model (the chaser with the grasped Target attached, dynamics::attach_payload),
/// with (q_r, qd_r, qdd_r) the Eq. 16 reference of synthesizer::RigidizationSynthesizer.
///
/// Gains: constant positive-definite matrices, by default shaped by the inertia at the grasp (see
/// JointPdPlusConfig).
///
/// Reading (docs/control.md): the printed law multiplies the Coriolis matrix by qd_r; the
/// dynamics component gives C(q, nu) nu (RNEA), not the matrix, so the velocity-dependent term is
/// evaluated at the measured velocity (h_tilde of free_floating.hpp). With exact models the closed
/// loop is M_hat e_dd + K_d e_d + K_p e = 0 (e = q_r - q), which decays for positive gains; the two
/// laws coincide on the reference (e_d = 0).
///
/// Real time: construction allocates; update() is noexcept, allocation-free, and returns a Result.
#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "tumblegrasp/control/free_floating.hpp"
#include "tumblegrasp/control/result.hpp"
#include "tumblegrasp/dynamics/model.hpp"

namespace tumblegrasp::control {

enum class GainShaping {
  /// K_p = w^2 M_hat(q), K_d = 2 zeta w M_hat(q) at the current configuration, every step (default).
  Continuous,
  /// The same matrices frozen at set_gains() (constant positive-definite gains, as PD+ assumes).
  FixedAtStart,
  /// The diagonal kp, kd of the config (the paper's form).
  Diagonal,
};

struct JointPdPlusConfig {
  /// Why shaped gains: the compound's M_hat spans 0.045 to 378 kg m^2 at the default grasp (the
  /// arm's internal motion under a held Target is light, the Target's rotation heavy), so no
  /// diagonal gain gives both a useful bandwidth and stays stable at 1 kHz (K_d h / lambda_min < 2
  /// means K_d < 90 N m s/rad). Frozen shaped gains leave a slow mode as the light eigenvectors
  /// turn with q (docs/control.md has the measurement); Continuous gives e_dd + 2 zeta w e_d +
  /// w^2 e = 0 with exact models.
  GainShaping shaping = GainShaping::Continuous;
  double bandwidth = 4.0;      ///< w (rad/s), > 0
  double damping_ratio = 1.0;  ///< zeta, > 0
  Eigen::VectorXd kp;          ///< diagonal stiffness (N m/rad), > 0, for GainShaping::Diagonal
  Eigen::VectorXd kd;          ///< diagonal damping (N m s/rad), > 0, for GainShaping::Diagonal
  /// Torque saturation per joint (N m); empty = the model's tau_max. The output is clipped to it
  /// and `saturated` reports it.
  Eigen::VectorXd tau_max;
};

/// Reference at the current instant, e.g. from RigidizationSynthesizer::evaluate.
struct JointReference {
  Eigen::VectorXd q;    ///< rad
  Eigen::VectorXd qd;   ///< rad/s
  Eigen::VectorXd qdd;  ///< rad/s^2
};
JointReference make_joint_reference(int num_joints);

struct JointPdPlusOutput {
  Eigen::VectorXd tau;     ///< joint torques (N m), n
  Eigen::VectorXd error;   ///< q_r - q (rad), n
  bool saturated = false;  ///< some torque was clipped to tau_max
};

class JointPdPlus {
 public:
  /// `model`: the controller's model (the compound after the grasp); `frame_id`: the EE frame
  /// (checked to be a frame of `model`; the joint-space law itself evaluates no frame). Throws
  /// Error naming the field if a gain vector has the wrong size or a gain is not > 0.
  JointPdPlus(const dynamics::Model& model, int frame_id, const JointPdPlusConfig& config);

  JointPdPlusOutput make_output() const;  ///< sized output (allocates; call at init)
  const dynamics::Model& model() const noexcept { return model_; }

  /// Arms the controller at the start of rigidization (t_f2): for FixedAtStart freezes the gains
  /// from M_hat at `state`, for Diagonal copies kp, kd; Continuous only checks `state`. Ok, ErrorInvalidInput, or
  /// ErrorNumerical (M_hat not positive definite). Allocation-free.
  Result set_gains(const MeasuredState& state) noexcept;
  /// Gains of the last update (n x n, N m/rad and N m s/rad).
  const Eigen::MatrixXd& kp() const noexcept { return kp_; }
  const Eigen::MatrixXd& kd() const noexcept { return kd_; }

  /// One control step. Ok, ErrorNotInitialized (set_gains not called), or ErrorInvalidInput
  /// (sizes, NaN/inf; output untouched).
  Result update(const MeasuredState& state, const JointReference& ref, JointPdPlusOutput& out) noexcept;

 private:
  dynamics::Model model_;
  JointPdPlusConfig config_;
  FreeFloatingTerms terms_;
  Eigen::LLT<Eigen::MatrixXd> M_hat_llt_;  // set_gains' positive-definiteness check
  Eigen::VectorXd tmp_;
  Eigen::MatrixXd kp_, kd_;
  bool gains_set_ = false;
};

}  // namespace tumblegrasp::control
