#pragma once
// The joint B-spline of one NLP phase, shared by the approach and rigidization problems: the free
// parameters x (joint-major, x[j * N_B + l]) -> control points, the joint state at a time with the
// basis weights that chain derivatives back to x, and the cost quadrature nodes.

#include <Eigen/Core>
#include <algorithm>
#include <vector>

#include "tumblegrasp/synthesizer/bspline.hpp"

namespace tumblegrasp::planner::detail {

struct PhaseSpline {
  int n = 0, nb = 0;  // joints, free parameters per joint
  double T = 0.0;     // phase duration (s)
  synthesizer::EndCondition end = synthesizer::EndCondition::Free;
  synthesizer::CubicBSplineBasis basis{1};

  // Call once n, nb and T are set.
  void init_spline(synthesizer::EndCondition end_condition) {
    end = end_condition;
    basis = synthesizer::CubicBSplineBasis(synthesizer::num_spans_for(nb, end));
  }

  Eigen::MatrixXd spline_points(const Eigen::VectorXd& x, const Eigen::VectorXd& q0, const Eigen::VectorXd& qd0) const {
    Eigen::MatrixXd P(n, nb);
    for (int j = 0; j < n; ++j) P.row(j) = x.segment(j * nb, nb).transpose();
    Eigen::MatrixXd C;
    synthesizer::control_points_from_parameters(P, q0, qd0, T, end, C);
    return C;
  }

  // Free parameter index of control point c: -1 for the fixed c_0, c_1 (start state); with
  // EndCondition::Rest the last two control points both are the last parameter.
  int param_of(int c) const { return c < 2 ? -1 : std::min(c - 2, nb - 1); }

  // q^(deriv)(t) from the control points, and the basis weights of the active control points.
  struct Basis {
    int first = 0;
    double w[3][4];
  };
  Basis joint_state(const Eigen::MatrixXd& C, double t, Eigen::VectorXd& q, Eigen::VectorXd& qd,
                    Eigen::VectorXd& qdd) const {
    Basis b;
    for (int d = 0; d < 3; ++d) b.first = basis.weights(t, T, d, b.w[d]);
    q.setZero(n);
    qd.setZero(n);
    qdd.setZero(n);
    for (int i = 0; i < 4; ++i) {
      q += b.w[0][i] * C.col(b.first + i);
      qd += b.w[1][i] * C.col(b.first + i);
      qdd += b.w[2][i] * C.col(b.first + i);
    }
    return b;
  }

  // Adds coeff(j) * d(q^(deriv)_j)/dx into the row vector `out` for every joint j.
  template <typename Row>
  void chain(const Basis& b, int deriv, const Eigen::Ref<const Eigen::RowVectorXd>& coeff, Row&& out) const {
    for (int i = 0; i < 4; ++i) {
      const int p = param_of(b.first + i);
      if (p < 0) continue;
      for (int j = 0; j < n; ++j) out[j * nb + p] += coeff[j] * b.w[deriv][i];
    }
  }

  // 4-point Gauss-Legendre nodes and weights on every knot span of [0, T] (exact for the polynomial
  // degree 7 per span; the cost integrands are smooth on each span).
  void gauss_legendre(std::vector<double>& t, std::vector<double>& w) const {
    static const double gx[4] = {-0.8611363115940526, -0.3399810435848563, 0.3399810435848563,
                                 0.8611363115940526};
    static const double gw[4] = {0.3478548451374538, 0.6521451548625461, 0.6521451548625461,
                                 0.3478548451374538};
    const int spans = basis.num_spans();
    const double hs = T / spans;
    t.clear();
    w.clear();
    for (int k = 0; k < spans; ++k)
      for (int i = 0; i < 4; ++i) {
        t.push_back(hs * (k + 0.5 * (gx[i] + 1.0)));
        w.push_back(0.5 * hs * gw[i]);
      }
  }
};

}  // namespace tumblegrasp::planner::detail
