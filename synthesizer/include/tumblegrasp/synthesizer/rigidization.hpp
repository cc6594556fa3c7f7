#pragma once
/// \file
/// Online synthesis of the rigidization trajectory (paper Sec. II-A.2, Eq. 16; used by the PD+ law
/// of Sec. II-E, which needs q_r, qd_r and qdd_r).
///
/// start() takes the planned RigidizationPlan and the measured joint state (q0m, qd0m) at the
/// grasp time t_ri and builds the modified spline (docs/synthesizer.md derives it):
///   dq = q0m - q_start, dqd = qd0m - qd_start, h = t_f3 / N_B, delta = dq + dqd h,
///   p_i,mod = p_i + delta (N_B - i) / N_B   (i = 1..N_B; p_N_B, the final configuration, is kept),
///   c_0 = q0m, c_1 = q0m + qd0m h / 3      (start state, C1 continuity with the measured motion),
///   c_{i+1} = p_i,mod, c_{N_B+2} = p_N_B    (zero velocity at the planned final configuration).
/// This is Eq. 16 with the sign of the position term corrected (the printed q0 - q0m moves the
/// trajectory away from the measured state) and the velocity term taken as the deviation from the
/// planned start velocity (so a measured state equal to the plan reproduces the plan exactly).
/// It then checks every joint's position, velocity and (optionally) acceleration against the limits
/// over the whole phase, exactly: each span is a cubic, so the extrema are at span ends and at
/// the real roots of a quadratic (position) or a linear function (velocity). No sampling grid is
/// involved, so no excursion between samples can be missed.
/// With RigidizationConfig::clamp_to_limits the control points after c_0 are first clamped into the
/// position limits less a margin (beyond the paper; the config's comment).

#include "tumblegrasp/synthesizer/entry.hpp"
#include "tumblegrasp/synthesizer/result.hpp"

#include <Eigen/Core>

#include <limits>
#include <vector>

namespace tumblegrasp::synthesizer {

/// Joint limits checked after start(). Vectors have n_joints entries.
struct JointLimits {
  Eigen::VectorXd q_min;    ///< rad
  Eigen::VectorXd q_max;    ///< rad
  Eigen::VectorXd qd_max;   ///< rad/s, symmetric: |qd| <= qd_max
  Eigen::VectorXd qdd_max;  ///< rad/s^2, symmetric; empty = not checked
  double tolerance = 1e-9;  ///< a value beyond a limit by at most this (rad, rad/s, rad/s^2) is accepted
};

struct RigidizationConfig {
  int num_joints = 7;
  int max_parameters = 16;  ///< capacity: largest N_B any plan may have
  JointLimits limits;
  /// Beyond the paper: keep the modified trajectory inside the position limits (docs/synthesizer.md,
  /// "Keeping Eq. 16 inside the limits"). When true, start() clamps every control point after c_0
  /// into [min(q0m, q_min + clamp_margin), max(q0m, q_max - clamp_margin)] per joint, so by the
  /// convex-hull property the reference stays inside [q_min, q_max] if q0m is, and never goes
  /// farther out than q0m if it is not. A clamped c_1 gives up the C1 start (the reference's
  /// initial velocity is no longer qd0m). False: Eq. 16 as derived, whatever the limits.
  bool clamp_to_limits = false;
  double clamp_margin = 0.0;  ///< rad, >= 0, at most half of every joint's range (checked when clamping)
};

/// Caller-owned input of start(); create with RigidizationSynthesizer::make_input().
struct RigidizationInput {
  Eigen::VectorXd q0m;   ///< measured joint positions at t_ri (rad), n_joints
  Eigen::VectorXd qd0m;  ///< measured joint velocities at t_ri (rad/s), n_joints
  double t_ri = 0.0;     ///< time of the start of rigidization on the caller's clock (s)
};

/// Caller-owned output of evaluate(); create with RigidizationSynthesizer::make_output().
struct JointState {
  Eigen::VectorXd q;    ///< rad
  Eigen::VectorXd qd;   ///< rad/s
  Eigen::VectorXd qdd;  ///< rad/s^2
};

enum class LimitKind { Position = 0, Velocity = 1, Acceleration = 2 };

/// One (joint, kind) pair that leaves its limit during the phase.
struct LimitViolation {
  LimitKind kind = LimitKind::Position;
  int joint = -1;  ///< 0-based joint index; -1 = no violation
  /// First time (s, caller's clock) at which the limit is exceeded: the start of the first
  /// excursion, t_ri itself if the measured state already violates it (located to ~1e-15 of a span
  /// by bisection on a piece where the value is monotone).
  double time = std::numeric_limits<double>::quiet_NaN();
  double peak_time = std::numeric_limits<double>::quiet_NaN();  ///< time of the largest excess (s)
  double value = std::numeric_limits<double>::quiet_NaN();      ///< value there (rad, rad/s, rad/s^2)
  double limit = std::numeric_limits<double>::quiet_NaN();      ///< the bound it exceeds (signed)
};

/// Outcome of the limit check of the last start().
struct LimitCheck {
  int num_violations = 0;  ///< number of (joint, kind) pairs that leave their limits somewhere
  LimitViolation first;    ///< the pair whose violation starts earliest (valid if num_violations > 0)
};

class RigidizationSynthesizer {
 public:
  /// Fixes the capacity. Throws tumblegrasp::Error naming the field if num_joints < 1,
  /// max_parameters < 1, a limit vector has the wrong size, q_min > q_max, or qd_max/qdd_max <= 0.
  explicit RigidizationSynthesizer(const RigidizationConfig& config);

  int num_joints() const noexcept { return nj_; }
  int max_parameters() const noexcept { return max_nb_; }
  const JointLimits& limits() const noexcept { return limits_; }

  RigidizationInput make_input() const;  ///< sized input (allocates; call at init)
  JointState make_output() const;        ///< sized output (allocates; call at init)

  /// Off the hot path: throws tumblegrasp::Error describing the first reason why start(plan, input)
  /// would return an error other than ErrorLimitViolation (sizes, capacity, NaN, bad duration).
  void validate(const RigidizationPlan& plan, const RigidizationInput& input) const;

  /// Builds the modified trajectory (Eq. 16, see file comment) and checks the limits.
  /// Returns Ok, ErrorLimitViolation (trajectory built, see limit_check()), ErrorInvalidInput (sizes,
  /// NaN, duration <= 0; previous state cleared), or ErrorCapacity. Allocation-free, O(n_joints N_B).
  Result start(const RigidizationPlan& plan, const RigidizationInput& input) noexcept;
  /// Same with raw arrays of num_joints() values each (used by the C ABI).
  Result start(const RigidizationPlan& plan, const double* q0m, const double* qd0m, double t_ri) noexcept;

  /// q_r (rad), qd_r (rad/s), qdd_r (rad/s^2) at time t (s, caller's clock). For t > t_ri + t_f3
  /// the final rest state is returned with Result::Finished. Returns ErrorNotStarted before a
  /// successful start, ErrorOutOfRange for t < t_ri, ErrorInvalidInput for NaN t or wrongly sized
  /// outputs, and ErrorLimitViolation (outputs filled) if the last start() reported a violation.
  /// Allocation-free, O(n_joints).
  Result evaluate(double t, JointState& out) const noexcept;
  /// Same with raw arrays of num_joints() values; a null pointer skips that output.
  Result evaluate(double t, double* q, double* qd, double* qdd) const noexcept;

  const LimitCheck& limit_check() const noexcept { return check_; }
  /// Control points the last start() clamped into the limits (RigidizationConfig::clamp_to_limits).
  int num_clamped() const noexcept { return clamped_; }
  /// Every (joint, kind) record of the last check, index 3 * joint + kind; joint == -1 where the
  /// limit holds.
  const std::vector<LimitViolation>& violations() const noexcept { return per_; }
  bool started() const noexcept { return started_; }
  double start_time() const noexcept { return t_ri_; }            ///< t_ri (s)
  double end_time() const noexcept { return t_ri_ + duration_; }  ///< t_ri + t_f3 (s)
  int num_spans() const noexcept { return spans_; }
  /// Control points of the current trajectory, n_joints x (N_B + 3) used columns (rad).
  const Eigen::MatrixXd& control_points() const noexcept { return control_points_; }

 private:
  void run_limit_check() noexcept;
  int clamp_control_points(int nb) noexcept;  // clamp_to_limits: the clamped count

  int nj_;
  int max_nb_;
  JointLimits limits_;
  bool clamp_ = false;
  double clamp_margin_ = 0.0;
  bool check_acceleration_;
  std::vector<Eigen::Matrix4d> span_matrices_;  // all bases 1..max_nb_, concatenated
  std::vector<int> basis_offset_;               // first span matrix of the basis with N_B spans
  Eigen::MatrixXd control_points_;              // nj x (max_nb_ + 3)
  Eigen::MatrixXd coeffs_;                      // 4 x (max_nb_ * nj): span k, joint j at column k*nj + j
  Eigen::VectorXd q_final_;
  bool started_ = false;
  Result state_ = Result::ErrorNotStarted;
  int spans_ = 0;
  int clamped_ = 0;
  double t_ri_ = 0.0, duration_ = 0.0, h_ = 0.0;
  LimitCheck check_;
  std::vector<LimitViolation> per_;  // nj x 3 records of the last check
};

}  // namespace tumblegrasp::synthesizer
