#include "tumblegrasp/synthesizer/bspline.hpp"

#include <tumblegrasp/core/error.hpp>

#include <array>
#include <cmath>
#include <string>

namespace tumblegrasp::synthesizer {
namespace {

using Poly = std::array<double, 4>;  // coefficients of 1, s, s^2, s^3

// Knot i of the normalized clamped knot vector of m spans (span length 1).
double knot(int i, int m) {
  if (i <= 3) return 0.0;
  if (i >= m + 3) return static_cast<double>(m);
  return static_cast<double>(i - 3);
}

// p(s) * (a + b s), truncated to degree 3 (the recursion never exceeds it).
Poly mul_linear(const Poly& p, double a, double b) {
  Poly r{};
  for (int i = 0; i < 4; ++i) {
    r[static_cast<std::size_t>(i)] += a * p[static_cast<std::size_t>(i)];
    if (i + 1 < 4) r[static_cast<std::size_t>(i + 1)] += b * p[static_cast<std::size_t>(i)];
  }
  return r;
}

// Cox-de Boor recursion carried out on polynomials of the local span variable s = u - k, so that the
// span matrix is exact (no sampling or differentiation formula involved).
Eigen::Matrix4d compute_span_matrix(int k, int m) {
  std::array<Poly, 5> cur{};  // cur[i - k] = N_{i,p} on span k, i = k..k+4
  cur[3] = {1.0, 0.0, 0.0, 0.0};
  for (int p = 1; p <= 3; ++p) {
    std::array<Poly, 5> next{};
    for (int i = k + 3 - p; i <= k + 3; ++i) {
      Poly r{};
      const double d1 = knot(i + p, m) - knot(i, m);
      if (d1 > 0.0) {
        const Poly t = mul_linear(cur[static_cast<std::size_t>(i - k)], k - knot(i, m), 1.0);
        for (std::size_t c = 0; c < 4; ++c) r[c] += t[c] / d1;
      }
      const double d2 = knot(i + p + 1, m) - knot(i + 1, m);
      if (d2 > 0.0) {
        const Poly t = mul_linear(cur[static_cast<std::size_t>(i + 1 - k)], knot(i + p + 1, m) - k, -1.0);
        for (std::size_t c = 0; c < 4; ++c) r[c] += t[c] / d2;
      }
      next[static_cast<std::size_t>(i - k)] = r;
    }
    cur = next;
  }
  Eigen::Matrix4d S;
  for (int j = 0; j < 4; ++j)
    for (int r = 0; r < 4; ++r) S(r, j) = cur[static_cast<std::size_t>(j)][static_cast<std::size_t>(r)];
  return S;
}

}  // namespace

CubicBSplineBasis::CubicBSplineBasis(int num_spans) : num_spans_(num_spans) {
  if (num_spans < 1) throw Error("CubicBSplineBasis: num_spans must be >= 1, got " + std::to_string(num_spans));
  span_matrices_.reserve(static_cast<std::size_t>(num_spans));
  for (int k = 0; k < num_spans; ++k) span_matrices_.push_back(compute_span_matrix(k, num_spans));
}

double CubicBSplineBasis::greville_fraction(int j) const noexcept {
  const double g = (knot(j + 1, num_spans_) + knot(j + 2, num_spans_) + knot(j + 3, num_spans_)) / 3.0;
  return g / num_spans_;
}

void CubicBSplineBasis::locate(double t, double duration, int& span, double& u) const noexcept {
  const double s = (t <= 0.0) ? 0.0 : (t >= duration ? static_cast<double>(num_spans_) : t / duration * num_spans_);
  int k = static_cast<int>(std::floor(s));
  if (k > num_spans_ - 1) k = num_spans_ - 1;
  if (k < 0) k = 0;
  span = k;
  u = s - k;
}

int CubicBSplineBasis::weights(double t, double duration, int derivative, double w[4]) const noexcept {
  int k = 0;
  double u = 0.0;
  locate(t, duration, k, u);
  const double h = duration / num_spans_;
  // d^n/du^n of u^r, then scaled by 1/h^n.
  double mono[4] = {0.0, 0.0, 0.0, 0.0};
  for (int r = derivative; r < 4; ++r) {
    double c = 1.0;
    for (int i = 0; i < derivative; ++i) c *= (r - i);
    mono[r] = c * std::pow(u, r - derivative);
  }
  const double scale = std::pow(h, -derivative);
  const Eigen::Matrix4d& S = span_matrices_[static_cast<std::size_t>(k)];
  for (int j = 0; j < 4; ++j) {
    double acc = 0.0;
    for (int r = 0; r < 4; ++r) acc += S(r, j) * mono[r];
    w[j] = acc * scale;
  }
  return k;
}

JointSpline::JointSpline(Eigen::MatrixXd control_points, double duration)
    : control_points_(std::move(control_points)),
      duration_(duration),
      basis_(static_cast<int>(control_points_.cols()) - CubicBSplineBasis::degree) {
  if (!(duration > 0.0) || !std::isfinite(duration))
    throw Error("JointSpline: duration must be finite and > 0 s, got " + std::to_string(duration));
  if (control_points_.rows() < 1) throw Error("JointSpline: control_points must have at least one row (joint)");
  if (!control_points_.allFinite()) throw Error("JointSpline: control_points contain NaN or inf");
}

void JointSpline::evaluate(double t, Eigen::VectorXd* q, Eigen::VectorXd* qd, Eigen::VectorXd* qdd) const noexcept {
  Eigen::VectorXd* outs[3] = {q, qd, qdd};
  for (int d = 0; d < 3; ++d) {
    if (outs[d] == nullptr) continue;
    double w[4];
    const int first = basis_.weights(t, duration_, d, w);
    for (Eigen::Index j = 0; j < control_points_.rows(); ++j) {
      double acc = 0.0;
      for (int i = 0; i < 4; ++i) acc += w[i] * control_points_(j, first + i);
      (*outs[d])(j) = acc;
    }
  }
}

int num_spans_for(int num_parameters, EndCondition end) {
  const int m = (end == EndCondition::Rest) ? num_parameters : num_parameters - 1;
  if (m < 1)
    throw Error("num_spans_for: " + std::to_string(num_parameters) +
                " free parameters give no span (need >= " + std::string(end == EndCondition::Rest ? "1" : "2") + ")");
  return m;
}

void control_points_from_parameters(const Eigen::MatrixXd& parameters, const Eigen::VectorXd& q0,
                                    const Eigen::VectorXd& qd0, double duration, EndCondition end,
                                    Eigen::MatrixXd& control_points) {
  const Eigen::Index nj = parameters.rows();
  const int nb = static_cast<int>(parameters.cols());
  if (q0.size() != nj || qd0.size() != nj)
    throw Error("control_points_from_parameters: q0 has " + std::to_string(q0.size()) + " and qd0 " +
                std::to_string(qd0.size()) + " entries, expected " + std::to_string(nj) + " (rows of parameters)");
  if (!(duration > 0.0))
    throw Error("control_points_from_parameters: duration must be > 0 s, got " + std::to_string(duration));
  const int m = num_spans_for(nb, end);
  const double h = duration / m;
  control_points.resize(nj, m + 3);
  control_points.col(0) = q0;
  control_points.col(1) = q0 + qd0 * (h / 3.0);
  control_points.middleCols(2, nb) = parameters;
  if (end == EndCondition::Rest) control_points.col(nb + 2) = parameters.col(nb - 1);
}

}  // namespace tumblegrasp::synthesizer
