#include "tumblegrasp/synthesizer/rigidization.hpp"

#include "tumblegrasp/synthesizer/bspline.hpp"

#include <tumblegrasp/core/error.hpp>

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

namespace tumblegrasp::synthesizer {
namespace {

void check_size(const Eigen::VectorXd& v, int n, const char* field, bool allow_empty = false) {
  if (allow_empty && v.size() == 0) return;
  if (v.size() != n)
    throw Error(std::string("RigidizationConfig.limits.") + field + ": has " + std::to_string(v.size()) +
                " values, expected num_joints = " + std::to_string(n));
}

bool all_finite(const double* v, int n) noexcept {
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) return false;
  return true;
}

// Real roots of A u^2 + B u + C in (0, 1); returns their number (0..2).
int roots_in_unit_interval(double A, double B, double C, double r[2]) noexcept {
  int n = 0;
  auto keep = [&](double u) {
    if (u > 0.0 && u < 1.0) r[n++] = u;
  };
  if (A == 0.0) {
    if (B != 0.0) keep(-C / B);
    return n;
  }
  const double disc = B * B - 4.0 * A * C;
  if (disc < 0.0) return 0;
  const double q = -0.5 * (B + std::copysign(std::sqrt(disc), B));
  keep(q / A);
  if (q != 0.0) keep(C / q);
  return n;
}

}  // namespace

RigidizationSynthesizer::RigidizationSynthesizer(const RigidizationConfig& config)
    : nj_(config.num_joints), max_nb_(config.max_parameters), limits_(config.limits) {
  if (nj_ < 1) throw Error("RigidizationConfig.num_joints: must be >= 1, got " + std::to_string(nj_));
  if (max_nb_ < 1) throw Error("RigidizationConfig.max_parameters: must be >= 1, got " + std::to_string(max_nb_));
  check_size(limits_.q_min, nj_, "q_min");
  check_size(limits_.q_max, nj_, "q_max");
  check_size(limits_.qd_max, nj_, "qd_max");
  check_size(limits_.qdd_max, nj_, "qdd_max", true);
  for (int j = 0; j < nj_; ++j) {
    if (!(limits_.q_min(j) <= limits_.q_max(j)))
      throw Error("RigidizationConfig.limits: joint " + std::to_string(j) + " has q_min = " +
                  std::to_string(limits_.q_min(j)) + " rad > q_max = " + std::to_string(limits_.q_max(j)) + " rad");
    if (!(limits_.qd_max(j) > 0.0))
      throw Error("RigidizationConfig.limits.qd_max: joint " + std::to_string(j) + " is " +
                  std::to_string(limits_.qd_max(j)) + " rad/s, expected > 0");
    if (limits_.qdd_max.size() && !(limits_.qdd_max(j) > 0.0))
      throw Error("RigidizationConfig.limits.qdd_max: joint " + std::to_string(j) + " is " +
                  std::to_string(limits_.qdd_max(j)) + " rad/s^2, expected > 0");
  }
  if (!(limits_.tolerance >= 0.0))
    throw Error("RigidizationConfig.limits.tolerance: must be >= 0, got " + std::to_string(limits_.tolerance));
  clamp_ = config.clamp_to_limits;
  clamp_margin_ = config.clamp_margin;
  if (clamp_) {
    if (!(clamp_margin_ >= 0.0) || !std::isfinite(clamp_margin_))
      throw Error("RigidizationConfig.clamp_margin: must be finite and >= 0 rad, got " + std::to_string(clamp_margin_));
    for (int j = 0; j < nj_; ++j)
      if (!(2.0 * clamp_margin_ <= limits_.q_max(j) - limits_.q_min(j)))
        throw Error("RigidizationConfig.clamp_margin: " + std::to_string(clamp_margin_) +
                    " rad is more than half of joint " + std::to_string(j) + "'s range (" +
                    std::to_string(limits_.q_max(j) - limits_.q_min(j)) + " rad), expected at most half");
  }
  check_acceleration_ = limits_.qdd_max.size() != 0;
  basis_offset_.assign(static_cast<std::size_t>(max_nb_) + 1, 0);
  for (int m = 1; m <= max_nb_; ++m) {
    basis_offset_[static_cast<std::size_t>(m)] = static_cast<int>(span_matrices_.size());
    const CubicBSplineBasis basis(m);
    for (int k = 0; k < m; ++k) span_matrices_.push_back(basis.span_matrix(k));
  }
  control_points_ = Eigen::MatrixXd::Zero(nj_, max_nb_ + 3);
  coeffs_ = Eigen::MatrixXd::Zero(4, static_cast<Eigen::Index>(max_nb_) * nj_);
  q_final_ = Eigen::VectorXd::Zero(nj_);
  per_.assign(static_cast<std::size_t>(nj_) * 3, LimitViolation{});
}

RigidizationInput RigidizationSynthesizer::make_input() const {
  RigidizationInput in;
  in.q0m = Eigen::VectorXd::Zero(nj_);
  in.qd0m = Eigen::VectorXd::Zero(nj_);
  return in;
}

JointState RigidizationSynthesizer::make_output() const {
  return JointState{Eigen::VectorXd::Zero(nj_), Eigen::VectorXd::Zero(nj_), Eigen::VectorXd::Zero(nj_)};
}

void RigidizationSynthesizer::validate(const RigidizationPlan& plan, const RigidizationInput& in) const {
  const std::string nj = std::to_string(nj_);
  if (plan.num_joints() != nj_)
    throw Error("RigidizationPlan.parameters: has " + std::to_string(plan.num_joints()) + " rows, expected " + nj);
  if (plan.q_start.size() != nj_ || plan.qd_start.size() != nj_)
    throw Error("RigidizationPlan.q_start/qd_start: have " + std::to_string(plan.q_start.size()) + "/" +
                std::to_string(plan.qd_start.size()) + " values, expected " + nj);
  if (plan.num_parameters() < 1 || plan.num_parameters() > max_nb_)
    throw Error("RigidizationPlan.parameters: has " + std::to_string(plan.num_parameters()) +
                " columns (N_B), expected 1.." + std::to_string(max_nb_) + " (RigidizationConfig.max_parameters)");
  if (!(std::isfinite(plan.duration) && plan.duration > 0.0))
    throw Error("RigidizationPlan.duration: " + std::to_string(plan.duration) + " s, expected finite > 0");
  if (!plan.parameters.allFinite() || !plan.q_start.allFinite() || !plan.qd_start.allFinite())
    throw Error("RigidizationPlan: contains NaN or inf");
  if (in.q0m.size() != nj_ || in.qd0m.size() != nj_)
    throw Error("RigidizationInput.q0m/qd0m: have " + std::to_string(in.q0m.size()) + "/" +
                std::to_string(in.qd0m.size()) + " values, expected " + nj);
  if (!in.q0m.allFinite() || !in.qd0m.allFinite()) throw Error("RigidizationInput.q0m/qd0m: contain NaN or inf");
  if (!std::isfinite(in.t_ri)) throw Error("RigidizationInput.t_ri: is not finite");
}

Result RigidizationSynthesizer::start(const RigidizationPlan& plan, const RigidizationInput& in) noexcept {
  if (in.q0m.size() != nj_ || in.qd0m.size() != nj_) {
    started_ = false;
    state_ = Result::ErrorNotStarted;
    return Result::ErrorInvalidInput;
  }
  return start(plan, in.q0m.data(), in.qd0m.data(), in.t_ri);
}

Result RigidizationSynthesizer::start(const RigidizationPlan& plan, const double* q0m, const double* qd0m,
                                      double t_ri) noexcept {
  started_ = false;
  state_ = Result::ErrorNotStarted;
  check_ = LimitCheck{};
  clamped_ = 0;
  const int nb = plan.num_parameters();
  if (q0m == nullptr || qd0m == nullptr || plan.num_joints() != nj_ || plan.q_start.size() != nj_ ||
      plan.qd_start.size() != nj_ || nb < 1)
    return Result::ErrorInvalidInput;
  if (nb > max_nb_) return Result::ErrorCapacity;
  const double T = plan.duration;
  if (!(std::isfinite(T) && T > 0.0) || !std::isfinite(t_ri) || !all_finite(q0m, nj_) || !all_finite(qd0m, nj_) ||
      !all_finite(plan.parameters.data(), nj_ * nb) || !all_finite(plan.q_start.data(), nj_) ||
      !all_finite(plan.qd_start.data(), nj_))
    return Result::ErrorInvalidInput;

  const double h = T / nb;
  for (int j = 0; j < nj_; ++j) {
    const double dq = q0m[j] - plan.q_start(j);
    const double dqd = qd0m[j] - plan.qd_start(j);
    const double delta = dq + dqd * h;
    control_points_(j, 0) = q0m[j];
    control_points_(j, 1) = q0m[j] + qd0m[j] * (h / 3.0);
    for (int i = 1; i <= nb; ++i)
      control_points_(j, i + 1) = plan.parameters(j, i - 1) + delta * static_cast<double>(nb - i) / nb;
    control_points_(j, nb + 2) = plan.parameters(j, nb - 1);
  }
  clamped_ = clamp_ ? clamp_control_points(nb) : 0;
  for (int j = 0; j < nj_; ++j) q_final_(j) = control_points_(j, nb + 2);
  const int offset = basis_offset_[static_cast<std::size_t>(nb)];
  for (int k = 0; k < nb; ++k) {
    const Eigen::Matrix4d& S = span_matrices_[static_cast<std::size_t>(offset + k)];
    for (int j = 0; j < nj_; ++j) {
      const Eigen::Index col = static_cast<Eigen::Index>(k) * nj_ + j;
      for (int r = 0; r < 4; ++r) {
        double a = 0.0;
        for (int c = 0; c < 4; ++c) a += S(r, c) * control_points_(j, k + c);
        coeffs_(r, col) = a;
      }
    }
  }
  spans_ = nb;
  t_ri_ = t_ri;
  duration_ = T;
  h_ = h;
  started_ = true;
  run_limit_check();
  state_ = check_.num_violations > 0 ? Result::ErrorLimitViolation : Result::Ok;
  return state_;
}

int RigidizationSynthesizer::clamp_control_points(int nb) noexcept {
  int clamped = 0;
  for (int j = 0; j < nj_; ++j) {
    const double c0 = control_points_(j, 0);
    const double lo = std::min(c0, limits_.q_min(j) + clamp_margin_);
    const double hi = std::max(c0, limits_.q_max(j) - clamp_margin_);
    for (int i = 1; i <= nb + 2; ++i) {
      double& c = control_points_(j, i);
      if (c < lo || c > hi) {
        c = std::clamp(c, lo, hi);
        ++clamped;
      }
    }
  }
  return clamped;
}

namespace {

// Where and how far one joint's `kind` limit is exceeded on span k (of length h s, starting at
// t_ri + k h s), recorded in `rec` and counted in `num_violations` the first time. Scans the
// candidates u in [0, 1] (ascending, including every extremum of `value` on the span, so `value`
// is monotone between neighbours); excess(u) > 0 means violated, bound(v) is the limit v exceeds.
// The start of the first violation is bisected between its candidate and the one before. Real-time:
// no allocation, no throw.
template <typename Value, typename Excess, typename Bound>
void scan_span(LimitKind kind, int j, int k, const double* cand, int n, const Value& value, const Excess& excess,
               const Bound& bound, double t_ri, double h, double tol, LimitViolation& rec,
               int& num_violations) noexcept {
  for (int c = 0; c < n; ++c) {
    const double ex = excess(cand[c]);
    if (!(ex > 0.0)) continue;
    if (rec.joint < 0) {
      double start = cand[c];
      if (c > 0 && !(excess(cand[c - 1]) > 0.0)) {
        double lo = cand[c - 1], hi = cand[c];
        for (int it = 0; it < 60; ++it) {
          const double mid = 0.5 * (lo + hi);
          (excess(mid) > 0.0 ? hi : lo) = mid;
        }
        start = hi;
      }
      rec.kind = kind;
      rec.joint = j;
      rec.time = t_ri + (k + start) * h;
      ++num_violations;
    }
    if (std::isnan(rec.value) || ex > std::abs(rec.value - rec.limit) - tol) {
      const double v = value(cand[c]);
      rec.value = v;
      rec.limit = bound(v);
      rec.peak_time = t_ri + (k + cand[c]) * h;
    }
  }
}

}  // namespace

void RigidizationSynthesizer::run_limit_check() noexcept {
  for (auto& v : per_) v = LimitViolation{};
  check_ = LimitCheck{};
  const double tol = limits_.tolerance;
  const double ih = 1.0 / h_, ih2 = ih * ih;
  auto scan = [&](LimitKind kind, int j, int k, const double* cand, int n, auto&& value, auto&& excess, auto&& bound) {
    LimitViolation& rec = per_[static_cast<std::size_t>(j) * 3 + static_cast<std::size_t>(kind)];
    scan_span(kind, j, k, cand, n, value, excess, bound, t_ri_, h_, tol, rec, check_.num_violations);
  };

  for (int k = 0; k < spans_; ++k) {
    for (int j = 0; j < nj_; ++j) {
      const auto a = coeffs_.col(static_cast<Eigen::Index>(k) * nj_ + j);
      const double a0 = a(0), a1 = a(1), a2 = a(2), a3 = a(3);
      const double qmin = limits_.q_min(j), qmax = limits_.q_max(j), vmax = limits_.qd_max(j);
      auto pos = [&](double u) { return a0 + u * (a1 + u * (a2 + u * a3)); };
      auto vel = [&](double u) { return (a1 + u * (2.0 * a2 + 3.0 * a3 * u)) * ih; };
      auto acc = [&](double u) { return (2.0 * a2 + 6.0 * a3 * u) * ih2; };

      double cand[4];
      double roots[2];
      const int nr = roots_in_unit_interval(3.0 * a3, 2.0 * a2, a1, roots);
      int n = 0;
      cand[n++] = 0.0;
      if (nr == 2 && roots[1] < roots[0]) std::swap(roots[0], roots[1]);
      for (int r = 0; r < nr; ++r) cand[n++] = roots[r];
      cand[n++] = 1.0;
      scan(
          LimitKind::Position, j, k, cand, n, pos,
          [&](double u) {
            const double v = pos(u);
            return std::max(v - qmax, qmin - v) - tol;
          },
          [&](double v) { return v > qmax ? qmax : qmin; });

      n = 0;
      cand[n++] = 0.0;
      if (a3 != 0.0) {
        const double u = -a2 / (3.0 * a3);
        if (u > 0.0 && u < 1.0) cand[n++] = u;
      }
      cand[n++] = 1.0;
      scan(
          LimitKind::Velocity, j, k, cand, n, vel, [&](double u) { return std::abs(vel(u)) - vmax - tol; },
          [&](double v) { return std::copysign(vmax, v); });

      if (check_acceleration_) {
        const double amax = limits_.qdd_max(j);
        cand[0] = 0.0;
        cand[1] = 1.0;
        scan(
            LimitKind::Acceleration, j, k, cand, 2, acc, [&](double u) { return std::abs(acc(u)) - amax - tol; },
            [&](double v) { return std::copysign(amax, v); });
      }
    }
  }
  for (const LimitViolation& v : per_)
    if (v.joint >= 0 && !(check_.first.time <= v.time)) check_.first = v;
}

Result RigidizationSynthesizer::evaluate(double t, JointState& out) const noexcept {
  if (out.q.size() != nj_ || out.qd.size() != nj_ || out.qdd.size() != nj_) return Result::ErrorInvalidInput;
  return evaluate(t, out.q.data(), out.qd.data(), out.qdd.data());
}

Result RigidizationSynthesizer::evaluate(double t, double* q, double* qd, double* qdd) const noexcept {
  if (!started_) return Result::ErrorNotStarted;
  if (!std::isfinite(t)) return Result::ErrorInvalidInput;
  const double tau = t - t_ri_;
  if (tau < 0.0) return Result::ErrorOutOfRange;
  if (tau > duration_) {
    for (int j = 0; j < nj_; ++j) {
      if (q) q[j] = q_final_(j);
      if (qd) qd[j] = 0.0;
      if (qdd) qdd[j] = 0.0;
    }
    return state_ == Result::Ok ? Result::Finished : state_;
  }
  const double s = tau / h_;
  int k = static_cast<int>(s);
  if (k > spans_ - 1) k = spans_ - 1;
  const double u = s - k;
  const double ih = 1.0 / h_;
  const double* c = coeffs_.data() + static_cast<Eigen::Index>(k) * nj_ * 4;
  for (int j = 0; j < nj_; ++j, c += 4) {
    if (q) q[j] = c[0] + u * (c[1] + u * (c[2] + u * c[3]));
    if (qd) qd[j] = (c[1] + u * (2.0 * c[2] + 3.0 * c[3] * u)) * ih;
    if (qdd) qdd[j] = (2.0 * c[2] + 6.0 * c[3] * u) * ih * ih;
  }
  return state_;
}

}  // namespace tumblegrasp::synthesizer
