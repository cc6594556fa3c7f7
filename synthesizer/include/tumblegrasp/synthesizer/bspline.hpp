#pragma once
/// \file
/// Joint trajectories as clamped uniform cubic B-splines, the representation shared by the planner
/// (NLP variables), the database (stored parameters) and the synthesizer (real-time evaluation).
///
/// Knot layout. A spline with m spans on [0, T] has span length h = T / m, the knot vector
/// {0,0,0,0, h, 2h, ..., (m-1)h, T,T,T,T} and N = m + 3 control points c_0..c_{N-1}. Clamping makes
/// q(0) = c_0, qd(0) = 3 (c_1 - c_0) / h, q(T) = c_{N-1}, qd(T) = 3 (c_{N-1} - c_{N-2}) / h, so
/// the boundary conditions are linear in the first and last two control points.
///
/// Why cubic. Degree 3 is the lowest degree whose second derivative is continuous (the PD+ law of
/// the paper, Eq. 31, feeds qdd_r forward, so a jump in qdd would be a torque step). With the three
/// boundary conditions of the rigidization phase (q(0), qd(0), qd(T) = 0) a cubic spline with N_B
/// free parameters has exactly N_B spans, so the paper's "first B-spline segment of duration
/// (t_rf - t_ri) / N_B" (Eq. 16) is literally one span; no other degree has this property.
/// Piecewise cubics also make the joint-limit check after Eq. 16 exact (roots of quadratics).

#include <Eigen/Core>

#include <vector>

namespace tumblegrasp::synthesizer {

/// Basis of a clamped uniform cubic B-spline with a fixed number of spans, independent of the
/// duration (everything is stored in the normalized span parameter u in [0, 1] of each span).
class CubicBSplineBasis {
 public:
  static constexpr int degree = 3;

  /// \param num_spans number of knot spans m >= 1. Throws tumblegrasp::Error otherwise.
  explicit CubicBSplineBasis(int num_spans);

  int num_spans() const noexcept { return num_spans_; }
  /// N = m + 3.
  int num_control_points() const noexcept { return num_spans_ + degree; }

  /// 4x4 matrix S_k of span k (0 <= k < m) mapping the four control points c_k..c_{k+3} that act
  /// on the span to power-basis coefficients: q(u) = sum_r a_r u^r with a = S_k [c_k..c_{k+3}]^T,
  /// u = t / h - k in [0, 1]. Time derivatives follow as d/dt = (1/h) d/du.
  const Eigen::Matrix4d& span_matrix(int k) const noexcept { return span_matrices_[static_cast<std::size_t>(k)]; }

  /// Greville abscissa of control point j, as a fraction of the duration (in [0, 1]): the time at
  /// which c_j "acts"; a spline whose control points sample a linear function at these abscissae
  /// reproduces that function exactly (linear precision).
  double greville_fraction(int j) const noexcept;

  /// Basis weights of the 4 control points acting at time t (s) of a spline of the given duration
  /// (s): the derivative of order `derivative` (0..3, units 1/s^derivative) of the trajectory is
  /// sum_i w[i] c_{first + i}. t outside [0, duration] is clamped to it. Returns `first`.
  int weights(double t, double duration, int derivative, double w[4]) const noexcept;

  /// Span index k and local parameter u in [0, 1] of time t (clamped to [0, duration]).
  void locate(double t, double duration, int& span, double& u) const noexcept;

 private:
  int num_spans_;
  std::vector<Eigen::Matrix4d> span_matrices_;
};

/// Multi-joint cubic B-spline trajectory on [0, duration]: row j of `control_points` holds the N
/// control points of joint j (rad). Evaluation is allocation-free.
class JointSpline {
 public:
  /// \param control_points n_joints x N, N >= 4 (rad); \param duration T > 0 (s).
  /// Throws tumblegrasp::Error on bad sizes or non-finite values.
  JointSpline(Eigen::MatrixXd control_points, double duration);

  int num_joints() const noexcept { return static_cast<int>(control_points_.rows()); }
  double duration() const noexcept { return duration_; }
  const Eigen::MatrixXd& control_points() const noexcept { return control_points_; }
  const CubicBSplineBasis& basis() const noexcept { return basis_; }

  /// q (rad), qd (rad/s), qdd (rad/s^2) at time t in [0, duration] (s, clamped). Each output must
  /// already have num_joints() entries; a null pointer skips that output.
  void evaluate(double t, Eigen::VectorXd* q, Eigen::VectorXd* qd, Eigen::VectorXd* qdd) const noexcept;

 private:
  Eigen::MatrixXd control_points_;
  double duration_;
  CubicBSplineBasis basis_;
};

/// What the end of the trajectory is constrained to.
enum class EndCondition {
  Free,  ///< end position and velocity free (approach phase: non-zero final velocity)
  Rest,  ///< zero end velocity, end position free (rigidization phase, Eq. 14)
};

/// Number of spans of a spline with `num_parameters` free parameters per joint: N_B for Rest,
/// N_B - 1 for Free (start position and velocity always fixed).
int num_spans_for(int num_parameters, EndCondition end);

/// Control points from the free parameters and the boundary conditions:
///   c_0 = q0, c_1 = q0 + qd0 h / 3 (start position and velocity), c_{i+1} = p_i (i = 1..N_B),
///   and for Rest additionally c_{N_B+2} = p_{N_B} (zero end velocity; the end position is p_{N_B}).
/// \param parameters n_joints x N_B (rad); \param q0 start position (rad); \param qd0 start velocity
/// (rad/s); \param duration T (s); \param control_points output, resized to n_joints x N.
/// Throws tumblegrasp::Error on inconsistent sizes.
void control_points_from_parameters(const Eigen::MatrixXd& parameters, const Eigen::VectorXd& q0,
                                    const Eigen::VectorXd& qd0, double duration, EndCondition end,
                                    Eigen::MatrixXd& control_points);

}  // namespace tumblegrasp::synthesizer
