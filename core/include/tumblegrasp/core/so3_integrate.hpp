#pragma once
/// \file
/// The project's one base-attitude integrator: Runge-Kutta-Munthe-Kaas steps on SO(3) (and SO(3) x R^m)
/// for R' = R hat(w), w the body rate, used by the approach and rigidization NLPs (the explicit
/// midpoint rule with its attitude sensitivity), the tracking law (RKMK4 on SO(3) x R^n, the joints
/// being the vector part) and the entry replay (RKMK4 on SO(3)). The attitude stays on SO(3) exactly
/// (every update is R Exp(phi)); tests keep an independent quaternion integrator as the oracle.
///
/// Sensitivities: S = d theta / d x (3 x m) for a right perturbation R(x + dx) = R(x) Exp(S dx). A step
/// R -> R Exp(h w) with d w / d x = dw gives S -> Exp(h w)^T S + h J_r(h w) dw.

#include <Eigen/Core>

#include "tumblegrasp/core/so3.hpp"

namespace tumblegrasp::so3 {

/// Advances R by Exp(h w) and, if S is given, its sensitivity with dw = d w / d x (3 x m).
inline void advance(Eigen::Matrix3d& R, Eigen::MatrixXd* S, double h, const Eigen::Vector3d& w,
                    const Eigen::MatrixXd* dw) {
  const Eigen::Matrix3d E = exp(h * w);
  if (S != nullptr) *S = E.transpose() * *S + h * right_jacobian(h * w) * *dw;
  R = R * E;
}

/// One explicit-midpoint step (the order-2 RKMK method) of R' = R hat(w) over h, all rates taken at
/// the step's midpoint time. `rate(R_s, S_s, dw)` returns the body rate for the attitude R_s and, when
/// dw is not null, writes dw = d w / d x (3 x m) for R_s's sensitivity S_s. Stage 1 is a half Euler
/// step from R; stage 2's rate drives the whole step. A rate that does not depend on the attitude
/// (`attitude_dependent` false: zero momentum, where the body rate is a function of q and qd) is
/// evaluated once, at R. With S given (3 x m) the step advances it too. Returns the step's rate w
/// (R became R Exp(h w)); dw_out, if given, gets its derivative.
template <class Rate>
Eigen::Vector3d midpoint_step(Eigen::Matrix3d& R, Eigen::MatrixXd* S, double h, bool attitude_dependent, Rate&& rate,
                              Eigen::MatrixXd* dw_out = nullptr) {
  Eigen::MatrixXd dw_local;
  Eigen::MatrixXd* dw = S == nullptr ? nullptr : (dw_out != nullptr ? dw_out : &dw_local);
  Eigen::Vector3d w;
  if (attitude_dependent) {
    Eigen::MatrixXd dwa;
    const Eigen::Vector3d wa = rate(static_cast<const Eigen::Matrix3d&>(R), static_cast<const Eigen::MatrixXd*>(S),
                                    S == nullptr ? nullptr : &dwa);
    Eigen::Matrix3d Ra = R;
    if (S == nullptr) {
      advance(Ra, nullptr, 0.5 * h, wa, nullptr);
      w = rate(static_cast<const Eigen::Matrix3d&>(Ra), static_cast<const Eigen::MatrixXd*>(nullptr), nullptr);
    } else {
      Eigen::MatrixXd Sa = *S;
      advance(Ra, &Sa, 0.5 * h, wa, &dwa);
      w = rate(static_cast<const Eigen::Matrix3d&>(Ra), static_cast<const Eigen::MatrixXd*>(&Sa), dw);
    }
  } else {
    w = rate(static_cast<const Eigen::Matrix3d&>(R), static_cast<const Eigen::MatrixXd*>(S), dw);
  }
  advance(R, S, h, w, dw);
  return w;
}

/// The stage times of rkmk4_step as fractions of the step.
inline constexpr double kRkmk4Nodes[4] = {0.0, 0.5, 0.5, 1.0};

/// Scratch of rkmk4_step (sized on first use; reused without allocation afterwards).
template <class Vector>
struct Rkmk4Workspace {
  Vector y_stage;
  Vector v[4];
};

/// One classical RKMK4 step of length h on SO(3) x R^m for R' = R hat(w(t, R, y)), y' = v(t, R, y), from
/// (R, y) at time t whose field (w1, v1) the caller has (usually the sample it records at the node).
/// `field(stage, R_s, y_s, w, v)` evaluates stage 1..3 at time t + kRkmk4Nodes[stage] h into w (body
/// rate) and v and returns false if it cannot; the step then returns false and leaves R and y as they
/// were. In the step's chart R Exp(theta): theta_s = c_s h k_{s-1}, k_s = J_r(theta_s)^-1 w_s.
template <class Vector, class Field>
bool rkmk4_step(Eigen::Matrix3d& R, Vector& y, double h, const Eigen::Vector3d& w1, const Vector& v1, Field&& field,
                Rkmk4Workspace<Vector>& ws) {
  Eigen::Vector3d k[4];
  k[0] = w1;
  ws.v[0] = v1;
  for (int s = 1; s < 4; ++s) {
    const double c = kRkmk4Nodes[s] * h;
    const Eigen::Vector3d th = c * k[s - 1];
    ws.y_stage = y + c * ws.v[s - 1];
    Eigen::Vector3d w;
    if (!field(s, static_cast<const Eigen::Matrix3d&>(R * exp(th)), static_cast<const Vector&>(ws.y_stage), w, ws.v[s]))
      return false;
    k[s] = right_jacobian_inverse(th) * w;
  }
  y += h / 6.0 * (ws.v[0] + 2.0 * ws.v[1] + 2.0 * ws.v[2] + ws.v[3]);
  R = R * exp(h / 6.0 * (k[0] + 2.0 * k[1] + 2.0 * k[2] + k[3]));
  return true;
}

/// rkmk4_step that evaluates the first stage itself (field(0, R, y, ...)).
template <class Vector, class Field>
bool rkmk4_step(Eigen::Matrix3d& R, Vector& y, double h, Field&& field, Rkmk4Workspace<Vector>& ws) {
  Eigen::Vector3d w1;
  Vector v1 = y;  // sized like y; overwritten by the field
  if (!field(0, static_cast<const Eigen::Matrix3d&>(R), static_cast<const Vector&>(y), w1, v1)) return false;
  return rkmk4_step(R, y, h, w1, v1, field, ws);
}

}  // namespace tumblegrasp::so3
