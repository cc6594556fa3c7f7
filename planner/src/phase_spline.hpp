#pragma once
// The joint B-spline of one NLP phase, shared by the approach and rigidization problems: the free
// parameters x (joint-major, x[j * N_B + l]) -> control points, the joint state at a time with the
// basis weights that chain derivatives back to x, and the cost quadrature nodes.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "tumblegrasp/core/error.hpp"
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

  // Adds scale * d(q^(deriv)_j)/dx into row r0 + j of jac for every joint j: the Jacobian rows of
  // a joint-state constraint (q, qd or qdd of every joint, times scale).
  template <typename Matrix>
  void chain_joint_rows(const Basis& b, int deriv, double scale, Eigen::Index r0, Matrix& jac) const {
    for (int j = 0; j < n; ++j) {
      Eigen::RowVectorXd e = Eigen::RowVectorXd::Zero(n);
      e[j] = scale;
      chain(b, deriv, e, jac.row(r0 + j));
    }
  }

  // The free parameters that basis b's instant depends on, and per parameter its weights in q, qd
  // and qdd: d(q^(d)_j)/dx[j * nb + p[u]] = a[u][d] for every joint j (the fixed control points
  // drop out, parameters met twice add up).
  struct ActiveParams {
    int count = 0;
    int p[4] = {0, 0, 0, 0};
    double a[4][3] = {};
  };
  ActiveParams active_params(const Basis& b) const {
    ActiveParams r;
    for (int i = 0; i < 4; ++i) {
      const int p = param_of(b.first + i);
      if (p < 0) continue;
      int u = 0;
      while (u < r.count && r.p[u] != p) ++u;
      if (u == r.count) r.p[r.count++] = p;
      for (int d = 0; d < 3; ++d) r.a[u][d] += b.w[d][i];
    }
    return r;
  }

  // H += scale * G^T Hz G for the joint-state coordinates z = (q, qd, ...) of basis b, the first
  // `orders` derivative orders (Hz: orders n square, in that order), G = dz/dx, block by block
  // over the active parameters.
  template <typename Matrix>
  void add_joint_state_curvature(const Basis& b, int orders, const Matrix& Hz, double scale, Eigen::MatrixXd& H) const {
    const ActiveParams ap = active_params(b);
    Eigen::MatrixXd blk(n, n);
    for (int u = 0; u < ap.count; ++u)
      for (int v = 0; v < ap.count; ++v) {
        blk.setZero();
        for (int d = 0; d < orders; ++d)
          for (int e = 0; e < orders; ++e) {
            const double c = scale * ap.a[u][d] * ap.a[v][e];
            if (c != 0.0) blk.noalias() += c * Hz.block(d * n, e * n, n, n);
          }
        for (int k = 0; k < n; ++k)
          for (int j = 0; j < n; ++j) H(j * nb + ap.p[u], k * nb + ap.p[v]) += blk(j, k);
      }
  }

  // H += scale * G^T Hw G for the local state w = (dtheta, q, qd, ...) (3 + orders n; Hw
  // symmetric) of an instant with basis b and attitude sensitivity S (3 x n nb), G = dw/dx (S,
  // then q, qd, ... of every joint through the basis): the attitude block densely, the
  // joint-state block over the active parameters, the cross terms as S^T (Htz dz/dx) and its
  // transpose.
  template <typename Matrix>
  void add_state_curvature(const Basis& b, const Eigen::MatrixXd& S, int orders, const Matrix& Hw, double scale,
                           Eigen::MatrixXd& H) const {
    Eigen::MatrixXd M = Eigen::MatrixXd::Zero(3, n * nb);
    for (int a = 0; a < 3; ++a) add_joint_state_row(b, orders, Hw.row(a).segment(3, orders * n).transpose(), M.row(a));
    const Eigen::MatrixXd X = scale * (S.transpose() * M);
    const Eigen::Matrix3d Htt = scale * Hw.template topLeftCorner<3, 3>();
    H.noalias() += S.transpose() * (Htt * S);
    H += X + X.transpose();
    add_joint_state_curvature(b, orders, Hw.bottomRightCorner(orders * n, orders * n), scale, H);
  }

  // out += gz^T G for the joint-state coordinates of basis b (the first `orders` derivative
  // orders, gz: orders n), G = dz/dx.
  template <typename Vector, typename Row>
  void add_joint_state_row(const Basis& b, int orders, const Vector& gz, Row&& out) const {
    for (int d = 0; d < orders; ++d) chain(b, d, gz.segment(d * n, n).transpose(), out);
  }

  // m-point Gauss-Legendre nodes and weights on every knot span of [0, T] (exact for polynomials
  // of degree 2m - 1 per span; the cost integrands are analytic on each span and only C0 across
  // knots, so the rule never straddles one). Throws on m outside [1, 64].
  void gauss_legendre(int m, std::vector<double>& t, std::vector<double>& w) const {
    std::vector<double> gx, gw;
    gauss_legendre_rule(m, gx, gw);
    const int spans = basis.num_spans();
    const double hs = T / spans;
    t.clear();
    w.clear();
    for (int k = 0; k < spans; ++k)
      for (int i = 0; i < m; ++i) {
        t.push_back(hs * (k + 0.5 * (gx[static_cast<size_t>(i)] + 1.0)));
        w.push_back(0.5 * hs * gw[static_cast<size_t>(i)]);
      }
  }

  // The m-point rule on [-1, 1]: nodes ascending, by Newton's iteration on the Legendre polynomial
  // P_m from the Tricomi estimate (converges to machine precision in a few steps).
  static void gauss_legendre_rule(int m, std::vector<double>& x, std::vector<double>& w) {
    if (m < 1 || m > 64) throw Error("Gauss-Legendre rule: " + std::to_string(m) + " points (expected 1..64)");
    x.assign(static_cast<size_t>(m), 0.0);
    w.assign(static_cast<size_t>(m), 0.0);
    for (int i = 0; i < (m + 1) / 2; ++i) {
      double z = std::cos(M_PI * (i + 0.75) / (m + 0.5)), dp = 1.0;
      for (int it = 0; it < 100; ++it) {
        double p0 = 1.0, p1 = z;  // P_0, P_1; after the loop p1 = P_m(z), p0 = P_{m-1}(z)
        for (int k = 2; k <= m; ++k) {
          const double p2 = ((2.0 * k - 1.0) * z * p1 - (k - 1.0) * p0) / k;
          p0 = p1;
          p1 = p2;
        }
        dp = m * (z * p1 - p0) / (z * z - 1.0);
        const double dz = p1 / dp;
        z -= dz;
        if (std::abs(dz) < 1e-16) break;
      }
      const double wi = 2.0 / ((1.0 - z * z) * dp * dp);
      x[static_cast<size_t>(i)] = -z;
      x[static_cast<size_t>(m - 1 - i)] = z;
      w[static_cast<size_t>(i)] = w[static_cast<size_t>(m - 1 - i)] = wi;
    }
  }
};

}  // namespace tumblegrasp::planner::detail
