#pragma once
/// \file
/// Extended Kalman filter of the Target's motion (paper Sec. II-B, Eqs. 17-24), in the reading of
/// DESIGN.md "Controller and simulation notes":
///
/// - State in I: the pose of T (CoM position r and attitude R_IT as a nominal unit quaternion),
///   the body angular velocity omega_T (in T) and the CoM velocity v (in I). The filter's error
///   state (12) is x = [a; dr; domega; dv]: a the attitude error as the paper's scaled MRP
///   a_p = 4 theta_v / (1 + theta_0) of the body-frame error quaternion dq (R_IT = R_hat Exp(a) to
///   first order: a is the rotation vector for small errors), dr and dv in I, domega in T.
/// - Prediction: the torque-free body with the known principal inertia (Eq. 17: Euler's equations,
///   Eq. 20's form) integrated by RK4 on the nominal state; translation at constant velocity
///   (Ass. 1: Clohessy-Wiltshire neglected). Covariance: P <- Phi P Phi^T + Q_d with Phi = I + A h
///   + (A h)^2 / 2 and A the Jacobian of the error dynamics (Eqs. 21-22):
///     a_dot = -[omega]x a + domega,   dr_dot = dv,   domega_dot = J_euler(omega) domega,  dv_dot = 0,
///   with white angular and linear acceleration noise of the stated densities.
/// - Measurement (Eqs. 23-24): the pose of T in I, y = [r; a(R_hat^T R_meas)], H = [[0 I 0 0];
///   [I 0 0 0]], with the covariance the caller gives per measurement (target_pose_from_camera()
///   maps the camera's H_EG noise to it).
/// - Outliers: the innovation's squared Mahalanobis distance d^2 = nu^T S^-1 nu against the
///   chi-square quantile with 6 degrees of freedom at `gate_probability` (0.999: 22.46). A
///   rejected measurement is counted and not applied.
/// - Divergence: a filter that rejects every measurement is not seeing outliers but has lost the
///   track (it started from an outlier, or a wrong velocity carried it away; then every clean
///   frame fails the gate for good). After `reinitialize_after` rejections in a row it restarts
///   from the latest measurement: the pose from it, the rates kept, the covariance as
///   initialize_from() sets it. With independent outliers of probability p per frame a healthy
///   filter sees n in a row with probability p^n (10 at 2%: 1e-17).
/// - Delays: a measurement carries its capture time. The filter keeps its posterior at the last
///   applied capture time (the "base") and the output state at the control clock. update()
///   predicts the base to the capture time, applies the measurement there, and re-predicts the
///   output from it to the current output time. Because the Target's prediction does not depend on
///   the chaser, no history of inputs is needed. Capture times before the base are stale.
/// - Output at control rate: predict(t) advances the output state (mean and covariance) to t; in
///   a dropout it keeps predicting.
///
/// Real time: construction allocates nothing beyond the object; every call is noexcept, returns a
/// Result and allocates nothing (all matrices are fixed-size).
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "tumblegrasp/control/result.hpp"
#include "tumblegrasp/dynamics/spatial.hpp"

namespace tumblegrasp::control {

using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix12d = Eigen::Matrix<double, 12, 12>;
using Vector12d = Eigen::Matrix<double, 12, 1>;

struct TargetEkfConfig {
  Eigen::Vector3d principal_inertia = Eigen::Vector3d::Ones();  ///< Ix, Iy, Iz (kg m^2; only ratios matter)
  /// Power spectral density of the white angular acceleration driving omega_T ((rad/s^2)^2/Hz):
  /// model error of the torque-free prediction (inertia error, unmodelled torques).
  double angular_acceleration_psd = 1e-10;
  /// Same for the CoM's linear acceleration ((m/s^2)^2/Hz): orbital relative motion, thruster-free.
  double linear_acceleration_psd = 1e-10;
  double gate_probability = 0.999;  ///< chi-square gate (6 DOF), in (0, 1)
  double max_step = 5e-3;           ///< largest prediction substep (s)
  /// Consecutive gate rejections after which the filter restarts (file comment); 0 = never.
  int reinitialize_after = 10;
  /// Standard deviations of the state initialize_from() and a restart start with: the pose's are
  /// added in quadrature to the measurement's, the rates' are the whole uncertainty.
  double initial_angle_sigma = 0.01;                                  ///< rad
  double initial_position_sigma = 0.01;                               ///< m
  double initial_omega_sigma = 3.0 * 3.14159265358979323846 / 180.0;  ///< rad/s
  double initial_velocity_sigma = 0.01;                               ///< m/s
};

/// A pose of T in I with its capture time and covariance.
struct TargetPoseMeasurement {
  double t_capture = 0.0;                                         ///< s (control clock)
  Eigen::Vector3d position = Eigen::Vector3d::Zero();             ///< T's CoM in I (m)
  Eigen::Vector4d quaternion_wxyz = Eigen::Vector4d(1, 0, 0, 0);  ///< R_IT
  Matrix6d covariance = Matrix6d::Identity();  ///< of [dr (I, m); dtheta (T, rad)], positive definite
};

/// The filter's estimate at time t.
struct TargetEstimate {
  double t = 0.0;                                                 ///< s
  Eigen::Vector3d position = Eigen::Vector3d::Zero();             ///< T's CoM in I (m)
  Eigen::Vector4d quaternion_wxyz = Eigen::Vector4d(1, 0, 0, 0);  ///< R_IT
  Eigen::Vector3d omega_T = Eigen::Vector3d::Zero();              ///< body rate, in T (rad/s)
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();             ///< CoM velocity in I (m/s)
  Matrix12d covariance = Matrix12d::Identity();  ///< of [a (T, rad); dr (m); domega (T, rad/s); dv (m/s)]
};

struct EkfUpdateInfo {
  double mahalanobis2 = 0.0;               ///< d^2 of the innovation
  Vector6d innovation = Vector6d::Zero();  ///< [r_meas - r_hat (m); a (rad)] at the capture time
};

/// Chi-square quantile with 6 degrees of freedom: x with P(X <= x) = p (closed-form CDF for even
/// dof, solved by bisection). p in (0, 1).
double chi_square_6_quantile(double p) noexcept;

class TargetEkf {
 public:
  /// Throws Error naming the field for a non-positive inertia, a negative noise density, a gate
  /// probability outside (0, 1) or max_step <= 0.
  explicit TargetEkf(const TargetEkfConfig& config);

  const TargetEkfConfig& config() const noexcept { return config_; }
  double gate() const noexcept { return gate_; }  ///< chi-square threshold on d^2

  /// Starts the filter at `initial` (its time, mean and covariance; quaternion normalized).
  /// ErrorInvalidInput for NaN/inf, a zero quaternion or a covariance that is not symmetric
  /// positive definite.
  Result initialize(const TargetEstimate& initial) noexcept;

  /// Starts the filter from a pose measurement at its capture time, with body rate `omega_T` (in
  /// T) and CoM velocity `velocity` (in I) and the covariance of the config's initial_* fields.
  /// ErrorInvalidInput as update() for a bad measurement or for non-finite rates.
  Result initialize_from(const TargetPoseMeasurement& m, const Eigen::Vector3d& omega_T = Eigen::Vector3d::Zero(),
                         const Eigen::Vector3d& velocity = Eigen::Vector3d::Zero()) noexcept;

  /// Advances the output to time t (s, >= the current output time) and writes it to `out`.
  /// ErrorNotInitialized, ErrorInvalidInput (NaN, t going backwards).
  Result predict(double t, TargetEstimate& out) noexcept;

  /// Applies a measurement at its capture time (see file comment). Returns Ok (applied),
  /// RejectedOutlier (failed the gate; counted), RejectedStale (captured before the last applied
  /// one), Reinitialized (restarted from it after reinitialize_after rejections in a row; not
  /// counted as rejected), ErrorInvalidInput (NaN, capture time after the output time, covariance not positive
  /// definite), ErrorNotInitialized. `info` (may be null) gets the gate statistic for Ok and
  /// RejectedOutlier.
  Result update(const TargetPoseMeasurement& m, EkfUpdateInfo* info = nullptr) noexcept;

  /// The output state (as written by the last predict/update).
  void estimate(TargetEstimate& out) const noexcept;
  /// The posterior at the last applied measurement's capture time (for consistency tests).
  void posterior(TargetEstimate& out) const noexcept;

  double posterior_time() const noexcept { return base_.t; }  ///< capture time of the last applied measurement (s)
  long applied() const noexcept { return applied_; }
  long rejected_outliers() const noexcept { return rejected_outliers_; }
  long rejected_stale() const noexcept { return rejected_stale_; }
  long reinitializations() const noexcept { return reinitializations_; }
  bool initialized() const noexcept { return initialized_; }

 private:
  struct State {
    double t = 0.0;
    Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
    Eigen::Vector3d r = Eigen::Vector3d::Zero(), w = Eigen::Vector3d::Zero(), v = Eigen::Vector3d::Zero();
    Matrix12d P = Matrix12d::Identity();
  };
  void propagate(State& s, double t) const noexcept;
  void substep(State& s, double h) const noexcept;
  static void write(const State& s, TargetEstimate& out) noexcept;
  /// The restart state at m's capture time (pose from m, the given rates, initial covariance).
  void start_state(const TargetPoseMeasurement& m, const Eigen::Vector3d& w, const Eigen::Vector3d& v,
                   State& s) const noexcept;

  TargetEkfConfig config_;
  double gate_ = 0.0;
  bool initialized_ = false;
  State base_, output_, work_;
  long applied_ = 0, rejected_outliers_ = 0, rejected_stale_ = 0, reinitializations_ = 0;
  int consecutive_rejections_ = 0;
};

/// Turns a camera measurement of G in E into a measurement of T in I (Eq. 23): H_IT = H_IE H_EG
/// H_TG^-1, with the covariance mapped from `covariance_E` of [dp (m, in E); dtheta (rad, E;
/// R_EG,meas = Exp(dtheta) R_EG)]: dr = R_IE dp - [R_IG r_GT]x R_IE dtheta, a = R_TE dtheta.
/// ErrorInvalidInput for NaN. Allocation-free.
Result target_pose_from_camera(const dynamics::SE3& H_IE, const dynamics::SE3& H_EG, const Matrix6d& covariance_E,
                               const dynamics::SE3& H_TG, double t_capture, TargetPoseMeasurement& out) noexcept;

/// The grasp frame's pose H_IG and twist [v of G's origin; w], in I, from an estimate.
void grasp_frame_from_estimate(const TargetEstimate& est, const dynamics::SE3& H_TG, dynamics::SE3& H_IG,
                               Vector6d& twist_I) noexcept;

}  // namespace tumblegrasp::control
