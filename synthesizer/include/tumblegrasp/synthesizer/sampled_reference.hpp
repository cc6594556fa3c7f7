#pragma once
/// \file
/// Sampled approach/tracking references (paper Sec. II-A.1): the end-effector pose and twist
/// relative to the grasp frame G, H_ge,ref(t) and xdot_ge,ref(t), plus the joint-space reference
/// q_ref(t), qd_ref(t), stored at sample times and interpolated C1 in value and rate.
///
/// Frames and conventions (DESIGN.md):
///  - position_ge: ^g r^{ge}, the position of the origin of E in G, expressed in G (m).
///  - quaternion_ge_wxyz: orientation of E in G, Hamilton, [w, x, y, z]; R_ge maps E coordinates to G.
///  - twist_ge = [^g v^{ge}; ^g w^{ge}] (linear first): ^g v^{ge} = d/dt ^g r^{ge} (m/s), and
///    ^g w^{ge} the angular velocity of E relative to G expressed in G, dR_ge/dt = [^g w^{ge}]x R_ge
///    (rad/s). This is the paper's xdot_ge,ref = [^g v^{ge}; ^g w^{ge}].
///  - Times are seconds from the start of the maneuver (start of the approach, the planning epoch).
///
/// Interpolation on the segment [t_k, t_k+1]:
///  - positions r and joint angles q: cubic Hermite with the stored rates (v resp. qd); the returned
///    rate is the exact derivative of the returned value, and both are continuous at the samples.
///  - orientation: R(t) = Exp(phi(t)) R_k with phi a cubic Hermite in R^3, phi(t_k) = 0,
///    phi(t_k+1) = Log(R_k+1 R_k^T), dphi/dt(t_k) = w_k, dphi/dt(t_k+1) = J_l(phi_k+1)^-1 w_k+1
///    (J_l: left Jacobian of SO(3)); the returned w = J_l(phi) dphi/dt is the exact angular velocity
///    of the returned R, and equals the stored w at the samples. A constant-rate rotation is
///    reproduced exactly.

#include "tumblegrasp/synthesizer/result.hpp"

#include <Eigen/Core>

#include <string>
#include <vector>

namespace tumblegrasp::synthesizer {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6Xd = Eigen::Matrix<double, 6, Eigen::Dynamic>;

/// One interpolated reference sample; caller-owned, sized once with make_reference_sample().
struct ReferenceSample {
  Eigen::Vector3d position_ge = Eigen::Vector3d::Zero();                     ///< m, in G
  Eigen::Vector4d quaternion_ge_wxyz = Eigen::Vector4d(1.0, 0.0, 0.0, 0.0);  ///< unit, [w x y z]
  Vector6d twist_ge = Vector6d::Zero();  ///< [^g v^{ge} (m/s); ^g w^{ge} (rad/s)], in G
  Eigen::VectorXd q;                     ///< joint positions (rad), n_joints
  Eigen::VectorXd qd;                    ///< joint velocities (rad/s), n_joints
};

/// A ReferenceSample whose joint vectors have n_joints entries (allocates; call at init).
ReferenceSample make_reference_sample(int num_joints);

/// Samples of one phase. Columns are samples; all members have the same number of columns n >= 2.
struct SampledReference {
  Eigen::VectorXd t;                    ///< sample times (s), strictly increasing, n
  Eigen::Matrix3Xd position_ge;         ///< ^g r^{ge} (m), 3 x n
  Eigen::Matrix4Xd quaternion_ge_wxyz;  ///< unit quaternions [w x y z], 4 x n
  Matrix6Xd twist_ge;                   ///< [^g v^{ge}; ^g w^{ge}] (m/s; rad/s), 6 x n
  Eigen::MatrixXd q;                    ///< joint positions (rad), n_joints x n
  Eigen::MatrixXd qd;                   ///< joint velocities (rad/s), n_joints x n

  Eigen::Index num_samples() const noexcept { return t.size(); }
  int num_joints() const noexcept { return static_cast<int>(q.rows()); }
  bool empty() const noexcept { return t.size() == 0; }
  double t_begin() const noexcept { return t.size() ? t(0) : 0.0; }
  double t_end() const noexcept { return t.size() ? t(t.size() - 1) : 0.0; }

  /// Interpolated reference at `time` (s, maneuver time). `out.q`/`out.qd` must have num_joints()
  /// entries. Returns Ok, ErrorOutOfRange for `time` outside [t_begin, t_end] (out unchanged),
  /// ErrorInvalidInput for NaN `time` or wrongly sized out. Allocation-free, O(log n).
  Result evaluate(double time, ReferenceSample& out) const noexcept;
};

/// Human-readable problems of a reference (sizes, ordering, NaN, non-unit quaternions, rotation of
/// pi/2 or more between consecutive samples, which the interpolation cannot resolve, and sign flips:
/// consecutive quaternions must have a positive dot product so the interpolated quaternion is
/// continuous as a 4-vector). Each message
/// starts with `name`. Empty when the reference is valid. Not real-time.
void append_problems(const SampledReference& ref, int num_joints, const char* name, std::vector<std::string>& problems);

}  // namespace tumblegrasp::synthesizer
